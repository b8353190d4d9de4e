from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

from ...sim.embodiments import EMBODIMENTS
from ...sim.tasks import TASKS
from ...sim.trials import SPLITS
from ...sim.world import CAMERAS


@RobotConfig.register_subclass("rtot_sim")
@dataclass
class RtotSimConfig(RobotConfig):
    """A simulated task as a LeRobot robot: `--robot.type=rtot_sim --robot.task=rice_scoop --robot.embodiment=panda`."""

    task: str = "pen_in_box"
    embodiment: str = "floating"
    # simulated cameras, rendered offscreen; not `cameras`, which LeRobot reserves for CameraConfig dicts
    camera_names: list[str] = field(default_factory=lambda: list(CAMERAS))
    image_size: int = 96
    fps: int = 10
    trial_split: str = "train"  # where each new episode's initial conditions come from
    first_trial: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        checks = [("task", self.task, TASKS), ("embodiment", self.embodiment, EMBODIMENTS),
                  ("trial_split", self.trial_split, SPLITS)]
        for name, value, allowed in checks:
            if value not in allowed:
                raise ValueError(f"--robot.{name}={value!r} is not known; choose one of {sorted(allowed)}")
        if bad := sorted(set(self.camera_names) - set(CAMERAS)):
            raise ValueError(f"--robot.camera_names has unknown cameras {bad}; choose from {list(CAMERAS)}")

    @classmethod
    def for_policy(cls, policy, **kw) -> RtotSimConfig:
        """The robot rendering only the cameras a policy (its PreTrainedConfig) sees, at its image size."""
        images = policy.image_features
        size = next(iter(images.values())).shape[-1] if images else cls.image_size
        return cls(camera_names=[k.removeprefix("observation.images.") for k in images], image_size=size, **kw)
