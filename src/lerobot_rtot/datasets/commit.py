"""A point a dataset can go back to after its writer is killed: the files it had when it last said "saved".

LeRobot 0.6.1 writes parquet footers and the episode metadata only at `finalize`, so a writer killed between
two finalizes leaves files no reader opens. The recording writer therefore finalizes after every saved episode,
`commit`s (which files make up the dataset, with their sizes, and copies of the small metadata files LeRobot
rewrites in place), and resumes into new files. `repair` takes a dataset whose writer died back to its last
commit; a dataset closed normally has no commit record (`drop`).
"""

from __future__ import annotations

import base64
import json
import logging
import os
import shutil
from pathlib import Path

from ..atomic import write_json
from ..episode_meta import ROLLOUTS, SPOOL

logger = logging.getLogger(__name__)

RECORD = "meta/rtot_commit.json"
# not the dataset's: the record itself, the recorder's note of its finished rollouts and the writer's spool of
# episodes not yet durable (both outlive a repair)
UNCOMMITTED = (RECORD, ROLLOUTS, SPOOL)
# rewritten in place by every finalize (or by us, per episode): restored from their copies
COPIED = ("meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/rtot_episodes.jsonl")


def _files(root: Path, known: dict[str, int] | None = None) -> dict[str, int]:
    """Every file under `root` but the UNCOMMITTED ones, with its size; a file in `known` (the last commit's)
    keeps its size unread, as committed files are never rewritten but for the COPIED ones. Listed by `os.walk`: a
    pathlib walk with a stat per file took 0.5 s by 500 episodes, longer than the save it commits."""
    known = {} if known is None else known
    out = {}
    for folder, subfolders, names in os.walk(root):
        subfolders.sort()
        prefix = Path(folder).relative_to(root).as_posix() + "/"
        for name in sorted(names):
            rel = name if prefix == "./" else prefix + name
            if not rel.removesuffix(".tmp").startswith(UNCOMMITTED):  # nor half-written copies (atomic.write_text)
                size = known.get(rel) if rel not in COPIED else None
                out[rel] = size if size is not None else os.stat(os.path.join(folder, name)).st_size
    return out


def commit(root: Path, known: dict[str, int] | None = None) -> dict[str, int]:
    """Record the dataset as it is now, in one atomic rename (a kill mid-commit leaves the previous record);
    returns the files recorded, for the next commit's `known`."""
    files = _files(root, known)
    write_json(root / RECORD, {"files": files, "copies": {
        rel: base64.b64encode((root / rel).read_bytes()).decode() for rel in COPIED if (root / rel).is_file()}})
    return files


def drop(root: Path) -> None:
    """The dataset was finalized normally: nothing to go back to."""
    (root / RECORD).unlink(missing_ok=True)


def needs_repair(root: Path) -> bool:
    return (root / RECORD).is_file()


def repair(root: Path) -> list[str]:
    """Remove what was written after the last commit and restore the metadata it copied; returns the removed
    files. Raises, naming it, if a committed file changed (then this is not a dataset our writer left)."""
    path = root / RECORD
    if not path.is_file():
        raise FileNotFoundError(f"{root} has no {RECORD}: it was finalized normally (or not written by "
                                "rtot-record), there is nothing to repair")
    record = json.loads(path.read_text())
    files, copies = record["files"], record["copies"]
    for rel, size in files.items():
        if rel in copies:
            continue
        p = root / rel
        if not p.is_file() or p.stat().st_size != size:
            raise RuntimeError(f"{p} changed after the last commit ({size} bytes then): cannot repair {root}")
    removed = [rel for rel in _files(root) if rel not in files]
    for rel in removed:
        (root / rel).unlink()
    for d in sorted((p for p in root.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
        if not any(d.iterdir()):
            d.rmdir()
    for rel, data in copies.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_bytes(base64.b64decode(data))
    leftover = [p for p in root.rglob("*") if p.is_dir() and p.name.startswith("tmp")]
    for d in leftover:  # a streaming encoder's scratch folder
        shutil.rmtree(d, ignore_errors=True)
    path.unlink()
    logger.info("%s repaired: %d files written after the last saved episode removed", root, len(removed))
    return removed
