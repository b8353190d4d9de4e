"""A process that owns the dataset while recording, so writes never stall the control loop.

The loop sends frames and episode boundaries through a queue; the writer process creates the LeRobotDataset,
applies them in order, acknowledges each saved episode once it is durable (saves queued behind one another share
one durable step), and finalizes the dataset at `close`. In a thread the same
work (episode statistics, parquet, video) contends for the GIL and, on a 2-core machine, stretched the tick that
saved an episode to ~150 ms; in its own process the release that saves the episode costs the control tick a queue
put. The writer also holds the pre-takeover context (context_buffer.py): policy frames arrive one per tick, and the
press that turns them into an episode's first frames sends a marker, not the frames. The writer ignores Ctrl-C (the
terminal sends it to the whole process group): the recording session decides what an interrupt means and then
closes the writer, which finalizes. A thread of the writer reads the queue as jobs come and spools each episode to
disk (`_Inbox`), so nothing handed back waits in the recorder behind slow saves, and a writer killed with a backlog
leaves its handed-back episodes for a repair to save. If the recording process dies outright, the writer still
writes every episode it was sent, then finalizes and exits; if it died mid-message (half a frame in the pipe), the
watchdog ends the input.

Writers are forked from a server process (multiprocessing's forkserver) that the first writer of a process starts
with LeRobot's dataset modules imported: a freshly spawned writer spent seconds importing torch and `datasets`
(4–6 s on 2 cores) before the dataset was open; forked from the server, the next one is ready in a tenth of a
second. The server is a fresh interpreter, not a fork of the recorder, so no renderer's GL context is inherited,
and it exits after the recorder and its writers. A writer is given the recorder's environment as it is when the
writer starts; settings a library reads once at import (the `datasets` cache folder) are the server's, from the
first writer on."""

from __future__ import annotations

import contextlib
import functools
import inspect
import multiprocessing as mp
import os
import queue
import shutil
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..datasets.commit import commit, drop
from ..datasets.spool import EpisodeSpool
from ..episode_meta import save_episode
from ..lerobot_internals import episodes_loaded_by
from ..threads import forbid_realtime, writer_cores
from .context_buffer import ContextRing

# A read of the job queue that has not returned after this long, with the recorder gone, is stuck on half a
# message (the job loop's reads otherwise time out every READ_S).
READ_S, HALF_MESSAGE_S = 0.5, 2.0
# Saves queued behind one another (a backlog: the loop ends episodes faster than a durable save takes) share one
# durable step (finalize, commit, resume: most of a save's cost) for at most this long; at any human pace each
# save has its own.
BATCH_S = 0.5
# What the server the writers are forked from imports once (a module it cannot import is skipped, as
# multiprocessing does): this module and what a writer opens the dataset with.
PRELOAD = ["lerobot_rtot.takeover.writer", "lerobot.datasets", "datasets", "pyarrow.parquet"]
# The control loop comes first: the writer (and the video encoders it starts, which inherit both) runs niced,
# on the cores the loop's thread pools leave (threads.py), so it never preempts the loop.
WRITER_NICENESS = 10


@dataclass(frozen=True)
class AddFrame:
    """A frame of the current episode."""
    frame: dict[str, Any]


@dataclass(frozen=True)
class AddContext:
    """A frame the policy drove: held in the context ring, the oldest beyond its capacity dropped."""
    frame: dict[str, Any]


@dataclass(frozen=True)
class KeepContext:
    frames: int  # the ring's capacity (0: no context)


@dataclass(frozen=True)
class BeginEpisode:
    """The held context frames become the current episode's first frames."""


@dataclass(frozen=True)
class ForgetContext:
    pass


@dataclass(frozen=True)
class ClearEpisode:
    """The current episode's frames are dropped, unsaved."""


@dataclass(frozen=True)
class SaveEpisode:
    meta: dict[str, Any] = field(default_factory=dict)  # its `episode_index` and the facts appended beside it


@dataclass(frozen=True)
class Close:
    pass


Job = AddFrame | AddContext | KeepContext | BeginEpisode | ForgetContext | ClearEpisode | SaveEpisode | Close


@dataclass(frozen=True)
class _Gone:
    """The recorder died: what it sent is all there is."""


