"""Dataset lifecycle around a recording: whatever ends it, saved episodes stay intact and the dataset loadable."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

from lerobot.datasets import LeRobotDataset

from .recorder import TakeoverRecorder

logger = logging.getLogger(__name__)


@contextmanager
def recording(dataset: LeRobotDataset, recorder: TakeoverRecorder) -> Iterator[TakeoverRecorder]:
    """Ctrl-C, a crash or a lost teleop inside drops only the unfinished episode; the dataset is finalized."""
    try:
        yield recorder
    except BaseException as e:
        recorder.drop(f"recording stopped by {type(e).__name__}")
        raise
    finally:
        try:
            recorder.writer.close()  # every queued frame and episode reaches the dataset first
        finally:
            dataset.finalize()
        logger.info("dataset %s finalized: %d episodes (%d saved now, %d discarded as too short, %d dropped)",
                    dataset.root, dataset.num_episodes, len(recorder.stats.saved), recorder.stats.discarded,
                    recorder.stats.dropped)
