"""How pen-in-box's takeovers begin, read from a round's takeovers: what the policy had done when the operator came in.

At each takeover's first operator frame: *dropped* if the pen rose off the table in the context before it (it was
carried, then lost); otherwise, with the gripper closed on nothing, *risen without it* if the hand has risen above
the pen (the grasp missed and the policy lifted anyway: the miss is in the context), or *closed low* (still at the
pen's height); or *open*. On the state lane's rounds the missed grasps closed at the pen (1-2 cm above it, mostly
within 2 cm of its centre line). The operator who comes in after a missed grasp labels the regrasp, never the
grasp where it failed; one asked for earlier labels the grasp itself.
"""

from __future__ import annotations

import numpy as np
from lerobot.datasets import LeRobotDataset

from ..schema import INTERVENTION
from ..sim.tasks.pen_in_box.pen_in_box import PEN_R

LIFTED_Z = PEN_R + 0.02  # the pen's centre this high has been lifted (the task's own `lifted`)
RISEN_M = 0.05  # the tool this far above the pen: the hand rose without it
OPENINGS = ("dropped", "risen_without", "closed_low", "open")


def _columns(ds: LeRobotDataset, feature: str, *wanted: str) -> list[np.ndarray]:
    """The named entries of `feature`, every frame, the feature read once."""
    names = ds.features.get(feature, {}).get("names") or []
    if missing := [n for n in wanted if n not in names]:
        raise ValueError(f"{ds.root} has no {missing} in {feature}: takeover openings are read from pen_in_box "
                         "takeovers recorded with --robot.state=tcp --robot.env_state=true")
    values = np.stack(ds.hf_dataset.with_format("numpy")[feature]).reshape(ds.num_frames, -1)
    return [values[:, names.index(n)] for n in wanted]


def takeover_openings(takeovers: LeRobotDataset, closed_above: float = 0.5) -> dict[str, int]:
    """How many of a round's takeovers begin in each of `OPENINGS`, and how many there are (`takeovers`)."""
    pen_z, dz = _columns(takeovers, "observation.environment_state", "pen.z.pos", "pen.dz.pos")
    (gripper,) = _columns(takeovers, "observation.state", "gripper.pos")
    closed = gripper > closed_above
    cols = takeovers.hf_dataset.with_format("numpy")
    operator, episode = np.asarray(cols[INTERVENTION]).reshape(-1).astype(bool), np.asarray(cols["episode_index"])
    counts = dict.fromkeys(OPENINGS, 0)
    for e in np.unique(episode):
        rows = np.flatnonzero(episode == e)
        if not (mine := rows[operator[rows]]).size:
            continue
        first = mine[0]
        context = rows[rows < first]
        if (pen_z[context] > LIFTED_Z).any():
            kind = "dropped"
        elif not closed[first]:
            kind = "open"
        else:
            kind = "risen_without" if -dz[first] >= RISEN_M else "closed_low"
        counts[kind] += 1
    return {"takeovers": sum(counts.values()), **counts}