class _Inbox:
    """The recorder's jobs, read by a thread of their own as fast as they come, at the priority the writer started
    with: the saves (niced, and slow on a busy machine) never hold them in the recorder's queue, where a kill of
    the recorder would lose them. The thread keeps the pre-takeover context, resolves a press into the frames it
    begins the episode with, and spools every frame of the episode (datasets/spool.py), so a hand-back is on
    disk as soon as it is read, whatever the saves' backlog. If the recorder dies while writing a message (half a
    frame in the pipe), the read never returns: the watchdog then ends the input (`_Gone`)."""

    def __init__(self, jobs: mp.Queue, recorder: mp.process.BaseProcess, spool: EpisodeSpool) -> None:
        self.jobs, self.recorder, self.spool = jobs, recorder, spool
        self.context = ContextRing()  # the last policy frames, the next takeover's context
        self.items: deque[Job | _Gone] = deque()
        self.ready = threading.Condition()
        self.reading_since: float | None = None  # when the current read of the queue began
        threading.Thread(target=self._read, daemon=True, name="job-reader").start()
        threading.Thread(target=self._watch, daemon=True, name="half-message-watch").start()

    def take(self) -> Job | _Gone:
        with self.ready:
            while not self.items:
                self.ready.wait()
            return self.items.popleft()

    def saves_waiting(self) -> bool:
        """Whether saves wait behind the one being written: a backlog the durable step can share."""
        with self.ready:
            return any(isinstance(j, SaveEpisode) for j in self.items)

    def _put(self, *jobs: Job | _Gone) -> None:
        with self.ready:
            self.items.extend(jobs)
            self.ready.notify()

    def _read(self) -> None:
        while True:
            self.reading_since = time.monotonic()
            try:
                job = self.jobs.get(timeout=READ_S)
            except queue.Empty:
                if self.recorder.is_alive():
                    continue
                self._put(_Gone())  # the recorder is gone and everything it sent has been read
                return
            finally:
                self.reading_since = None
            self._put(*self._resolve(job))
            if isinstance(job, Close):
                return

    def _resolve(self, job: Job) -> list[Job]:
        """What the dataset is to do for `job`: context jobs stay here, frames are spooled on their way."""
        match job:
            case AddContext(frame):
                self.context.append(frame)
            case KeepContext(frames):
                self.context.resize(frames)
            case ForgetContext():
                self.context.forget()
            case BeginEpisode():
                return [self._spooled(frame) for frame in self.context.drain()]
            case AddFrame(frame):
                return [self._spooled(frame)]
            case ClearEpisode():
                self.spool.clear()
                return [job]
            case SaveEpisode(meta):
                self.spool.seal(meta)
                return [job]
            case Close():
                return [job]
        return []

    def _spooled(self, frame: dict[str, Any]) -> AddFrame:
        self.spool.add(frame)
        return AddFrame(frame)

    def _watch(self) -> None:
        while True:
            time.sleep(READ_S)
            since = self.reading_since
            if not self.recorder.is_alive() and since is not None and time.monotonic() - since > HALF_MESSAGE_S:
                self._put(_Gone())
                return


class _Owner:
    """The dataset: opened (created, or resumed) in the writer process, saved into, made durable, finalized."""

    def __init__(self, create_kwargs: dict[str, Any], resume: bool) -> None:
        import datasets
        from lerobot.datasets import LeRobotDataset

        datasets.disable_progress_bars()  # a bar per save is the writer's business, not the user's
        takes = inspect.signature(LeRobotDataset.resume).parameters
        self.resume = functools.partial(LeRobotDataset.resume, create_kwargs["repo_id"],
                                        **{k: v for k, v in create_kwargs.items() if k in takes and k != "repo_id"})
        if resume:
            with episodes_loaded_by(newest_episodes):
                self.ds = self.resume()
        else:
            self.ds = LeRobotDataset.create(**create_kwargs)
        # the last commit's files and sizes: the dataset as opened is the first, so a writer killed before its
        # first durable save leaves a dataset to go back to (and save its spooled episodes into)
        self.committed = commit(self.ds.root)

    def save(self, meta: dict[str, Any]) -> None:
        """Save the buffered episode into the dataset's open files; `make_durable` makes it survive a kill."""
        save_episode(self.ds, **{k: v for k, v in meta.items() if k != "episode_index"})  # the dataset counts it

    def make_durable(self) -> None:
        """Make every episode saved so far survive a kill at any later moment: finalized, committed, and the
        dataset resumed into new files (datasets/commit.py)."""
        self.ds.finalize()
        self.committed = commit(self.ds.root, self.committed)
        with episodes_loaded_by(newest_episodes):
            self.ds = self.resume()

    def apply(self, job: AddFrame | ClearEpisode) -> None:
        if isinstance(job, AddFrame):
            self.ds.add_frame(job.frame)  # spooled already, as it was read
        else:
            self.ds.clear_episode_buffer()

    def finalize(self) -> str | None:
        try:
            self.ds.finalize()
        except BaseException as e:
            return f"finalizing failed: {e!r}"
        drop(self.ds.root)  # finalized normally: no commit to go back to
        images = Path(self.ds.root) / "images"  # LeRobot's frame scratch folders, empty once encoded
        for d in sorted((p for p in images.rglob("*") if p.is_dir()), reverse=True) + [images]:
            with contextlib.suppress(OSError):
                d.rmdir()  # only if empty
        return None


