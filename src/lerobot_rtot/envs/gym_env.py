"""The simulated tasks as gymnasium environments, in the observation layout `lerobot-eval` expects.

Observations are {"pixels": {camera: HxWx3 uint8}, "agent_pos": the robot state (`state` layout: 17 floats of
pose + gripper, or 6 of `tcp`)} and, with `env_state`, "environment_state": the task's object state. The reward is
the change of the task score, so an episode's summed reward is the paper's score (grams for rice) and
`info["is_success"]` carries the task's success criterion. With `trial_split`, resets walk a fixed trial
list (see `reset`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ..sim import CAMERAS, SimWorld, trial_configs
from ..sim.catalog import task_facts
from ..sim.features import state_names
from ..sim.world import Cameras


class RtotSimEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, task: str, embodiment: str = "floating", cameras: tuple[str, ...] | list[str] = CAMERAS,
                 image_size: int = 96, fps: int = 10, max_episode_steps: int | None = None,
                 trial_split: str | None = None, trial_start: int = 0, trial_stride: int = 1,
                 render_mode: str = "rgb_array", state: str = "pose", env_state: bool = False) -> None:
        self.world = SimWorld(task, embodiment, tuple(cameras), image_size, fps)
        # what lerobot-eval asks every sub-env for (a policy's language input): an async env's worker that lacks
        # them shuts down at the question, and the evaluation fails
        self.task, self.task_description = task, task_facts(task).instruction
        self.state_layout, self.with_env_state = state, env_state
        self.image_size, self._viewer = image_size, None
        self.max_episode_steps = max_episode_steps or self.world.max_ticks
        self.trials = trial_configs(task, trial_split) if trial_split else None
        self._trial, self._stride = trial_start, trial_stride
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": fps}
        lim = self.world.robot.limits
        high = np.array([lim.v_max] * 3 + [lim.w_max] * 3 + [1.0], np.float32)
        self.action_space = gym.spaces.Box(np.r_[-high[:6], 0.0].astype(np.float32), high, dtype=np.float32)
        img = gym.spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        spaces = {"agent_pos": gym.spaces.Box(-np.inf, np.inf, (len(state_names(state)),), np.float32)}
        if cameras:
            spaces["pixels"] = gym.spaces.Dict({c: img for c in cameras})
        if env_state:
            n = len(self.world.task.env_state_names)
            spaces["environment_state"] = gym.spaces.Box(-np.inf, np.inf, (n,), np.float32)
        self.observation_space = gym.spaces.Dict(spaces)
        self._score = 0.0

    def _obs(self) -> dict[str, Any]:
        w = self.world
        obs = {"agent_pos": w.state(self.state_layout)}
        if w.cameras.names:
            obs["pixels"] = w.cameras.render(w.data)
        if self.with_env_state:
            obs["environment_state"] = w.env_state()
        return obs

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "config" in options:
            config = options["config"]
        elif self.trials is not None:
            # the fixed evaluation list: a seed s picks trial s mod N (lerobot-eval seeds episode k with seed + k,
            # so episodes walk the list in order); unseeded resets go on through this sub-env's slice
            if seed is not None:
                self._trial = seed
            index, self._trial = self._trial, self._trial + self._stride
            config = self.trials[index % len(self.trials)]
        else:
            config = None
        self.world.reset(config, seed=int(self.np_random.integers(2**31)) if config is None else None)
        self._score = self.world.evaluate().score
        return self._obs(), {"config": self.world.config}

    def step(self, action):
        applied = self.world.step(action)
        result = self.world.evaluate()
        reward, self._score = result.score - self._score, result.score
        terminated = self.world.is_done()
        truncated = self.world.tick >= self.max_episode_steps
        info = {"is_success": result.success, "task_score": result.score, "applied_action": applied}
        return self._obs(), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray:
        """The scene camera (lerobot-eval's videos), rendered for viewing even when the policy sees no camera."""
        w = self.world
        if "scene_cam" in w.cameras.names:
            return w.cameras.render(w.data)["scene_cam"]
        if self._viewer is None:
            self._viewer = Cameras(w.model, ("scene_cam",), self.image_size)
        return self._viewer.render(w.data)["scene_cam"]

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
        self.world.close()
