from __future__ import annotations

import logging
from functools import cached_property
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from ...sim import SimWorld, trial_configs
from ...sim.features import ACTION_NAMES, state_names
from ...sim.tasks import TASKS
from ...threads import forbid_realtime, limit_renderer_threads
from .config_rtot_sim import RtotSimConfig
from .record_cues import EpisodeCues

logger = logging.getLogger(__name__)

# Connected simulated robots by id, so a simulated operator can read the privileged state of "its" robot.
LIVE_ROBOTS: dict[str | None, RtotSim] = {}


class RtotSim(Robot):
    """Observations: the tcp pose and gripper closure (`observation.state`, in the configured layout), the
    rendered cameras and, with `env_state`, the task's object state (`environment_state_names`).
    Actions: the 6-D end-effector twist and the gripper command. One `send_action` is one control tick."""

    config_class = RtotSimConfig
    name = "rtot_sim"

    def __init__(self, config: RtotSimConfig) -> None:
        super().__init__(config)
        self.config = config
        self.world: SimWorld | None = None
        self.cameras = {c: None for c in config.camera_names}  # LeRobot sizes its image writers by this
        self.episode = 0
        self.state_names = state_names(config.state)
        # the scalar observations that form `observation.environment_state` (see schema.robot_dataset_features)
        self.environment_state_names = TASKS[config.task].env_state_names if config.env_state else ()
        self.cues = EpisodeCues(lambda same_trial: self.reset_episode(self.world.config if same_trial else None))

    @cached_property
    def observation_features(self) -> dict[str, Any]:
        size = self.config.image_size
        return {**dict.fromkeys(self.state_names + self.environment_state_names, float),
                **{c: (size, size, 3) for c in self.config.camera_names}}

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_NAMES, float)

    @property
    def is_connected(self) -> bool:
        return self.world is not None

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        c = self.config
        limit_renderer_threads()
        forbid_realtime()  # a recording's video encoder must not turn this loop real-time (threads.py)
        self.world = SimWorld(c.task, c.embodiment, tuple(c.camera_names), c.image_size, c.fps)
        self.episode = c.first_trial
        self.reset_episode()
        LIVE_ROBOTS[c.id] = self
        logging.getLogger().addHandler(self.cues)  # stock lerobot-record's episode starts (record_cues.py)
        logger.info("%s connected: %s on %s", self, c.task, c.embodiment)

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate in simulation."""

    def configure(self) -> None:
        """Nothing to configure in simulation."""

    @check_if_not_connected
    def reset_episode(self, config: dict | None = None, rollout: int | None = None) -> dict:
        """Start a new trial: `config`, or the next one of `trial_split` (`rollout`: the one of that rollout from
        the first, for a recording that goes on). Returns the configuration used."""
        if rollout is not None:
            self.episode = self.config.first_trial + rollout
        if config is None:
            c = self.config
            trial = c.trials[(self.episode - c.first_trial) % len(c.trials)] if c.trials else self.episode
            config = trial_configs(c.task, c.trial_split, trial + 1)[-1]
            self.episode += 1
        self.world.reset(config)
        return self.world.config

    @check_if_not_connected
    def get_observation(self) -> dict[str, Any]:
        w = self.world
        obs = dict(zip(self.state_names, map(float, w.state(self.config.state)), strict=True))
        if self.environment_state_names:
            obs.update(zip(self.environment_state_names, map(float, w.env_state()), strict=True))
        return {**obs, **w.cameras.render(w.data)}

    @check_if_not_connected
    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        if missing := [k for k in ACTION_NAMES if k not in action]:
            raise ValueError(f"action is missing {missing}; an rtot_sim action has the keys {list(ACTION_NAMES)}")
        applied = self.world.step(np.array([float(action[k]) for k in ACTION_NAMES]))
        return dict(zip(ACTION_NAMES, map(float, applied), strict=True))

    @check_if_not_connected
    def disconnect(self) -> None:
        LIVE_ROBOTS.pop(self.config.id, None)
        logging.getLogger().removeHandler(self.cues)
        self.world.close()
        self.world = None