def newest_episodes(root: Path) -> Any:
    """The rows of the newest `meta/episodes` file, as LeRobot's `load_episodes` gives them all. Its resume loads
    every file, and every save here resumes into a new one, so save n would read n files (a save's cost growing
    with the episodes); a resumed writer reads only the last episode's row (which files come next, how many
    frames came before). Read into memory, it leaves no Arrow copy in the `datasets` cache either (LeRobot's
    copies grow there as the square of the episodes)."""
    import datasets
    import pyarrow.parquet as pq

    table = pq.read_table(max((Path(root) / "meta" / "episodes").glob("*/*.parquet")))
    return datasets.Dataset(datasets.table.InMemoryTable(
        table.select([c for c in table.column_names if not c.startswith("stats/")])))


def _serve(create_kwargs: dict[str, Any], resume: bool, environ: dict[str, str], jobs: mp.Queue,
           results: mp.Queue) -> None:
    os.environ.clear()  # the recorder's, not the fork server's (read when the server started)
    os.environ.update(environ)
    forbid_realtime()  # first: every thread of the writer, the video encoders' too, inherits it
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.sched_setaffinity(0, writer_cores())
    spool = EpisodeSpool(Path(create_kwargs["root"]))
    inbox = _Inbox(jobs, mp.parent_process(), spool)  # its threads keep the priority the writer started with
    os.nice(WRITER_NICENESS)  # this thread's, and so the video encoders' it starts (Linux: a thread's own)
    try:
        owner = _Owner(create_kwargs, resume)
    except BaseException as e:
        results.put(("error", f"{'opening' if resume else 'creating'} the dataset failed: {e!r}"))
        return
    results.put(("ready", owner.ds.num_episodes))
    error = None
    unsynced: list[int] = []  # episodes saved but not yet durable, so not yet acknowledged
    first_unsynced = 0.0
    while True:
        job = inbox.take()
        if isinstance(job, Close | _Gone):
            failed = owner.finalize()
            if not failed:  # finalized: what was saved is on disk
                spool.remove()
                for episode in unsynced:
                    results.put(("saved", episode))
            if isinstance(job, _Gone):
                os._exit(0)  # nobody to answer; the reader may be stuck on half a message
            results.put(("closed", failed or error))
            return
        if error is not None:
            continue  # after a failure nothing more is written; saved episodes stay as they are
        try:
            if not isinstance(job, SaveEpisode):
                owner.apply(job)
                continue
            owner.save(job.meta)
            if not unsynced:
                first_unsynced = time.monotonic()
            unsynced.append(job.meta["episode_index"])
            if time.monotonic() - first_unsynced >= BATCH_S or not inbox.saves_waiting():
                owner.make_durable()
                spool.durable(unsynced)
                for episode in unsynced:
                    results.put(("saved", episode))
                unsynced.clear()
        except BaseException as e:
            error = f"{type(job).__name__} failed: {e!r}"
            results.put(("error", error))


@contextlib.contextmanager
def _main_not_imported() -> Iterator[None]:
    """Start processes that do not import this program's `__main__`: a child of spawn or of the fork server
    imports it first (for targets defined there; the writer's is not), and a recording CLI's main pulls in torch's
    policies, scikit-learn and rerun: seconds before the writer is ready, and again in every process LeRobot starts
    from it."""
    main = sys.modules["__main__"]
    saved = {k: main.__dict__.pop(k) for k in ("__file__", "__spec__") if k in main.__dict__}
    main.__spec__ = None
    try:
        yield
    finally:
        del main.__spec__
        main.__dict__.update(saved)


