"""How a trousers policy's grasps end, read from its rollouts: on nothing, dropped on the way, or carried over;
which grasps a round's operator undid, whether its takeovers leave the legs folded, and which of the score's
picks and places a policy's rollouts end without.

Each run of closed gripper commands in an episode is one grasp. It is *empty* if no hem rose off the table while
it lasted, *dropped* if the gripper opened while the lifted hem was still farther from its waist than the place
zone, and *carried* otherwise. A policy that lets go of legs it holds drops; one that closes short of the cloth
makes empty grasps (the takeovers' operator opens those at once and goes back).
"""

from __future__ import annotations

import numpy as np
from lerobot.datasets import LeRobotDataset

from ..columns import column, entries, entry_names, episode_rows, flags
from ..episode_meta import read_episode_meta
from ..schema import INTERVENTION
from ..sim.tasks.trousers_fold.trousers_fold import GRASP_R, PLACE_TOL, PLACE_ZONE, TrousersFold
from .label_consistency import WITH_GRIPPER, takeover_starts

LIFTED_M = 0.02  # a hem this high off the table is held up
LEGS = ("left", "right")
OUTCOMES = ("empty", "dropped", "carried")
RECORDED_BY = "trousers_fold episodes recorded with --robot.state=tcp --robot.env_state=true"


def _closed_runs(closed: np.ndarray) -> list[tuple[int, int]]:
    """(first, past the last) frame of each run of True."""
    edges = np.flatnonzero(np.diff(np.r_[0, closed.astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2], strict=True))


def _landmarks(ds: LeRobotDataset) -> dict[str, np.ndarray]:
    """Every frame's hem and waist coordinates on the table, by name ("left.hem.z"); a clear error without them.
    Since trousers_fold's revision 2 the environment state holds them less the tool's position (in
    `observation.state`, "left.hem.dz.pos"); datasets recorded before hold them as they are ("left.hem.z.pos")."""
    env_names, state_names = entry_names(ds, "observation.environment_state"), entry_names(ds, "observation.state")
    # each landmark's name, its offset column and the tool's coordinate that offset is taken from
    wanted = {n.removesuffix(".pos").replace(".d", "."): (n, f"ee.{n[-5]}.pos")
              for n in TrousersFold.env_state_names if ".knee." not in n}
    seen_from_tool = all(o in env_names and t in state_names for o, t in wanted.values())
    if not seen_from_tool:  # recorded before the revision (or without landmarks: the error names the flags)
        return dict(zip(wanted, entries(ds, "observation.environment_state", *(f"{w}.pos" for w in wanted),
                                        recorded_by=RECORDED_BY), strict=True))
    env = column(ds, "observation.environment_state")
    state = column(ds, "observation.state")
    return {w: env[:, env_names.index(o)] + state[:, state_names.index(t)] for w, (o, t) in wanted.items()}


def _hem_to_waist(at: dict[str, np.ndarray]) -> np.ndarray:
    """Frames × legs: how far each leg's hem lies from its waist on the table (xy), as the task scores a place."""
    return np.stack([np.hypot(at[f"{leg}.hem.x"] - at[f"{leg}.waist.x"], at[f"{leg}.hem.y"] - at[f"{leg}.waist.y"])
                     for leg in LEGS], axis=1)


def undone_grasps(takeovers: LeRobotDataset) -> dict[str, int]:
    """Of a round's takeovers, how many the operator began by opening a closed gripper (`reopened_grasps`), split
    into grasps of nothing (both hems on the table) and grasps that held a hem up."""
    at = _landmarks(takeovers)
    starts = takeover_starts(takeovers) or []
    undone = [row for row, opened in starts if opened]
    held = int(sum(max(at[f"{leg}.hem.z"][row] for leg in LEGS) > LIFTED_M for row in undone))
    return {"takeovers": len(starts), "undone": len(undone), "empty": len(undone) - held, "held": held}


def grasp_outcomes(ds: LeRobotDataset, gripper: str = "gripper.pos") -> dict[str, float]:
    """Grasps per episode by outcome (`OUTCOMES`), over every episode of `ds`."""
    at = _landmarks(ds)
    (closing,) = entries(ds, "action", gripper, recorded_by=WITH_GRIPPER)
    closed = closing > 0.5
    hem_z = np.stack([at[f"{leg}.hem.z"] for leg in LEGS], axis=1)
    gap = _hem_to_waist(at)
    counts = dict.fromkeys(OUTCOMES, 0)
    episodes = episode_rows(ds)
    for rows in episodes.values():
        for first, stop in _closed_runs(closed[rows]):
            held = hem_z[rows[first:stop]].max(axis=0) > LIFTED_M
            if not held.any():
                counts["empty"] += 1
            elif stop < len(rows) and gap[rows[stop], int(np.argmax(held))] > PLACE_ZONE:
                counts["dropped"] += 1
            else:
                counts["carried"] += 1
    return {k: v / len(episodes) for k, v in counts.items()}


def takeover_folds(takeovers: LeRobotDataset) -> dict[str, int]:
    """Of a round's takeovers, how many end with both legs lying on their waists (`folded`), and how many legs that
    lay there when the operator took over lie off them at the end (`unfolded`: the operator undid a fold). A takeover
    is a demonstration; one that ends unfolded teaches a policy to leave the trousers so."""
    on_waist = _hem_to_waist(_landmarks(takeovers)) < PLACE_TOL
    operator = flags(takeovers, INTERVENTION)
    counts = {"takeovers": 0, "folded": 0, "unfolded": 0}
    for rows in episode_rows(takeovers).values():
        if not operator[rows].any():
            continue
        press, end = rows[np.argmax(operator[rows])], rows[-1]
        counts["takeovers"] += 1
        counts["folded"] += int(on_waist[end].all())
        counts["unfolded"] += int((on_waist[press] & ~on_waist[end]).sum())
    return counts


def missing_parts(rollouts: LeRobotDataset, gripper: str = "gripper.pos") -> dict[str, float]:
    """Per rollout, the places its last frame lacks (a hem off its waist, or still in the fingers), those of them
    short by less than the place zone (`short`: laid, not far enough), and the picks the score lacks besides (a leg
    laid over without its hem held all the way: grasped above it, or pushed). The score is read from each
    episode's record (`score`), so this takes an evaluation's rollouts."""
    at = _landmarks(rollouts)
    gap = _hem_to_waist(at)
    grip, *tool = entries(rollouts, "observation.state", gripper, *(f"ee.{c}.pos" for c in "xyz"),
                          recorded_by=RECORDED_BY)
    closed, tool = grip > 0.5, np.stack(tool, axis=1)
    in_fingers = np.stack([np.linalg.norm(np.stack([at[f"{leg}.hem.{c}"] for c in "xyz"], axis=1) - tool, axis=1)
                           for leg in LEGS], axis=1) < GRASP_R
    held = closed[:, None] & in_fingers
    placed = (gap < PLACE_TOL) & ~held
    scores = read_episode_meta(rollouts.root)
    counts = {"places": 0, "short": 0, "picks": 0}
    episodes = episode_rows(rollouts)
    for e, rows in episodes.items():
        last = rows[-1]
        counts["places"] += int(2 - placed[last].sum())
        counts["short"] += int((~placed[last] & ~held[last] & (gap[last] < PLACE_ZONE)).sum())
        counts["picks"] += int(2 - (round(scores[e]["score"] / 0.25) - placed[last].sum()))
    return {k: v / len(episodes) for k, v in counts.items()}
