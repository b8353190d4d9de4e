"""How a trousers policy's grasps end, read from its rollouts: on nothing, dropped on the way, or carried over;
and which grasps a round's operator undid.

Each run of closed gripper commands in an episode is one grasp. It is *empty* if no hem rose off the table while
it lasted, *dropped* if the gripper opened while the lifted hem was still farther from its waist than the place
zone, and *carried* otherwise. A policy that lets go of legs it holds drops; one that closes short of the cloth
makes empty grasps (the takeovers' operator opens those at once and goes back).
"""

from __future__ import annotations

import numpy as np
from lerobot.datasets import LeRobotDataset

from ..sim.tasks.trousers_fold import PLACE_ZONE
from .label_consistency import takeover_starts

LIFTED_M = 0.02  # a hem this high off the table is held up
LEGS = ("left", "right")
OUTCOMES = ("empty", "dropped", "carried")


def _closed_runs(closed: np.ndarray) -> list[tuple[int, int]]:
    """(first, past the last) frame of each run of True."""
    edges = np.flatnonzero(np.diff(np.r_[0, closed.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2], strict=True))


def _landmarks(ds: LeRobotDataset) -> tuple[np.ndarray, dict[str, int]]:
    """Every frame's environment state and the column of each landmark; a clear error without them."""
    names = ds.features.get("observation.environment_state", {}).get("names") or []
    missing = [f"{leg}.{part}.pos" for leg in LEGS for part in ("hem.x", "hem.y", "hem.z", "waist.x", "waist.y")
               if f"{leg}.{part}.pos" not in names]
    if missing:
        raise ValueError(f"{ds.root} has no trousers landmarks {missing} in observation.environment_state: grasps "
                         "are read from trousers_fold episodes recorded with --robot.env_state=true")
    env = np.stack(ds.hf_dataset.with_format("numpy")["observation.environment_state"]).reshape(ds.num_frames, -1)
    return env, {n: i for i, n in enumerate(names)}


def undone_grasps(takeovers: LeRobotDataset) -> dict[str, int]:
    """Of a round's takeovers, how many the operator began by opening a closed gripper (`reopened_grasps`), split
    into grasps of nothing (both hems on the table) and grasps that held a hem up."""
    env, col = _landmarks(takeovers)
    starts = takeover_starts(takeovers) or []
    undone = [row for row, opened in starts if opened]
    held = int(sum(max(env[row, col[f"{leg}.hem.z.pos"]] for leg in LEGS) > LIFTED_M for row in undone))
    return {"takeovers": len(starts), "undone": len(undone), "empty": len(undone) - held, "held": held}


def grasp_outcomes(ds: LeRobotDataset, gripper: str = "gripper.pos") -> dict[str, float]:
    """Grasps per episode by outcome (`OUTCOMES`), over every episode of `ds`."""
    env, col = _landmarks(ds)
    cols = ds.hf_dataset.with_format("numpy")
    action = np.stack(cols["action"]).reshape(ds.num_frames, -1)
    closed = action[:, ds.features["action"]["names"].index(gripper)] > 0.5
    hem_z = np.stack([env[:, col[f"{leg}.hem.z.pos"]] for leg in LEGS], axis=1)
    gap = np.stack([np.hypot(env[:, col[f"{leg}.hem.x.pos"]] - env[:, col[f"{leg}.waist.x.pos"]],
                             env[:, col[f"{leg}.hem.y.pos"]] - env[:, col[f"{leg}.waist.y.pos"]]) for leg in LEGS], 1)
    episode = np.asarray(cols["episode_index"])
    counts = dict.fromkeys(OUTCOMES, 0)
    for e in np.unique(episode):
        rows = np.flatnonzero(episode == e)
        for first, stop in _closed_runs(closed[rows]):
            held = hem_z[rows[first:stop]].max(axis=0) > LIFTED_M
            if not held.any():
                counts["empty"] += 1
            elif stop < len(rows) and gap[rows[stop], int(np.argmax(held))] > PLACE_ZONE:
                counts["dropped"] += 1
            else:
                counts["carried"] += 1
    n = len(np.unique(episode))
    return {k: v / n for k, v in counts.items()}
