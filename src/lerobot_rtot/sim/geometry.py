"""Quaternion and pose helpers (MuJoCo's w-x-y-z convention), thin wrappers over mujoco's C routines."""

from __future__ import annotations

import mujoco
import numpy as np

DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # tool +z (approach axis) along world -z


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_from_rotvec(rv: np.ndarray) -> np.ndarray:
    rv = np.asarray(rv, float)
    angle = float(np.linalg.norm(rv))
    q = np.array([1.0, 0.0, 0.0, 0.0])
    if angle > 1e-12:
        mujoco.mju_axisAngle2Quat(q, rv / angle, angle)
    return q


def rotvec_between(q_target: np.ndarray, q: np.ndarray) -> np.ndarray:
    """World-frame rotation vector r with exp(r) * q = q_target (shortest way round)."""
    dq = quat_mul(q_target, quat_conj(q))
    if dq[0] < 0:
        dq = -dq
    v = np.empty(3)
    mujoco.mju_quat2Vel(v, dq, 1.0)
    return v


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, float))
    return m.reshape(3, 3)


def mat_to_quat(m: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m, float).ravel())
    return q


def yaw_down(yaw: float) -> np.ndarray:
    """Tool pointing down, turned by `yaw` about world z."""
    return quat_mul(quat_from_rotvec([0.0, 0.0, yaw]), DOWN)


def tilt(mat: np.ndarray) -> float:
    """How far the tool's +x side is tipped below the table plane, about the tool's own y axis (radians, signed,
    continuous through vertical): the one rotation a spoon makes. 0 for a tool pointing straight down."""
    x, y = mat[:, 0], mat[:, 1]
    across = np.array([-y[1], y[0], 0.0])  # world z x the tool's y axis: horizontal, in the plane it tilts in
    return float(np.arctan2(-x[2], x @ across / max(float(np.linalg.norm(across)), 1e-9)))


def pose_matrix(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Homogeneous 4x4 pose: the paper's 16-D end-effector state, flattened row-major."""
    t = np.eye(4)
    t[:3, :3] = quat_to_mat(quat)
    t[:3, 3] = pos
    return t
