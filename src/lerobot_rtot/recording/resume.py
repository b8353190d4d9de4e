"""Where a stopped recording goes on (`rtot-record --resume=true`, and a round's collection after a kill).

Every saved episode carries its rollout, its trial (in simulation) and the recording's counts, as of the save
and as of its rollout's start (`TakeoverRecorder.new_rollout`). A recording goes on after the rollout of its
last saved episode, from the counts at that save. In simulation a rollout is a seeded trial that plays again
the same, but a stopped one cannot go on from the middle (its physics state is not saved): unless its last
episode ended the rollout, that rollout is played again from its start and the episodes saved from it are
taken out first, so the resumed recording holds what an uninterrupted one would (not its takeovers twice).
With a person nothing is taken out: their takeovers do not play again.

Rollouts that saved nothing leave no episode to go on from, so the recorder also notes each finished rollout
(`ROLLOUTS`, with the counts and the episodes handed to the writer by then): where every one of those episodes
is on disk, the recording goes on after the last finished rollout, not after the last saved episode's. A
simulated round that asks rarely (one takeover per ten rollouts) then replays none of the rollouts it finished.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import write_json
from ..datasets import DatasetRef, subset
from ..datasets.spool import interrupted, restore
from ..episode_meta import ROLLOUTS, read_episode_meta
from ..takeover.recorder import Ending, RecorderStats, SavedEpisode

logger = logging.getLogger(__name__)

# an episode that ended with its rollout: nothing of that rollout is left to record
ROLLOUT_ENDS = (Ending.EPISODE_END, Ending.ROLLOUT_END, Ending.TIME_LIMIT)


@dataclass
class ResumePoint:
    """Go on at `rollout` (its trial `trial` in simulation) with `stats` counted so far, once `keep` (the
    episodes that stay) is all the dataset holds (`apply`)."""

    rollout: int = 0
    stats: RecorderStats = field(default_factory=RecorderStats)
    keep: list[int] = field(default_factory=list)
    trial: dict[str, Any] | None = None
    total: int = 0  # episodes the dataset holds now

    def apply(self, ref: DatasetRef) -> None:
        """Take out the episodes of the rollout that plays again (none, with a person); a dataset left with no
        episode is removed (LeRobot cannot go on with one: the recording starts it anew)."""
        if not ref.path.exists() or 0 < len(self.keep) == self.total:
            return  # a new recording, or nothing to take out
        if self.total:
            logger.info("taking out episodes %s of %s: their rollout %d plays again from its start",
                        list(range(len(self.keep), self.total)), ref.path, self.rollout)
        if self.keep:
            subset(ref, ref, episodes=self.keep, overwrite=True)
        else:
            shutil.rmtree(ref.path)


def _counts(row: dict[str, Any], key: str) -> tuple[int, int]:
    counts = row.get(key)
    if counts is None:
        raise ValueError(f"episode {row['episode_index']} was recorded before recordings could be resumed (it has "
                         f"no {key!r}): start a new dataset (another --dataset.root)")
    return counts["discarded"], counts["policy_frames"]


def note_rollouts(root: Path, rollouts: int, stats: RecorderStats) -> None:
    """The first `rollouts` rollouts are finished, with `stats` counted; noted once the writer has made the
    dataset (before, there is nothing to go on with, and a folder of ours would stop it being created)."""
    if (root / "meta" / "info.json").is_file():
        write_json(root / ROLLOUTS, {"rollouts": rollouts, "episodes": len(stats.kept), **stats.counts()})


def resume_point(ref: DatasetRef, replays: bool) -> ResumePoint:
    """Where the recording in `ref` goes on; `replays`: whether a rollout plays again the same (simulation).
    A dataset whose writer was killed is first taken back to its last durable episode and given the ones its
    writer had spooled (`datasets.spool.restore`)."""
    if interrupted(ref.path):
        removed, saved = restore(ref.repo_id, ref.path)
        logger.warning("%s: its writer did not end normally; taken back to its last durable episode (removed: "
                       "%s) and %d spooled episodes saved after it", ref.path, ", ".join(removed) or "nothing",
                       len(saved))
    rows = read_episode_meta(ref.path)
    total = ref.info().total_episodes
    if sorted(rows) != list(range(total)):
        raise ValueError(f"{ref.path} holds {total} episodes and RTOT facts for {len(rows)}: it was not recorded by "
                         "rtot-record (or was edited since); start a new dataset (another --dataset.root)")
    noted = json.loads(path.read_text()) if (path := ref.path / ROLLOUTS).is_file() else None
    if noted is not None and noted["episodes"] == total:  # every episode handed by then is on disk, none after
        rollout, keep, trial = noted["rollouts"], list(range(total)), None
        discarded, policy_frames = noted["discarded"], noted["policy_frames"]
    elif not rows:
        return ResumePoint()
    else:
        last = rows[total - 1]
        done = last.get("reason") in ROLLOUT_ENDS or not replays
        rollout, trial = last["rollout"] + done, None if done else last.get("trial")
        keep = [i for i in range(total) if done or rows[i]["rollout"] < last["rollout"]]
        discarded, policy_frames = _counts(last, "counts" if done else "rollout_counts")
    kept = [SavedEpisode(i, rows[i]["context_frames"], rows[i]["operator_frames"], rows[i]["takeover_start_s"],
                         rows[i]["takeover_stop_s"]) for i in keep]
    stats = RecorderStats(kept=kept, saved=len(kept), discarded=discarded, policy_frames=policy_frames)
    return ResumePoint(rollout, stats, keep, trial, total)
