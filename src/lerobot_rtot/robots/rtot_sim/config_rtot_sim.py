from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

from ...sim.features import CAMERAS, STATE_LAYOUTS
from ...sim.options import check_sim_options


@RobotConfig.register_subclass("rtot_sim")
@dataclass
class RtotSimConfig(RobotConfig):
    """A simulated task as a LeRobot robot: `--robot.type=rtot_sim --robot.task=rice_scoop --robot.embodiment=panda`."""

    task: str = "pen_in_box"  # pen_in_box, trousers_fold or rice_scoop
    embodiment: str = "floating"  # floating (a gripper alone) or panda
    # simulated cameras, rendered offscreen; not `cameras`, which LeRobot reserves for CameraConfig dicts
    camera_names: list[str] = field(default_factory=lambda: list(CAMERAS))
    image_size: int = 96  # square camera images, pixels
    fps: int = 10  # control ticks per second; one send_action is one tick
    trial_split: str = "train"  # where each new episode's initial conditions come from
    first_trial: int = 0  # the first episode's trial, counted in trial_split
    # the trials of trial_split to play, in this order and again once all are played (None: one after another from
    # first_trial); e.g. the ones a policy fails alone, for a round whose operator presses only where it would fail
    trials: list[int] | None = None
    # observation.state layout: pose (the paper's 4x4 tcp pose + gripper), tcp (position, heading, gripper) or
    # tilt (position, tilt, gripper: the spoon)
    state: str = "pose"
    # also observe observation.environment_state, the task's privileged object state (the state lane)
    env_state: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        check_sim_options("--robot.", self.task, embodiment=self.embodiment, trial_split=self.trial_split,
                          state=self.state, cameras=("camera_names", self.camera_names), image_size=self.image_size,
                          trials=self.trials)

    @classmethod
    def for_policy(cls, policy, **kw) -> RtotSimConfig:
        """The robot observing what a policy (its PreTrainedConfig) reads: only its cameras, at its image size,
        its state layout, and the environment state if it reads one."""
        images = policy.image_features
        size = next(iter(images.values())).shape[-1] if images else cls.image_size
        state = policy.robot_state_feature
        layout = next((k for k, names in STATE_LAYOUTS.items() if state and len(names) == state.shape[0]), "pose")
        return cls(camera_names=[k.removeprefix("observation.images.") for k in images], image_size=size,
                   state=layout, env_state=policy.env_state_feature is not None, **kw)
