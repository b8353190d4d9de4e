"""Dataset lifecycle around a recording: whatever ends it, saved episodes stay intact and the dataset loadable."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

from .recorder import TakeoverRecorder

logger = logging.getLogger(__name__)


@contextmanager
def recording(recorder: TakeoverRecorder) -> Iterator[TakeoverRecorder]:
    """Ctrl-C, a crash or a lost teleop inside drops only the unfinished episode; the dataset is finalized."""
    try:
        yield recorder
    except BaseException as e:
        recorder.drop(f"recording stopped by {type(e).__name__}")
        raise
    finally:
        recorder.close()  # every queued frame and episode is written, then the dataset finalized
        logger.info("dataset %s finalized: %d episodes saved now, %d discarded (too short, or unfinished), %d dropped",
                    recorder.writer.root, recorder.stats.saved, recorder.stats.discarded, recorder.stats.dropped)
