"""How pen-in-box's takeovers begin, read from a round's takeovers: what the policy had done when the operator came in.

At each takeover's first operator frame: *dropped* if the pen rose off the table in the context before it (it was
carried, then lost); otherwise, with the gripper closed on nothing, *risen without it* if the hand has risen above
the pen (the grasp missed and the policy lifted anyway: the miss is in the context), or *closed low* (still at the
pen's height); or *open*. On the state lane's rounds the missed grasps closed at the pen (1-2 cm above it, mostly
within 2 cm of its centre line). The operator who comes in after a missed grasp labels the regrasp, never the
grasp where it failed; one asked for earlier labels the grasp itself.
"""

from __future__ import annotations

from lerobot.datasets import LeRobotDataset

from ..columns import entries, episode_rows, flags
from ..schema import INTERVENTION
from ..sim.tasks.pen_in_box.pen_in_box import PEN_R

LIFTED_Z = PEN_R + 0.02  # the pen's centre this high has been lifted (the task's own `lifted`)
RISEN_M = 0.05  # the tool this far above the pen: the hand rose without it
OPENINGS = ("dropped", "risen_without", "closed_low", "open")
RECORDED_BY = "pen_in_box takeovers recorded with --robot.state=tcp --robot.env_state=true"


def takeover_openings(takeovers: LeRobotDataset, closed_above: float = 0.5) -> dict[str, int]:
    """How many of a round's takeovers begin in each of `OPENINGS`, and how many there are (`takeovers`)."""
    pen_z, dz = entries(takeovers, "observation.environment_state", "pen.z.pos", "pen.dz.pos", recorded_by=RECORDED_BY)
    (gripper,) = entries(takeovers, "observation.state", "gripper.pos", recorded_by=RECORDED_BY)
    closed = gripper > closed_above
    operator = flags(takeovers, INTERVENTION)
    counts = dict.fromkeys(OPENINGS, 0)
    for rows in episode_rows(takeovers).values():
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
