"""A process that owns the dataset while recording, so writes never stall the control loop.

The loop sends frames and episode boundaries through a queue; the writer process creates the LeRobotDataset,
applies them in order, and finalizes it at `close`. In a thread the same work (episode statistics, parquet,
video) contends for the GIL and, on a 2-core machine, stretched the tick that saved an episode to ~150 ms;
in its own process the press that flushes the context buffer and the release that saves the episode cost
the control tick a queue put. The writer ignores Ctrl-C (the terminal sends it to the whole process group):
the recording session decides what an interrupt means and then closes the writer, which finalizes; if the
recording process dies outright (even mid-message), the writer's watchdog finalizes what was saved and exits.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import signal
import threading
import time
from pathlib import Path
from typing import Any

from ..episode_meta import append_episode_meta
from ..threads import writer_cores

# The control loop comes first: the writer (and the video encoders it starts, which inherit both) runs niced,
# on the cores the loop's thread pools leave (threads.py), so it never preempts the loop.
WRITER_NICENESS = 10


class _Owner:
    """The dataset and the one lock under which it is touched: by the job loop, or, if the recorder dies,
    by the watchdog, which then finalizes and ends the process. (A recorder killed while its queue was
    writing a frame leaves half a message in the pipe: the job loop would wait on it forever.)"""

    def __init__(self, ds) -> None:
        self.ds, self.lock, self.finalized = ds, threading.Lock(), False

    def finalize(self) -> str | None:
        with self.lock:
            if self.finalized:
                return None
            self.finalized = True
            try:
                self.ds.finalize()
            except BaseException as e:
                return f"finalizing failed: {e!r}"
            return None

    def watch(self, parent: int) -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        self.finalize()  # the recorder died: keep what was saved, finalized
        os._exit(0)


def _serve(create_kwargs: dict[str, Any], jobs: mp.Queue, results: mp.Queue) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(WRITER_NICENESS)
    os.sched_setaffinity(0, writer_cores())
    parent = os.getppid()
    from lerobot.datasets import LeRobotDataset

    try:
        owner = _Owner(LeRobotDataset.create(**create_kwargs))
    except BaseException as e:
        results.put(("error", f"creating the dataset failed: {e!r}"))
        return
    threading.Thread(target=owner.watch, args=(parent,), daemon=True, name="parent-watch").start()
    results.put(("ready", owner.ds.num_episodes))
    error = None
    while True:
        kind, payload = jobs.get()
        if kind == "close":
            results.put(("closed", owner.finalize() or error))
            return
        if error is not None:
            continue  # after a failure nothing more is written; saved episodes stay as they are
        with owner.lock:
            try:
                if kind == "add":
                    for frame in payload:
                        owner.ds.add_frame(frame)
                elif kind == "save":
                    owner.ds.save_episode()
                    append_episode_meta(owner.ds.root, **payload)
                elif kind == "clear":
                    owner.ds.clear_episode_buffer()
            except BaseException as e:
                error = f"{kind} failed: {e!r}"
                results.put(("error", error))


class DatasetWriter:
    """Creates `LeRobotDataset.create(**create_kwargs)` in a writer process and feeds it."""

    def __init__(self, create_kwargs: dict[str, Any], start_timeout_s: float = 300.0) -> None:
        ctx = mp.get_context("spawn")  # a forked child would inherit the renderer's GL context
        self.fps = int(create_kwargs["fps"])
        self.root = Path(create_kwargs["root"])
        self._jobs, self._results = ctx.Queue(), ctx.Queue()
        # not a daemon: LeRobot may encode videos in child processes of its own; if this process dies, the
        # writer notices, finalizes the dataset and exits
        self._proc = ctx.Process(target=_serve, args=(create_kwargs, self._jobs, self._results),
                                 name="rtot-dataset-writer")
        self._proc.start()
        kind, value = self._results.get(timeout=start_timeout_s)
        if kind != "ready":
            self._proc.join()
            raise RuntimeError(value)
        self.num_episodes = value
        self._error: str | None = None

    def _put(self, kind: str, payload: Any = None) -> None:
        try:
            while True:
                kind_, value = self._results.get_nowait()
                if kind_ == "error":
                    self._error = value
        except queue.Empty:
            pass
        if self._error is not None:
            raise RuntimeError(f"writing the dataset failed ({self._error}); recording stopped, saved episodes "
                               "are intact")
        self._jobs.put((kind, payload))

    def add_frames(self, frames: list[dict]) -> None:
        """Queue frames for the current episode, in one message (a context flush costs the tick one put)."""
        if frames:
            self._put("add", frames)

    def add_frame(self, frame: dict) -> None:
        self.add_frames([frame])

    def save_episode(self, **meta: Any) -> None:
        """Save the buffered episode and then append `meta` (with its `episode_index`) beside it."""
        self._put("save", meta)

    def clear_episode(self) -> None:
        self._put("clear")

    def close(self) -> None:
        """Write everything queued, finalize the dataset, stop the process; re-raise a write error."""
        if not self._proc.is_alive():
            if self._proc.exitcode:
                raise RuntimeError(f"the dataset writer process died (exit code {self._proc.exitcode})")
            return
        self._jobs.put(("close", None))
        while True:
            kind, value = self._results.get()
            if kind == "closed":
                break
            self._error = value
        self._proc.join()
        if value or self._error:
            raise RuntimeError(f"writing the dataset failed: {value or self._error}")
