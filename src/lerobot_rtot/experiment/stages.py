"""Cached, resumable stages: a stage runs once per set of inputs.

Each stage's result is written to `stages.json` only when the stage completes, keyed by a fingerprint of its
inputs. A run again skips stages whose fingerprint matches and redoes the rest; a stage's inputs name the
fingerprints of the stages it reads from, so a changed collection redoes every training after it. A stage
interrupted with the same inputs is told so (`resume=True`): a takeover round goes on from its finished steps.
A run may take another run's finished stages whose inputs are the same (`reuse`): an ablation that changes only
the takeover rounds trains and evaluates none of the policies it shares with the run it ablates.
Independent stages may run side by side (`run_all`), each in a process of its own: evaluations are
single-threaded, so two of them use a two-core machine's both cores. One run at a time per folder (`run.pid`):
two runs of one folder write one ledger and one round's dataset and break each other's.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import partial
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from lerobot.utils.utils import init_logging

from ..atomic import write_text
from ..ledger import Ledger

logger = logging.getLogger(__name__)


def away_from(values: dict[str, Any], neutral: dict[str, Any]) -> dict[str, Any]:
    """`values` less those at their `neutral` value: settings added after stages were cached, keyed only where set
    away from the value that leaves a stage as it ran before them, so those stages keep their fingerprints."""
    return {k: v for k, v in values.items() if k not in neutral or v != neutral[k]}


def fingerprint(inputs: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's: alive
        pass
    return True


def claim(out: Path) -> None:
    """Make this process the one run of `out`; a clear error while another live process is (a killed run's pid
    is dead: its folder is free to resume)."""
    pidfile = Path(out) / "run.pid"
    try:
        pid = int(pidfile.read_text())
    except (FileNotFoundError, ValueError):
        pid = None
    if pid is not None and pid != os.getpid() and _alive(pid):
        raise RuntimeError(f"another run (pid {pid}) is writing {out}: wait for it to end, or give this one "
                           "another --output_dir")
    write_text(pidfile, str(os.getpid()))


class Stages:
    def __init__(self, out: Path, reuse: Path | None = None) -> None:
        # claimed at the first write: a run that writes nothing leaves no folder
        self.out, self.claimed = Path(out), False
        self.ledger = Ledger(Path(out) / "stages.json")
        self.log = self.ledger.steps
        self.reuse = Path(reuse) / "stages.json" if reuse else None  # the other run's ledger, read only
        self.ran: list[str] = []  # stages run (not skipped) by this process

    def run(self, name: str, inputs: dict[str, Any], fn: Callable[[bool], dict[str, Any]]) -> dict[str, Any]:
        """`fn(resume)`'s result for these inputs: stored if a previous run finished it, else computed and
        stored. The result carries the stage's `key`, to put into the inputs of the stages that depend on it."""
        key = fingerprint(inputs)
        if (done := self._done(name, key)) is not None:
            return done
        resume = self._start(name, key)
        t0 = time.perf_counter()
        return self._finish(name, key, fn(resume), time.perf_counter() - t0)

    def run_all(self, jobs: list[tuple[str, dict[str, Any], Callable[[], dict[str, Any]]]],
                workers: int = 1) -> list[dict[str, Any]]:
        """Independent stages (name, inputs, fn), in their order; those not done run up to `workers` at a time,
        each in a fresh process (`fn` must pickle: a module-level function or a `partial` of one), or here one
        after another with one worker. Each is stored as it finishes; a failure cancels the ones not started,
        keeps those that finish, and is raised."""
        if workers <= 1:
            return [self.run(name, inputs, lambda resume, fn=fn: fn()) for name, inputs, fn in jobs]
        keys = {name: fingerprint(inputs) for name, inputs, _ in jobs}
        out = {name: done for name, key in keys.items() if (done := self._done(name, key)) is not None}
        todo, failure = [(name, fn) for name, _, fn in jobs if name not in out], None
        if todo:
            with ProcessPoolExecutor(min(workers, len(todo)), mp_context=get_context("spawn"),
                                     initializer=partial(init_logging, display_pid=True)) as pool:
                for name, _ in todo:
                    self._start(name, keys[name])
                futures = {pool.submit(_timed, fn): name for name, fn in todo}
                for future in as_completed(futures):
                    if future.cancelled():
                        continue
                    if (error := future.exception()) is not None:
                        failure = failure or error
                        for other in futures:
                            other.cancel()
                        continue
                    name, (result, seconds) = futures[future], future.result()
                    out[name] = self._finish(name, keys[name], result, seconds)
        if failure is not None:
            raise failure
        return [out[name] for name, _, _ in jobs]

    def _done(self, name: str, key: str) -> dict[str, Any] | None:
        """The stored result of `name` for `key`, this run's or (marked as such) the reused run's."""
        last = self.log.get(name, {})
        if last.get("key") == key and "seconds" in last:
            logger.info("stage %s: done (%.0f s), skipped", name, last["seconds"])
            return last
        if (other := self.reused.get(name, {})).get("key") == key and "seconds" in other:
            logger.info("stage %s: done by the reused run (%.0f s), taken as it is", name, other["seconds"])
            self._mark(name, {**other, "reused": True})
            return self.log[name]
        return None

    def _start(self, name: str, key: str) -> bool:
        """Mark `name` started; whether it had started with these inputs before (it may resume)."""
        last = self.log.get(name, {})
        resume = last.get("key") == key
        logger.info("stage %s: %s", name, "resuming" if resume else "inputs changed, redoing" if last else "running")
        self._mark(name, {"key": key, "started": True})
        return resume

    @property
    def reused(self) -> dict[str, Any]:
        """The other run's stages, read when asked: it may still be running, and finish stages this one reaches
        later (a variant started beside its default run takes the evaluations the default finishes first)."""
        return Ledger(self.reuse).steps if self.reuse else {}

    def _mark(self, name: str, entry: dict[str, Any]) -> None:
        """Every write to the ledger but a finish (which follows a `_start`) comes here: the folder is claimed at
        the first."""
        if not self.claimed:
            claim(self.out)
            self.claimed = True
        self.ledger.mark(name, entry)

    def _finish(self, name: str, key: str, result: dict[str, Any], seconds: float) -> dict[str, Any]:
        self.ran.append(name)
        return self.ledger.finish(name, time.perf_counter() - seconds, **result, key=key)

    def seconds(self) -> dict[str, float]:
        return {name: s["seconds"] for name, s in self.log.items() if "seconds" in s}


def _timed(fn: Callable[[], dict[str, Any]]) -> tuple[dict[str, Any], float]:
    t0 = time.perf_counter()
    return fn(), time.perf_counter() - t0

