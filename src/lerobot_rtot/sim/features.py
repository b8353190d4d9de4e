"""Names of the state and action entries as LeRobot sees them.

LeRobot's rollout passes only scalar features ending in `.pos` or `.vel` to a policy, so the pose matrix
entries are `.pos` and the twist components `.vel`; the gripper is a position in both.

`observation.state` comes in two layouts: `pose`, the paper's (the tcp pose as a flattened 4x4 matrix and the
gripper), and `tcp`, for small state-based policies: position, heading (the tool's x axis in the table plane,
unit length) and gripper. On a top-down tool six of the pose's entries are constant up to contact jitter, and
min-max normalization stretches that jitter to [-1, 1]: noise inputs a small policy must learn to ignore.
`tilt` is the same for a tool that tips about its own y axis and never turns (the spoon): position, tilt (the
angle its open side is tipped down) and gripper. `tcp` cannot see that tilt (the heading is the same at any
tilt below vertical), and the spoon's heading is jitter.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..choices import pick

if TYPE_CHECKING:
    from .world import SimWorld

POSE_NAMES: tuple[str, ...] = (*(f"ee.m{r}{c}.pos" for r in range(4) for c in range(4)), "gripper.pos")
TCP_NAMES: tuple[str, ...] = ("ee.x.pos", "ee.y.pos", "ee.z.pos", "ee.heading_x.pos", "ee.heading_y.pos",
                              "gripper.pos")
TILT_NAMES: tuple[str, ...] = ("ee.x.pos", "ee.y.pos", "ee.z.pos", "ee.tilt.pos", "gripper.pos")


@dataclass(frozen=True)
class StateLayout:
    """One `observation.state` layout: its entries' names, and how a world reads them."""

    names: tuple[str, ...]
    read: Callable[[SimWorld], np.ndarray]


def _heading(mat: np.ndarray) -> np.ndarray:
    """The tool's x axis in the table plane, unit length."""
    return mat[:2, 0] / max(float(np.linalg.norm(mat[:2, 0])), 1e-9)


def _tilt(mat: np.ndarray) -> float:
    from .geometry import tilt

    return tilt(mat)


# a policy's layout is told from its state's length (`RtotSimConfig.for_policy`): each length is one layout's
STATE_LAYOUTS: dict[str, StateLayout] = {
    "pose": StateLayout(POSE_NAMES, lambda w: np.r_[w.pose(), w.robot.gripper_closure()]),
    "tcp": StateLayout(TCP_NAMES, lambda w: np.r_[w.robot.tcp_pos(), _heading(w.tcp_mat()), w.robot.gripper_closure()]),
    "tilt": StateLayout(TILT_NAMES, lambda w: np.r_[w.robot.tcp_pos(), _tilt(w.tcp_mat()), w.robot.gripper_closure()]),
}
STATE_NAMES = POSE_NAMES  # the default layout
CAMERAS: tuple[str, ...] = ("ee_cam", "scene_cam")  # the scene's cameras, rendered offscreen
ACTION_NAMES: tuple[str, ...] = ("ee.vx.vel", "ee.vy.vel", "ee.vz.vel", "ee.wx.vel", "ee.wy.vel", "ee.wz.vel",
                                 "gripper.pos")


def state_layout(layout: str) -> StateLayout:
    return pick("state layout", layout, STATE_LAYOUTS)


def state_names(layout: str) -> tuple[str, ...]:
    return state_layout(layout).names
