"""Where datasets are and how new ones appear: all-or-nothing, next to their destination.

Every tool here writes into a hidden sibling folder and renames it onto the destination only when it is
complete, so an interrupted subset or merge leaves nothing at the destination (the partial folder is removed
on the way out, or, after a kill, by the next run beside it: scratch.py).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import pyarrow as pa
import pyarrow.parquet as pq
from lerobot.datasets import LeRobotDataset, LeRobotDatasetMetadata
from lerobot.datasets.io_utils import load_info
from lerobot.datasets.utils import DatasetInfo
from lerobot.utils.constants import HF_LEROBOT_HOME

from .. import scratch
from .commit import needs_repair

T = TypeVar("T")


@dataclass(frozen=True)
class DatasetRef:
    """A dataset by `repo_id`, in the folder `root` (default: LeRobot's `$HF_LEROBOT_HOME/<repo_id>`)."""

    repo_id: str
    root: Path | None = None

    @property
    def path(self) -> Path:
        return Path(self.root) if self.root is not None else HF_LEROBOT_HOME / self.repo_id

    def load(self, **kwargs: Any) -> LeRobotDataset:
        return self._open(LeRobotDataset, **kwargs)

    def meta(self) -> LeRobotDatasetMetadata:
        return self._open(LeRobotDatasetMetadata)

    def info(self) -> DatasetInfo:
        """`meta/info.json` alone (fps, features): a metadata load reads every episode's row too."""
        return self._open(lambda _, root: load_info(root))

    def _open(self, cls: Callable[..., T], **kwargs: Any) -> T:
        """`cls(repo_id, root=path)`, or an error that names the missing folder or the damaged file (LeRobot
        would look a missing folder up on the Hub, and report a damaged file without its name)."""
        if not (self.path / "meta" / "info.json").exists():
            raise FileNotFoundError(f"no LeRobotDataset at {self.path} (for {self.repo_id}); pass its folder as "
                                    "root, or record it first")
        try:
            return cls(self.repo_id, root=self.path, **kwargs)
        except Exception as e:
            broken, interrupted = unreadable_parquet(self.path), needs_repair(self.path)
            if not broken and not interrupted:
                raise
            raise self._unreadable(broken, interrupted, f" ({type(e).__name__}: {e})") from e

    def verify(self) -> None:
        """Name a damaged data file now: LeRobot's metadata load reads none, and the training or merge that reads
        them later reports one as `<Buffer>`, deep in a traceback."""
        if broken := unreadable_parquet(self.path):
            raise self._unreadable(broken, needs_repair(self.path))

    def _unreadable(self, broken: list[Path], interrupted: bool, cause: str = "") -> ValueError:
        fix = (f"rtot-dataset --repo_id={self.repo_id} --root={self.path} --operation.type=repair takes it "
               "back to its last saved episode" if interrupted else
               "restore it from a copy, or remove the episodes it holds (lerobot-edit-dataset)")
        what = f"{broken[0]} is damaged" if broken else "its recording did not end normally"
        return ValueError(f"cannot read the dataset at {self.path}: {what}{cause}; {fix}")


def unreadable_parquet(root: Path) -> list[Path]:
    """The parquet files under `root` whose footer does not read (a writer killed before closing them)."""
    broken = []
    for f in sorted(Path(root).rglob("*.parquet")):
        try:
            pq.read_metadata(f)
        except (pa.ArrowException, OSError):
            broken.append(f)
    return broken


@contextlib.contextmanager
def staged(dst: Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a fresh folder to build `dst` in; on success it replaces `dst`, on any error it is removed. An old
    `dst` leaves in one rename and the new one arrives in the next; only then is the old one deleted, from a
    hidden sibling, so a kill while it is deleted leaves the new dataset whole (deleting it first, a kill left
    the destination half-deleted)."""
    dst = Path(dst)
    if dst.exists() and not overwrite:
        raise FileExistsError(f"{dst} already exists; choose another destination or pass overwrite=true")
    with scratch.folder(dst.parent, f".{dst.name}.partial-", create=False) as tmp:
        yield tmp
        with scratch.folder(dst.parent, f".{dst.name}.replaced-", create=False) as old:
            if dst.exists():
                os.replace(dst, old)
            os.replace(tmp, dst)
