"""One simulated task on one embodiment: the object that the gym env, the LeRobot robot and the experts share."""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from . import geometry as geo
from .embodiments import MotionLimits, make_embodiment
from .features import CAMERAS, state_layout
from .mjcf import TABLE, compose
from .tasks import Task, TaskScore, TrialConfig, make_task

logger = logging.getLogger(__name__)

ACTION_DIM = 7  # vx vy vz wx wy wz grip


@dataclass
class Observation:
    pose: np.ndarray  # (16,) flattened 4x4 tcp pose, row-major
    gripper: float  # measured closure, 0 open .. 1 closed
    images: dict[str, np.ndarray]  # camera name -> (H, W, 3) uint8


class Cameras:
    """Renders named cameras offscreen with one renderer; shadows and reflections off (llvmpipe-friendly)."""

    def __init__(self, model: mujoco.MjModel, names: tuple[str, ...], size: int) -> None:
        for n in names:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, n) < 0:
                raise ValueError(f"unknown camera {n!r}; this scene has {CAMERAS}")
        self.names = names
        self.renderer = mujoco.Renderer(model, size, size) if names else None

    def render(self, data: mujoco.MjData) -> dict[str, np.ndarray]:
        out = {}
        for n in self.names:
            self.renderer.update_scene(data, camera=n)
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            out[n] = self.renderer.render().copy()
        return out

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


class SimWorld:
    """Builds the MuJoCo model for (task, embodiment), validates commands, observes, scores.

    `step` never lets a bad command reach the physics: non-finite values become zero motion and out-of-range
    values are clamped, each with a warning (once per kind and episode, so a stuck policy cannot flood logs).
    """

    def __init__(self, task: str | Task, embodiment: str = "floating", cameras: tuple[str, ...] = CAMERAS,
                 image_size: int = 96, fps: int = 10, limits: MotionLimits | None = None) -> None:
        if not 16 <= image_size <= 1024:
            raise ValueError(f"image_size={image_size} is out of range; pass 16..1024 pixels (default 96)")
        if not 1 <= fps <= 100:
            raise ValueError(f"fps={fps} is out of range; pass a control rate of 1..100 Hz (default 10)")
        self.task = make_task(task) if isinstance(task, str) else task
        self.robot = make_embodiment(embodiment, self.task.tool, limits or self.task.limits())
        self.fps = fps
        self.control_dt = 1.0 / fps
        parts = TABLE + self.task.fragment(self.robot.grasp_body) + self.robot.fragment()
        parts.size = " ".join(filter(None, (parts.size, self.task.size)))
        self.xml = compose(f"{self.task.name}_{embodiment}", self.task.option, parts, max(image_size, 64))
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.robot.bind(self.model, self.data)
        self.task.bind(self)
        self.cameras = Cameras(self.model, tuple(cameras), image_size)
        self.config: TrialConfig | None = None
        self.tick = 0
        self._warned: set[str] = set()

    # ------------------------------------------------------------------ episode
    def reset(self, config: TrialConfig | None = None, seed: int | None = None) -> Observation:
        if config is None:
            config = self.task.sample_config(np.random.default_rng(seed))
        mujoco.mj_resetData(self.model, self.data)
        self.task.reset(self, config)
        self.config, self.tick, self._warned = dict(config), 0, set()
        return self.observe()

    def sanitize(self, action: np.ndarray) -> np.ndarray:
        """The command that will actually be applied: finite, within the velocity and gripper limits."""
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (ACTION_DIM,):
            raise ValueError(f"action must have {ACTION_DIM} values (vx, vy, vz, wx, wy, wz, grip), got shape "
                             f"{np.shape(action)}")
        if not np.all(finite := np.isfinite(a)):
            self._warn("nonfinite", f"non-finite command {a.tolist()}: those components set to 0 (no motion)")
            a = np.where(finite, a, 0.0)
        lim = self.robot.limits
        v, w = lim.clamp(a[:3], a[3:6])
        grip = float(np.clip(a[6], 0.0, 1.0))
        # float32, as datasets store it: a recorded command replays bit for bit
        out = np.concatenate([v, w, [grip]]).astype(np.float32).astype(float)
        if not np.allclose(out, a, rtol=1e-5, atol=1e-6):
            self._warn("clamped", f"command {np.round(a, 3).tolist()} clamped to the limits "
                                  f"(|v| <= {lim.v_max} m/s per axis, |w| <= {lim.w_max} rad/s, grip in [0, 1])")
        return out

    def step(self, action: np.ndarray) -> np.ndarray:
        """Advance one control tick; returns the command actually applied."""
        a = self.sanitize(action)
        self.task.before_step(self, a[6])
        self.robot.step(a[:6], a[6], self.control_dt)
        self.task.after_step(self)
        self.tick += 1
        return a

    def _warn(self, kind: str, msg: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            logger.warning("%s (tick %d; further warnings of this kind suppressed this episode)", msg, self.tick)

    # ------------------------------------------------------------------ reading
    @property
    def time_s(self) -> float:
        return self.tick * self.control_dt

    def pose(self) -> np.ndarray:
        return geo.pose_matrix(self.robot.tcp_pos(), self.robot.tcp_quat()).reshape(-1).astype(np.float32)

    def tcp_mat(self) -> np.ndarray:
        """The tool frame's rotation (3x3, world axes as columns)."""
        return self.data.site_xmat[self.robot.tcp_id].reshape(3, 3)

    def state(self, layout: str = "pose") -> np.ndarray:
        """`observation.state` in one of `features.STATE_LAYOUTS` (float32)."""
        return state_layout(layout).read(self).astype(np.float32)

    def env_state(self) -> np.ndarray:
        """`observation.environment_state`: the task's privileged object state (its `env_state_names`)."""
        return np.asarray(self.task.env_state(self), np.float32)

    def observe(self, render: bool = True) -> Observation:
        images = self.cameras.render(self.data) if render else {}
        return Observation(pose=self.pose(), gripper=self.robot.gripper_closure(), images=images)

    def evaluate(self) -> TaskScore:
        return self.task.evaluate(self)

    def is_done(self) -> bool:
        return self.task.is_done(self)

    def expert(self):
        return self.task.expert(self)

    @property
    def max_ticks(self) -> int:
        return round(self.task.episode_s * self.fps)

    def close(self) -> None:
        self.cameras.close()

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
