"""Finished steps kept in one JSON file, the record that lets a long run go on where it stopped: a step's result
is written (atomically) only once the step is complete, with the seconds it took. An experiment's stages and a
takeover round's steps are both kept this way."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

from .atomic import write_json


class Ledger:
    """`path`'s steps (name -> result). `within`: the key of the steps' table inside the file, whose other
    fields (`fields`, for a new file) describe the whole run, e.g. a round's inputs beside what it has done."""

    def __init__(self, path: Path, within: str | None = None, **fields: Any) -> None:
        self.path = Path(path)
        self.doc: dict[str, Any] = (json.loads(self.path.read_text()) if self.path.exists()
                                    else {**fields, within: {}} if within else {})
        self.steps: dict[str, dict[str, Any]] = self.doc[within] if within else self.doc
        self._lock = threading.Lock()  # stages that run side by side in threads mark the same file

    def mark(self, step: str, entry: dict[str, Any]) -> None:
        """Record `entry` for `step` now (e.g. that it started), finished or not."""
        with self._lock:
            self.steps[step] = entry
            write_json(self.path, self.doc, indent=2)

    def forget(self, *steps: str) -> None:
        """Take `steps` back to not done (a step whose inputs grew, and the steps made from it)."""
        with self._lock:
            for step in steps:
                self.steps.pop(step, None)
            write_json(self.path, self.doc, indent=2)

    def finish(self, step: str, started: float, /, **result: Any) -> dict[str, Any]:
        """Record `step` as done: its result and the seconds since `started` (a `time.perf_counter()`)."""
        entry = {**result, "seconds": round(time.perf_counter() - started, 1)}
        self.mark(step, entry)
        return entry
