from __future__ import annotations

from typing import Any

from lerobot.teleoperators.utils import TeleopEvents

from ...robots.rtot_sim import LIVE_ROBOTS
from ..twist_teleop import TwistTeleoperator
from .config_sim_expert import SimExpertConfig


class SimExpert(TwistTeleoperator):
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
    def is_connected(self) -> bool:
        return self._connected

    def connect(self, calibrate: bool = True) -> None:
        self._connected = True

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
        a = self._expert.act()
        return self.twist_action(a[:3], a[3:6], a[6])

    def get_teleop_events(self) -> dict[TeleopEvents, bool]:
        """A demonstrator intervenes until its demonstration is done, then lets go."""
        return {TeleopEvents.IS_INTERVENTION: not self.finished}

    @property
    def finished(self) -> bool:
        """The expert has completed one demonstration's worth of the task."""
        return self._expert is not None and self._expert.finished

    def disconnect(self) -> None:
        self._connected = False
        self._expert = None
