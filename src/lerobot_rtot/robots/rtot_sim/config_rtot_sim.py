from __future__ import annotations

from dataclasses import dataclass

from lerobot.robots.config import RobotConfig

from ...sim.features import STATE_LAYOUTS
from ...sim.options import SceneOptions


@RobotConfig.register_subclass("rtot_sim")
@dataclass
class RtotSimConfig(SceneOptions, RobotConfig):
    """A simulated task as a LeRobot robot: `--robot.type=rtot_sim --robot.task=rice_scoop --robot.embodiment=panda`;
    the task, embodiment, cameras, image size, fps, state layout and trial split are `SceneOptions`."""

    first_trial: int = 0  # the first episode's trial, counted in trial_split
    # the trials of trial_split to play, in this order and again once all are played (None: one after another from
    # first_trial); e.g. the ones a policy fails alone, for a round whose operator presses only where it would fail
    trials: list[int] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        self.check_sim_options("--robot.")

    @classmethod
    def for_policy(cls, policy, **kw) -> RtotSimConfig:
        """The robot observing what a policy (its PreTrainedConfig) reads: only its cameras, at its image size,
        its state layout, and the environment state if it reads one."""
        images = policy.image_features
        size = next(iter(images.values())).shape[-1] if images else cls.image_size
        state = policy.robot_state_feature
        layout = next((k for k, lay in STATE_LAYOUTS.items() if state and len(lay.names) == state.shape[0]), "pose")
        return cls(camera_names=[k.removeprefix("observation.images.") for k in images], image_size=size,
                   state=layout, env_state=policy.env_state_feature is not None, **kw)
