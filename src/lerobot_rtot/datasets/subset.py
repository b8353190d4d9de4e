"""A new dataset of some episodes of another: the first N (the paper's D_I^20, D_I^40 of D_I^60) or a list."""

from __future__ import annotations

import logging
import shutil

from lerobot.datasets import delete_episodes

from ..episode_meta import read_episode_meta, write_episode_meta
from .staging import DatasetRef, staged

logger = logging.getLogger(__name__)


def subset(src: DatasetRef, dst: DatasetRef, first: int | None = None, episodes: list[int] | None = None,
           overwrite: bool = False) -> DatasetRef:
    """Copy the chosen episodes of `src` (renumbered from 0, in their original order) to `dst`."""
    if (first is None) == (episodes is None):
        raise ValueError("choose the episodes either as first=N or as episodes=[...], not both or neither")
    ds = src.load()
    total = ds.meta.total_episodes
    keep = list(range(first)) if first is not None else sorted(set(episodes))
    bad = [e for e in keep if not 0 <= e < total]
    if not keep or bad:
        raise ValueError(f"{src.repo_id} has episodes 0..{total - 1}; cannot take "
                         f"{f'the first {first}' if first is not None else bad or 'no episodes'}")
    with staged(dst.path, overwrite) as tmp:
        if len(keep) == total:
            shutil.copytree(src.path, tmp)
        else:
            kept = set(keep)
            delete_episodes(ds, [e for e in range(total) if e not in kept], output_dir=tmp, repo_id=dst.repo_id)
        meta = read_episode_meta(src.path)
        write_episode_meta(tmp, [{**meta[old], "episode_index": new} for new, old in enumerate(keep) if old in meta])
    logger.info("%s: %d of %d episodes of %s", dst.path, len(keep), total, src.repo_id)
    return dst
