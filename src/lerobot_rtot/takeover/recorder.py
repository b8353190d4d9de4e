"""Episode assembly: pre-takeover context from the writer's ring of policy frames, then the operator's frames,
as one episode.

Frames go, through the `DatasetWriter` process, into LeRobot's episode buffer as they arrive, and an episode is
written by `save_episode` when it ends; it is reported saved only once the writer has it on disk. An episode
that is cut short (shutdown, a teleop that disconnects) is dropped, never half-written, so every saved episode
stays intact.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..schema import rtot_frame
from .context_buffer import check_context_s, context_capacity
from .writer import DatasetWriter

logger = logging.getLogger(__name__)


class Ending(StrEnum):
    """How an episode ended, saved as its metadata's `reason`: what a round's report counts and what a resumed
    recording reads to know whether the rollout it came from was over."""

    RELEASE = "release"  # the operator let go: the policy drives on
    ROLLOUT_END = "rollout_end"  # the rollout ended under the operator's hand (in simulation: the trial done)
    TIME_LIMIT = "time_limit"  # the trial's time limit cut it while the operator drove: a correction unfinished
    EPISODE_END = "episode_end"  # a demonstration recorded to its end (no policy)


@dataclass
class SavedEpisode:
    index: int
    context_frames: int
    operator_frames: int
    start_s: float  # rollout time of the first operator frame
    stop_s: float  # rollout time just after the last operator frame


@dataclass
class RecorderStats:
    kept: list[SavedEpisode] = field(default_factory=list)  # handed to the writer (saved once it says so)
    saved: int = 0  # on disk
    discarded: int = 0  # shorter than the minimum, or unfinished where those are not kept
    dropped: int = 0  # cut short by a shutdown or a lost teleop
    policy_frames: int = 0  # ticks the policy drove: what a rate of takeovers per second it drives counts over

    def counts(self) -> dict[str, int]:
        """What a resumed recording counts on from (`recording.resume`)."""
        return {"discarded": self.discarded, "policy_frames": self.policy_frames}


# LeRobot 0.6.1's streaming encoder computes no image statistics for a one-frame video, and the episode
# metadata then fails to write (for every later episode too): a one-frame episode is never saved.
MIN_EPISODE_FRAMES = 2


class TakeoverRecorder:
    """Feeds a LeRobotDataset from a stream of ticks.

    `policy_frame` hands what the policy did to the writer, which holds the last `context_s` seconds of it; the
    first `operator_frame` of a segment opens the episode with that context, flagged `takeover.context`, then
    the operator's frames follow; `end` saves the episode, or discards it if the operator drove fewer than
    `min_operator_s` seconds.
    """

    def __init__(self, writer: DatasetWriter, task: str, n_actions: int, context_s: float = 0.0,
                 min_operator_s: float = 0.0, meta: dict[str, Any] | None = None,
                 stats: RecorderStats | None = None) -> None:
        """`stats`: what a resumed recording had counted (`recording.resume`)."""
        check_context_s(context_s)
        self.writer, self.task, self.n_actions = writer, task, n_actions
        self.next_index = writer.num_episodes
        self.context_s = context_s
        self.capacity: int | None = None  # context frames the writer holds, set by the first policy frame
        self.buffered = 0  # context frames the writer holds now
        self.min_frames = max(1, round(min_operator_s * writer.fps))
        self.meta = dict(meta or {})
        self.rollout_facts: dict[str, Any] = {}  # of the rollout under way, in each episode saved from it
        self.stats = stats or RecorderStats()
        self._kept: dict[int, SavedEpisode] = {}  # handed over, not yet on disk
        self._reported = 0  # of the writer's `on_disk`
        self._reset()

    def _reset(self) -> None:
        self.active, self.context_frames, self.operator_frames = False, 0, 0
        self.start_s = self._last_t = 0.0

    def policy_frame(self, frame: dict[str, np.ndarray], policy_action: np.ndarray,
                     ood_distance: float = float("nan")) -> None:
        self.stats.policy_frames += 1
        if self.capacity == 0:
            return
        extra = rtot_frame(self.n_actions, intervention=False, context=True, policy_action=policy_action,
                           ood_distance=ood_distance)
        frame = {**frame, **extra, "task": self.task}
        if self.capacity is None:
            self.capacity = context_capacity(self.context_s, self.writer.fps, frame)
            self.writer.keep_context(self.capacity)
            if self.capacity == 0:
                return
        self.writer.add_context(frame)
        self.buffered = min(self.buffered + 1, self.capacity)

    @property
    def context_fill(self) -> float:
        """How full the context is, 0..1."""
        return self.buffered / self.capacity if self.capacity else 0.0

    def operator_frame(self, frame: dict[str, np.ndarray], t: float, ood_distance: float = float("nan")) -> None:
        if not self.active:
            if self.buffered:
                self.writer.begin_episode()
            self.active, self.context_frames, self.start_s = True, self.buffered, t
            self.buffered = 0
        self.writer.add_frame({**frame, **rtot_frame(self.n_actions, intervention=True, ood_distance=ood_distance),
                               "task": self.task})
        self.operator_frames += 1
        self._last_t = t

    def end(self, reason: Ending, **fields: Any) -> SavedEpisode | None:
        """Close the current segment: save it as an episode (with `reason` and `fields` in its metadata) or discard
        it."""
        if not self.active:
            return None
        if self.operator_frames < self.min_frames or self.context_frames + self.operator_frames < MIN_EPISODE_FRAMES:
            self.discard(f"shorter than the minimum of {self.min_frames} ticks (--min_takeover_s) or "
                         f"{MIN_EPISODE_FRAMES} frames")
            return None
        ep = SavedEpisode(self.next_index, self.context_frames, self.operator_frames, self.start_s,
                          self._last_t + 1.0 / self.writer.fps)
        self.writer.save_episode(episode_index=ep.index, **self.meta, **self.rollout_facts,
                                 context_frames=ep.context_frames, operator_frames=ep.operator_frames,
                                 takeover_start_s=ep.start_s, takeover_stop_s=ep.stop_s, counts=self.stats.counts(),
                                 reason=str(reason), **fields)
        self.next_index += 1
        self.stats.kept.append(ep)
        self._kept[ep.index] = ep
        self._reset()
        return ep

    def discard(self, why: str) -> None:
        """Close the current segment without saving it: the operator's correction is not a demonstration."""
        if not self.active:
            return
        logger.info("takeover of %d ticks (+ %d context) discarded: %s", self.operator_frames, self.context_frames,
                    why)
        self.writer.clear_episode()
        self.stats.discarded += 1
        self._reset()

    def _report(self) -> None:
        """Log what the writer has put on disk since the last report (any of its polls may have taken the news,
        the tick's or a queue put's)."""
        for index in self.writer.on_disk[self._reported:]:
            self._reported += 1
            ep = self._kept.pop(index)
            self.stats.saved += 1
            logger.info("episode %d saved: %d context + %d operator frames", ep.index, ep.context_frames,
                        ep.operator_frames)

    def poll(self) -> None:
        """Once a tick: report what the writer has saved since, and stop the recording if it failed or died."""
        self.writer.poll()
        self._report()

    def close(self) -> None:
        """Write everything handed over, finalize the dataset and report the last saves."""
        self.writer.close()
        self._report()

    def drop(self, why: str) -> None:
        """Abandon the current segment (nothing of it is written); saved episodes are untouched."""
        if self.active:
            logger.warning("unfinished episode of %d frames dropped: %s", self.context_frames + self.operator_frames,
                           why)
            self.writer.clear_episode()
            self.stats.dropped += 1
            self._reset()
        self.forget_context()

    def new_rollout(self, **facts: Any) -> None:
        """A rollout starts: the last one's context must not open its first takeover, and each episode saved from
        it carries `facts` (which rollout it was and, in simulation, which trial), so a takeover can be traced to
        the trial it corrected, and the counts so far, so a recording can go on at this rollout."""
        self.forget_context()
        self.rollout_facts = {**facts, "rollout_counts": self.stats.counts()}

    def forget_context(self) -> None:
        """The segment was dropped, or a rollout starts: this context must not open the next takeover."""
        if self.buffered:
            self.writer.forget_context()
            self.buffered = 0
