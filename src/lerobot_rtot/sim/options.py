"""The options every command that runs simulated trials shares (`--robot.*`, `--env.*`, `rtot-sim-eval`,
`rtot-experiment`, the demo), checked one way: a name outside its registry fails naming them all, under the flag
as that command spells it. MuJoCo loads when a config is checked, not when the plugin registers."""

from __future__ import annotations

from collections.abc import Collection

from ..choices import check_choice, check_choices
from .catalog import TASK_FACTS
from .features import CAMERAS, STATE_LAYOUTS


def check_sim_options(prefix: str, task: str | None, *, embodiment: str | None = None,
                      trial_split: str | None = None, state: str | None = None,
                      cameras: tuple[str, Collection[str]] | None = None, image_size: int | None = None,
                      trials: list[int] | None = None) -> None:
    """Check the task, and the rest where given; `prefix` is the flags' group (`--robot.`, `--env.`, `--`),
    `cameras` the flag's own name and the cameras it names (`("camera_names", [...])`), `trials` trial numbers of
    `trial_split`."""
    from .embodiments import EMBODIMENTS
    from .trials import SPLITS

    check_choice(f"{prefix}task", task, TASK_FACTS)
    for name, value, allowed in (("embodiment", embodiment, EMBODIMENTS), ("trial_split", trial_split, SPLITS),
                                 ("state", state, STATE_LAYOUTS)):
        if value is not None:
            check_choice(f"{prefix}{name}", value, allowed)
    if cameras is not None:
        check_choices(f"{prefix}{cameras[0]}", cameras[1], CAMERAS)
    if image_size is not None and image_size < 1:
        raise ValueError(f"{prefix}image_size={image_size}: square camera images need a positive size in pixels")
    if trials is not None:
        size = SPLITS[trial_split or "train"][1]
        if not trials or not all(0 <= k < size for k in trials):
            raise ValueError(f"{prefix}trials={trials}: give one or more trial numbers of {prefix}trial_split="
                             f"{trial_split} (0 to {size - 1}), or leave it unset to play them from first_trial")
