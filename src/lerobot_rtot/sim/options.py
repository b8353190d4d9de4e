"""The options every command that runs simulated trials shares (`--robot.*`, `--env.*`, `rtot-sim-eval`,
`rtot-experiment`, the demo), declared once here as config bases (LeRobot's way: a config composes shared
dataclasses) and checked one way: a name outside its registry fails naming them all, under the flag as that
command spells it. MuJoCo loads when a config is checked, not when the plugin registers."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field, fields
from typing import Any

from ..choices import check_choice, check_choices
from .catalog import TASK_FACTS
from .features import CAMERAS, STATE_LAYOUTS


@dataclass(kw_only=True)
class WorldOptions:
    """Which task, on which embodiment, seen at which image size."""

    task: str = "pen_in_box"  # pen_in_box, trousers_fold or rice_scoop
    embodiment: str = "floating"  # floating (a gripper alone) or panda
    image_size: int = 96  # square camera images, pixels

    def check_sim_options(self, flags: str) -> None:
        """`check_sim_options` over this config's sim options, under its flags' group (`--robot.`, `--env.`, `--`)."""
        check_sim_options(flags, **{f.name: getattr(self, f.name) for f in fields(self) if f.name in CHECKED})

    def sim_options(self) -> dict[str, Any]:
        """The options this config shares with a simulated robot's, to build one seeing the same world."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name in ROBOT_OPTIONS}


@dataclass(kw_only=True)
class ObservationOptions:
    """What `observation.state` holds, and whether the task's object state is observed beside it."""

    # observation.state layout: pose (the paper's 4x4 tcp pose + gripper), tcp (position, heading, gripper) or
    # tilt (position, tilt, gripper: the spoon)
    state: str = "pose"
    # also observe observation.environment_state, the task's privileged object state (the state lane)
    env_state: bool = False


@dataclass(kw_only=True)
class SceneOptions(ObservationOptions, WorldOptions):
    """A world run tick by tick: its cameras, its rate, and where its trials' initial conditions come from."""

    # simulated cameras, rendered offscreen; not `cameras`, which LeRobot reserves for CameraConfig dicts
    camera_names: list[str] = field(default_factory=lambda: list(CAMERAS))
    fps: int = 10  # control ticks per second; one step is one tick
    trial_split: str = "train"  # the trial list: train, paper (10) or extended (50)


ROBOT_OPTIONS = {f.name for f in fields(SceneOptions)}
CHECKED = {"task", "embodiment", "trial_split", "state", "camera_names", "image_size", "trials"}


def check_sim_options(flags: str, *, task: str | None, embodiment: str | None = None, trial_split: str | None = None,
                      state: str | None = None, camera_names: Collection[str] | None = None,
                      image_size: int | None = None, trials: list[int] | None = None) -> None:
    """Check the task, and the rest where given; `flags` is the flags' group (`--robot.`, `--env.`, `--`),
    `trials` trial numbers of `trial_split`."""
    from .embodiments import EMBODIMENTS
    from .trials import SPLITS

    check_choice(f"{flags}task", task, TASK_FACTS)
    for name, value, allowed in (("embodiment", embodiment, EMBODIMENTS), ("trial_split", trial_split, SPLITS),
                                 ("state", state, STATE_LAYOUTS)):
        if value is not None:
            check_choice(f"{flags}{name}", value, allowed)
    if camera_names is not None:
        check_choices(f"{flags}camera_names", camera_names, CAMERAS)
    if image_size is not None and image_size < 1:
        raise ValueError(f"{flags}image_size={image_size}: square camera images need a positive size in pixels")
    if trials is not None:
        size = SPLITS[trial_split or "train"][1]
        if not trials or not all(0 <= k < size for k in trials):
            raise ValueError(f"{flags}trials={trials}: give one or more trial numbers of {flags}trial_split="
                             f"{trial_split} (0 to {size - 1}), or leave it unset to play them from first_trial")
