"""Where datasets are and how new ones appear: all-or-nothing, next to their destination.

Every tool here writes into a hidden sibling folder and renames it onto the destination only when it is
complete, so an interrupted subset or merge leaves nothing at the destination (the partial folder is removed
on the way out, or, after a kill, by the next run beside it: scratch.py).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from lerobot.datasets import LeRobotDataset
from lerobot.utils.constants import HF_LEROBOT_HOME

from .. import scratch


@dataclass(frozen=True)
class DatasetRef:
    """A dataset by `repo_id`, in the folder `root` (default: LeRobot's `$HF_LEROBOT_HOME/<repo_id>`)."""

    repo_id: str
    root: Path | None = None

    @property
    def path(self) -> Path:
        return Path(self.root) if self.root is not None else HF_LEROBOT_HOME / self.repo_id

    def load(self) -> LeRobotDataset:
        if not (self.path / "meta" / "info.json").exists():
            raise FileNotFoundError(f"no LeRobotDataset at {self.path} (for {self.repo_id}); pass its folder as "
                                    "root, or record it first")
        return LeRobotDataset(self.repo_id, root=self.path)


@contextlib.contextmanager
def staged(dst: Path, overwrite: bool = False) -> Iterator[Path]:
    """Yield a fresh folder to build `dst` in; on success it replaces `dst`, on any error it is removed."""
    dst = Path(dst)
    if dst.exists() and not overwrite:
        raise FileExistsError(f"{dst} already exists; choose another destination or pass overwrite=true")
    with scratch.folder(dst.parent, f".{dst.name}.partial-", create=False) as tmp:
        yield tmp
        if dst.exists():
            shutil.rmtree(dst)
        os.replace(tmp, dst)
