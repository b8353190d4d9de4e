"""The one check behind every option that names an entry of a registry: a name outside it fails naming them all."""

from collections.abc import Collection, Mapping
from typing import Any


def check_choice(option: str, value: Any, choices: Collection, hint: str = "") -> None:
    """A ValueError naming every choice unless `value` is one; `option` as the user wrote it (`--robot.task`)."""
    if value not in choices:
        raise ValueError(f"{option}={value!r} is not known; choose one of {sorted(choices)}{hint}")


def pick[V](option: str, name: str, registry: Mapping[str, V]) -> V:
    """`registry[name]`, or `check_choice`'s error."""
    check_choice(option, name, registry)
    return registry[name]


def check_choices(option: str, values: Collection, choices: Collection, at_least_one: bool = False) -> None:
    """`check_choice` for an option that names several entries (`--estimators=[mcd, oas]`)."""
    if (bad := sorted(set(values) - set(choices))) or (at_least_one and not values):
        raise ValueError(f"{option}: {f'{bad} are not known' if bad else 'none given'}; choose from {sorted(choices)}")
