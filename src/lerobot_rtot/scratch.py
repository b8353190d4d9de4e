"""Scratch folders that name the process that made them, so a later run removes what a killed one left.

A merge's partial destination, its scratch copies and the dataset writer's metadata cache are removed on the
way out of the code that made them; `kill -9` skips that. Each such folder is `<prefix><pid>-<random>`: the
next one made with the same prefix in the same parent removes every sibling whose process is gone.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

logger = logging.getLogger(__name__)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def sweep(parent: Path, prefix: str) -> list[Path]:
    """Remove the folders `parent/<prefix><pid>-*` whose process no longer runs; return them."""
    removed = []
    for d in Path(parent).glob(f"{prefix}*-*"):
        pid = d.name[len(prefix):].split("-", 1)[0]
        if d.is_dir() and pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    if removed:
        logger.info("removed %d folder(s) left by killed runs: %s", len(removed), ", ".join(map(str, removed)))
    return removed


def fresh(parent: Path | None, prefix: str) -> Path:
    """An unused path `parent/<prefix><pid>-<random>` (parent: the system's temp folder), not yet created (a
    tool that insists on creating its own folder gets it), after sweeping the siblings of killed runs."""
    parent = Path(parent if parent is not None else tempfile.gettempdir())
    parent.mkdir(parents=True, exist_ok=True)
    sweep(parent, prefix)
    return parent / f"{prefix}{os.getpid()}-{uuid.uuid4().hex[:8]}"


@contextlib.contextmanager
def folder(parent: Path | None, prefix: str, create: bool = True) -> Iterator[Path]:
    """A `fresh` folder (created unless `create` is false), removed on the way out whatever happens."""
    path = fresh(parent, prefix)
    if create:
        path.mkdir()
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
