"""Every task the package has, by name: each folder under `sim/tasks/` is one, declaring its facts (`FACTS`, read
here without loading any scene) beside its class (loaded on first use: its scene imports MuJoCo). A new task is a
new folder; nothing else lists it."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING

from ..choices import pick
from . import tasks
from .tasks.facts import ScoreUnit, TaskFacts

if TYPE_CHECKING:
    from .tasks.base import Task


def _declared() -> Iterator[TaskFacts]:
    for folder in pkgutil.iter_modules(tasks.__path__):
        if folder.ispkg:
            yield importlib.import_module(f"{tasks.__name__}.{folder.name}").FACTS


TASK_FACTS: dict[str, TaskFacts] = {f.name: f for f in sorted(_declared(), key=lambda f: f.name)}


class TaskClasses(Mapping[str, "type[Task]"]):
    """The task classes by name, each imported when first looked up."""

    def __getitem__(self, name: str) -> type[Task]:
        return TASK_FACTS[name].task_class()

    def __iter__(self) -> Iterator[str]:
        return iter(TASK_FACTS)

    def __len__(self) -> int:
        return len(TASK_FACTS)


TASKS = TaskClasses()


def task_facts(name: str) -> TaskFacts:
    return pick("task", name, TASK_FACTS)


def make_task(name: str) -> Task:
    """A task's scene, by name."""
    return pick("task", name, TASKS)()


__all__ = ["TASKS", "TASK_FACTS", "ScoreUnit", "TaskFacts", "make_task", "task_facts"]
