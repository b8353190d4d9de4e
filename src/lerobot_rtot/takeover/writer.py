"""A thread that owns the dataset while recording, so writes never stall the control loop.

The loop enqueues frames and episode boundaries; one worker applies them in order (LeRobotDataset is not
thread-safe, and here only the worker touches it). Flushing the context buffer at a press and encoding the
episode at a release then cost the control tick a queue append. An error in the worker is raised in the
loop at its next call, and `close` waits for every queued write before the dataset is finalized.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from typing import Any

from lerobot.datasets import LeRobotDataset

logger = logging.getLogger(__name__)

_STOP = object()


class DatasetWriter:
    def __init__(self, dataset: LeRobotDataset) -> None:
        self.dataset = dataset
        self._jobs: queue.Queue = queue.Queue()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._work, name="rtot-dataset-writer", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while (job := self._jobs.get()) is not _STOP:
            if self._error is None:
                try:
                    job()
                except BaseException as e:  # kept for the loop to raise; later jobs are skipped
                    self._error = e
                    logger.exception("dataset write failed")

    def _submit(self, job: Callable[[], Any]) -> None:
        if self._error is not None:
            raise RuntimeError("writing the dataset failed; recording stopped") from self._error
        self._jobs.put(job)

    def add_frame(self, frame: dict) -> None:
        self._submit(lambda: self.dataset.add_frame(frame))

    def save_episode(self, then: Callable[[], None] | None = None) -> None:
        """Save the buffered episode; `then` runs after it is on disk (e.g. to write its metadata)."""
        def job() -> None:
            self.dataset.save_episode()
            if then is not None:
                then()
        self._submit(job)

    def clear_episode(self) -> None:
        self._submit(self.dataset.clear_episode_buffer)

    def close(self) -> None:
        """Wait for every queued write; re-raise a write error."""
        if self._thread.is_alive():
            self._jobs.put(_STOP)
            self._thread.join()
        if self._error is not None:
            raise RuntimeError("writing the dataset failed") from self._error

    @property
    def fps(self) -> int:
        return self.dataset.fps
