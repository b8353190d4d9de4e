"""JSON files that are replaced whole or not at all: a kill mid-write leaves the previous version.

The run ledgers (experiment stages, round lineages) and the dataset commit record are read back after a crash
to decide what to redo, so none may ever be half-written.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_json(path: Path, obj: Any, **dump_kwargs: Any) -> None:
    """Write `obj` beside `path`, flush it to disk, then rename it onto `path` (atomic on POSIX)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp")
    with open(tmp, "w") as f:
        json.dump(obj, f, default=str, **dump_kwargs)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
