"""Cached, resumable stages: a stage runs once per set of inputs.

Each stage's result is written to `stages.json` only when the stage completes, keyed by a fingerprint of its
inputs. A run again skips stages whose fingerprint matches and redoes the rest; a stage's inputs name the
fingerprints of the stages it reads from, so a changed collection redoes every training after it. A stage
interrupted with the same inputs is told so (`resume=True`): a takeover round goes on from its finished steps.
A run may take another run's finished stages whose inputs are the same (`reuse`): an ablation that changes only
the takeover rounds trains and evaluates none of the policies it shares with the run it ablates.
"""

from __future__ import annotations

import hashlib
import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..ledger import Ledger

logger = logging.getLogger(__name__)


def fingerprint(inputs: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(inputs, sort_keys=True, default=str).encode()).hexdigest()[:16]


class Stages:
    def __init__(self, out: Path, reuse: Path | None = None) -> None:
        self.ledger = Ledger(Path(out) / "stages.json")
        self.log = self.ledger.steps
        self.reused = Ledger(Path(reuse) / "stages.json").steps if reuse else {}  # the other run's, read only
        self.ran: list[str] = []  # stages run (not skipped) by this process

    def run(self, name: str, inputs: dict[str, Any], fn: Callable[[bool], dict[str, Any]]) -> dict[str, Any]:
        """`fn(resume)`'s result for these inputs: stored if a previous run finished it, else computed and
        stored. The result carries the stage's `key`, to put into the inputs of the stages that depend on it."""
        key = fingerprint(inputs)
        last = self.log.get(name, {})
        if last.get("key") == key and "seconds" in last:
            logger.info("stage %s: done (%.0f s), skipped", name, last["seconds"])
            return last
        if (other := self.reused.get(name, {})).get("key") == key and "seconds" in other:
            logger.info("stage %s: done by the reused run (%.0f s), taken as it is", name, other["seconds"])
            self.ledger.mark(name, {**other, "reused": True})
            return self.log[name]
        resume = last.get("key") == key
        logger.info("stage %s: %s", name, "resuming" if resume else "inputs changed, redoing" if last else "running")
        self.ledger.mark(name, {"key": key, "started": True})
        t0 = time.perf_counter()
        result = self.ledger.finish(name, t0, **fn(resume), key=key)
        self.ran.append(name)
        return result

    def seconds(self) -> dict[str, float]:
        return {name: s["seconds"] for name, s in self.log.items() if "seconds" in s}
