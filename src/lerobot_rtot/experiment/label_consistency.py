"""Does the operator act in takeovers as the demonstrator acts at the states it demonstrated?

Each operator frame of a round's takeovers is matched to its nearest frame of the initial demonstrations in
the policy's own view (state and environment state, min-max scaled by the demonstrations' ranges, as the
policy's normalizer scales them); the action gap at that match says whether the takeover labels agree with
the demonstrations' where the states are alike. Demonstrations of further trials by the same expert, matched
the same way, are the control: how far apart the states and actions of two demonstrations of new trials are.
A takeover that lies farther from the demonstrations in state than new demonstrations do is off their
distribution; one that acts farther apart at equally near states is a label the demonstrations contradict.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from lerobot.datasets import LeRobotDataset
from sklearn.neighbors import NearestNeighbors

from ..columns import column, entries, entry_names, episode_rows, flags
from ..schema import INTERVENTION

INPUTS = ("observation.state", "observation.environment_state")
WITH_GRIPPER = "a robot with a gripper"  # what records the gripper's column the grasp readings need


def frames(ds: LeRobotDataset, operator_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(inputs, actions) of every frame, or of the operator's frames alone."""
    x = np.concatenate([column(ds, k) for k in INPUTS if k in ds.features], axis=1)
    a = column(ds, "action")
    if operator_only:
        keep = flags(ds, INTERVENTION)
        x, a = x[keep], a[keep]
    return x.astype(np.float64), a.astype(np.float64)


def _scale(lo: np.ndarray, hi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """To [-1, 1] over [lo, hi] (LeRobot's MIN_MAX); a constant dimension stays 0 where it is that constant."""
    span = np.where(hi > lo, hi - lo, 1.0)
    return 2 * (v - lo) / span - 1 + np.where(hi > lo, 0.0, 1.0)


def label_consistency(demos: LeRobotDataset, takeovers: LeRobotDataset, new_demos: LeRobotDataset,
                      quantile: float = 0.5) -> dict[str, Any]:
    """Nearest-demonstration gaps (state, action; medians) of the takeovers' operator frames and of `new_demos`,
    and the action gap of each at states as near as new demonstrations' median state gap."""
    x, a = frames(demos)
    xlo, xhi, alo, ahi = x.min(0), x.max(0), a.min(0), a.max(0)
    index = NearestNeighbors(n_neighbors=1).fit(_scale(xlo, xhi, x))
    out: dict[str, Any] = {}
    for name, (qx, qa) in {"takeovers": frames(takeovers, operator_only=True), "new_demos": frames(new_demos)}.items():
        dist, nn = index.kneighbors(_scale(xlo, xhi, qx))
        gap_a = np.linalg.norm(_scale(alo, ahi, qa) - _scale(alo, ahi, a[nn[:, 0]]), axis=1)
        outside = (qa < alo - 1e-6) | (qa > ahi + 1e-6)
        out[name] = {"frames": len(qx), "state_gap": dist[:, 0], "action_gap": gap_a,
                     "actions_outside_range": float(outside.any(axis=1).mean())}
    near = np.quantile(out["new_demos"]["state_gap"], quantile)
    for row in out.values():
        close = row["state_gap"] <= near
        row["action_gap_near"] = float(np.median(row["action_gap"][close])) if close.any() else None
        row["near_share"] = float(close.mean())
        row["state_gap"], row["action_gap"] = float(np.median(row["state_gap"])), float(np.median(row["action_gap"]))
    out["near_state_gap"] = float(near)
    out["reopens_gripper"] = reopened_grasps(takeovers)
    return out


def reopened_grasps(takeovers: LeRobotDataset, gripper: str = "gripper.pos", within_s: float = 0.5) -> float | None:
    """The share of all takeovers that begin with the gripper closed and in which the operator opens it within
    `within_s`: a grasp undone at once, where a demonstration opens only to let go of what it carried (an operator
    who finishes the trial also lets go, later: that is not counted). None without a gripper."""
    starts = takeover_starts(takeovers, gripper, within_s)
    return float(np.mean([undone for _, undone in starts])) if starts else None


def takeover_starts(takeovers: LeRobotDataset, gripper: str = "gripper.pos",
                    within_s: float = 0.5) -> list[tuple[int, bool]] | None:
    """Per takeover, its first operator frame's row and whether the operator undid a grasp there at once (see
    `reopened_grasps`). None without a gripper."""
    if not all(gripper in entry_names(takeovers, f) for f in ("observation.state", "action")):
        return None
    (closed,) = entries(takeovers, "observation.state", gripper, recorded_by=WITH_GRIPPER)
    (opening,) = entries(takeovers, "action", gripper, recorded_by=WITH_GRIPPER)
    operator = flags(takeovers, INTERVENTION)
    first = max(1, round(within_s * takeovers.fps))
    starts = [rows[operator[rows]] for rows in episode_rows(takeovers).values()]
    return [(int(rows[0]), bool(closed[rows[0]] > 0.5 and (opening[rows[:first]] < 0.5).any()))
            for rows in starts if len(rows)]
