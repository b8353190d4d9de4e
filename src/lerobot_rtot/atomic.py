"""Files that are replaced whole or not at all: a kill mid-write leaves the previous version.

The run ledgers (experiment stages, round lineages) and the dataset commit record are read back after a crash
to decide what to redo, so none may ever be half-written; the train config an experiment writes for its
trainings goes the same way.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_json(path: Path, obj: Any, **dump_kwargs: Any) -> None:
    """`obj` as JSON onto `path`, whole or not at all."""
    write_text(path, json.dumps(obj, default=str, **dump_kwargs))


def write_text(path: Path, text: str) -> None:
    """Write `text` beside `path`, flush it to disk, then rename it onto `path` (atomic on POSIX)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
