from __future__ import annotations

from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator

from ...robots.rtot_sim import LIVE_ROBOTS
from ...sim.features import ACTION_NAMES
from .config_sim_expert import SimExpertConfig


class SimExpert(Teleoperator):
    """Drives the simulated robot with its task's scripted expert (privileged state, teleop-style commands).

    The expert is rebuilt whenever the robot starts a new trial, and experts pick up from any state, so this
    works mid-episode too.
    """

    config_class = SimExpertConfig
    name = "rtot_sim_expert"

    def __init__(self, config: SimExpertConfig) -> None:
        super().__init__(config)
        self.config = config
        self._connected = False
        self._expert = None
        self._trial = None

    @property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_NAMES, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self, calibrate: bool = True) -> None:
        self._connected = True

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    def _robot(self):
        robot = LIVE_ROBOTS.get(self.config.robot_id)
        if robot is None:
            raise RuntimeError(f"no connected rtot_sim robot with id={self.config.robot_id!r}; connect the robot "
                               "first and pass the same --robot.id and --teleop.robot_id")
        return robot

    def _world(self):
        world = self._robot().world
        key = (id(world), world.config and tuple(sorted(world.config.items())))
        if self._expert is None or key != self._trial or world.tick == 0:
            self._expert, self._trial = world.expert(), key
            self.on_new_trial(world)
        return world

    def on_new_trial(self, world) -> None:
        """Hook: a new trial started (subclasses reset their own state)."""

    def get_action(self) -> dict[str, Any]:
        self._world()
        return dict(zip(ACTION_NAMES, map(float, self._expert.act()), strict=True))

    def get_trigger(self) -> bool:
        """A demonstrator holds the trigger until its demonstration is done, then lets go."""
        return not self.finished

    @property
    def finished(self) -> bool:
        """The expert has completed one demonstration's worth of the task."""
        return self._expert is not None and self._expert.finished

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """The expert takes no feedback."""

    def disconnect(self) -> None:
        self._connected = False
        self._expert = None
