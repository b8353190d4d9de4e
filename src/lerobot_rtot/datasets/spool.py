"""Episodes the recording writer has been handed but not yet made durable, kept on disk until it has.

A durable save (finalize, commit, resume: datasets/commit.py) takes the writer a fraction of a second quiet and
seconds on a busy machine, so finished takeovers can queue behind it; a writer killed then would lose all of them.
So each frame is appended to the spool as the writer receives it, and the hand-back seals the episode (its facts
appended, the file renamed into place): from then on a `kill -9` of either process loses nothing of it. Once the
episode is durable in the dataset its spool file goes; `restore` takes a dataset whose writer died back to its
last commit and saves the sealed episodes it does not hold yet. Files are flushed, not fsynced: they survive the
death of a process, not of the machine.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from ..episode_meta import SPOOL, save_episode
from .commit import needs_repair, repair

logger = logging.getLogger(__name__)

PART = ".part"  # the episode being received; renamed to <episode_index>.pkl when sealed


def _sealed(root: Path) -> dict[int, Path]:
    folder = Path(root) / SPOOL
    return {int(p.stem): p for p in folder.glob("*.pkl")} if folder.is_dir() else {}


class EpisodeSpool:
    """The writer's copy of the episode it is receiving, one pickled frame after another, and of every sealed
    episode not yet durable."""

    def __init__(self, root: Path) -> None:
        self.folder = Path(root) / SPOOL
        self._part: IO[bytes] | None = None

    def add(self, frame: dict[str, Any]) -> None:
        if self._part is None:
            self.folder.mkdir(parents=True, exist_ok=True)
            self._part = open(self.folder / PART, "wb")  # noqa: SIM115 (open across calls, closed by seal/clear)
        pickle.dump(frame, self._part, protocol=pickle.HIGHEST_PROTOCOL)

    def clear(self) -> None:
        """The episode is dropped, unsaved."""
        if self._part is not None:
            self._part.close()
            self._part = None
            (self.folder / PART).unlink(missing_ok=True)

    def seal(self, meta: dict[str, Any]) -> None:
        """The episode is handed back: its facts (`episode_index` among them) close the file, which gets its name."""
        if self._part is None:
            return  # no frames: nothing the writer could save either
        pickle.dump(meta, self._part, protocol=pickle.HIGHEST_PROTOCOL)
        self._part.close()  # flushed: a kill of this process from now on loses none of it
        self._part = None
        os.replace(self.folder / PART, self.folder / f"{meta['episode_index']}.pkl")

    def durable(self, episodes: list[int]) -> None:
        """These episodes are in the dataset for good."""
        for e in episodes:
            (self.folder / f"{e}.pkl").unlink(missing_ok=True)

    def remove(self) -> None:
        """The dataset was finalized with everything it was sent."""
        self.clear()
        shutil.rmtree(self.folder, ignore_errors=True)


def read_sealed(path: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A sealed episode's frames and facts."""
    records = list(_records(path))
    return records[:-1], records[-1]


def _records(path: Path) -> Iterator[Any]:
    with open(path, "rb") as f:
        while True:
            try:
                yield pickle.load(f)
            except EOFError:
                return


def interrupted(root: Path) -> bool:
    """Whether the dataset's writer died: it has a commit to go back to, or sealed episodes to save."""
    return needs_repair(root) or bool(_sealed(root))


def restore(repo_id: str, root: Path) -> tuple[list[str], list[int]]:
    """Take a dataset whose writer died back to its last commit (`repair`) and save, in order, the sealed
    episodes of its spool it does not hold; returns the files removed and the episodes saved. Raises, as
    `repair` does, where the writer did not die (nothing to restore)."""
    root = Path(root)
    sealed = _sealed(root)
    removed = repair(root) if needs_repair(root) or not sealed else []
    total = json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
    saved = []
    if total in sealed:
        from lerobot.datasets import LeRobotDataset

        ds = LeRobotDataset.resume(repo_id, root=root)
        while (path := sealed.get(ds.num_episodes)) is not None:
            frames, meta = read_sealed(path)
            for frame in frames:
                ds.add_frame(frame)
            saved.append(save_episode(ds, **{k: v for k, v in meta.items() if k != "episode_index"}))
        ds.finalize()
    if left := sorted(set(sealed) - set(range(total + len(saved)))):
        logger.warning("%s: spooled episodes %s do not follow the dataset's %d and were dropped", root, left,
                       total + len(saved))
    shutil.rmtree(root / SPOOL, ignore_errors=True)
    if saved:
        logger.info("%s: episodes %s saved from the writer's spool", root, saved)
    return removed, saved
