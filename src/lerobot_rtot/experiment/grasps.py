"""How a trousers policy's grasps end, read from its rollouts: on nothing, dropped on the way, or carried over.

Each run of closed gripper commands in an episode is one grasp. It is *empty* if no hem rose off the table while
it lasted, *dropped* if the gripper opened while the lifted hem was still farther from its waist than the place
zone, and *carried* otherwise. A policy that lets go of legs it holds drops; one that closes short of the cloth
makes empty grasps (the takeovers' operator opens those at once and goes back).
"""

from __future__ import annotations

import numpy as np
from lerobot.datasets import LeRobotDataset

from ..sim.tasks.trousers_fold import PLACE_ZONE

LIFTED_M = 0.02  # a hem this high off the table is held up
LEGS = ("left", "right")
OUTCOMES = ("empty", "dropped", "carried")


def _closed_runs(closed: np.ndarray) -> list[tuple[int, int]]:
    """(first, past the last) frame of each run of True."""
    edges = np.flatnonzero(np.diff(np.r_[0, closed.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2], strict=True))


def grasp_outcomes(ds: LeRobotDataset, gripper: str = "gripper.pos") -> dict[str, float]:
    """Grasps per episode by outcome (`OUTCOMES`), over every episode of `ds`."""
    names = ds.features.get("observation.environment_state", {}).get("names") or []
    missing = [f"{leg}.{part}.pos" for leg in LEGS for part in ("hem.x", "hem.y", "hem.z", "waist.x", "waist.y")
               if f"{leg}.{part}.pos" not in names]
    if missing:
        raise ValueError(f"{ds.root} has no trousers landmarks {missing} in observation.environment_state: grasp "
                         "outcomes are read from a trousers_fold rollout recorded with --robot.env_state=true")
    cols = ds.hf_dataset.with_format("numpy")
    env = np.stack(cols["observation.environment_state"]).reshape(ds.num_frames, -1)
    action = np.stack(cols["action"]).reshape(ds.num_frames, -1)
    closed = action[:, ds.features["action"]["names"].index(gripper)] > 0.5
    col = {n: i for i, n in enumerate(names)}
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