class DatasetWriter:
    """Creates `LeRobotDataset.create(**create_kwargs)` in a writer process and feeds it; `resume`: goes on with
    the dataset at `create_kwargs["root"]` instead (new episodes after its own)."""

    def __init__(self, create_kwargs: dict[str, Any], resume: bool = False, start_timeout_s: float = 300.0) -> None:
        ctx = mp.get_context("forkserver")  # not fork: a child forked from the recorder inherits its GL context
        ctx.set_forkserver_preload(PRELOAD)
        # LeRobot's streaming encoder drops a frame its queue has had no room for within 0.1 s, so that a
        # capture loop never waits on it; the writer is no capture loop, and a dropped frame leaves a parquet row
        # without its video frame (the dataset fails to load at that index). Unbounded here: a busy machine
        # delays a save, it never loses a frame.
        create_kwargs = {**create_kwargs, "encoder_queue_maxsize": 0}
        self.fps = int(create_kwargs["fps"])
        self.root = Path(create_kwargs["root"])
        self.repo_id = create_kwargs["repo_id"]
        self._jobs, self._results = ctx.Queue(), ctx.Queue()
        # not a daemon: LeRobot may encode videos in child processes of its own; if this process dies, the
        # writer notices, finalizes the dataset and exits
        self._proc = ctx.Process(target=_serve, args=(create_kwargs, resume, dict(os.environ), self._jobs,
                                                      self._results),
                                 name="rtot-dataset-writer")
        existed = self.root.exists()
        with _main_not_imported():
            self._proc.start()
        kind, value = self._results.get(timeout=start_timeout_s)
        if kind != "ready":
            self._proc.join()
            if not existed:  # leave nothing behind
                shutil.rmtree(self.root, ignore_errors=True)
            raise RuntimeError(f"{value} (in {self.root})")
        self.num_episodes = value
        self.on_disk: list[int] = []  # episodes the writer has saved, in order
        self._error: str | None = None

    def _take(self, kind: str, value: Any) -> None:
        if kind == "saved":
            self.on_disk.append(value)
        elif kind == "error":
            self._error = value

    def poll(self) -> None:
        """Take the writer's news into `on_disk`; raises at once if the writer failed or died, so a recording
        never goes on into a dataset that is not being written."""
        try:
            while True:
                self._take(*self._results.get_nowait())
        except queue.Empty:
            pass
        if self._error is not None:
            raise RuntimeError(f"writing the dataset failed ({self._error}); recording stopped, episodes "
                               f"{self.on_disk} are saved in {self.root}")
        if not self._proc.is_alive():
            self._jobs.cancel_join_thread()  # nobody reads the queue any more: exiting must not wait on it
            raise RuntimeError(f"the dataset writer process died (exit code {self._proc.exitcode}); recording "
                               f"stopped. Episodes {self.on_disk} were saved; bring {self.root} back to the "
                               f"last of them with: rtot-dataset --repo_id={self.repo_id} --root={self.root} "
                               "--operation.type=repair")

    def _put(self, job: Job) -> None:
        self.poll()
        self._jobs.put(job)

    def add_frame(self, frame: dict) -> None:
        """Queue a frame for the current episode."""
        self._put(AddFrame(frame))

    def keep_context(self, frames: int) -> None:
        """Hold the last `frames` context frames (0: none)."""
        self._put(KeepContext(frames))

    def add_context(self, frame: dict) -> None:
        """Queue a frame the policy drove: held as context, the oldest beyond the capacity dropped."""
        self._put(AddContext(frame))

    def begin_episode(self) -> None:
        """The held context frames become the current episode's first frames."""
        self._put(BeginEpisode())

    def forget_context(self) -> None:
        self._put(ForgetContext())

    def save_episode(self, **meta: Any) -> None:
        """Queue the save of the buffered episode, with `meta` (and its `episode_index`) appended beside it;
        `poll` reports it once it is on disk."""
        self._put(SaveEpisode(meta))

    def clear_episode(self) -> None:
        self._put(ClearEpisode())

    def close(self) -> None:
        """Write everything queued, finalize the dataset, stop the process; re-raise a write error."""
        if not self._proc.is_alive():
            self.poll()  # raises, with what was saved
        self._jobs.put(Close())
        while True:
            try:  # it may have a backlog to write: wait as long as it lives, not for ever
                kind, value = self._results.get(timeout=1.0)
            except queue.Empty:
                self.poll()  # raises once the writer has died (killed while closing), with what was saved
                continue
            if kind == "closed":
                break
            self._take(kind, value)
        self._proc.join()
        if value or self._error:
            raise RuntimeError(f"writing the dataset failed: {value or self._error}")
