"""A dataset's normalization statistics over some of its episodes, from the per-episode statistics LeRobot keeps.

LeRobot writes each episode's statistics into `meta/episodes` (`stats/<feature>/<stat>` columns) and its
merges keep them, so the statistics of a subset of a merged dataset (its initial demonstrations, say) need no
pass over the frames: min and max exactly, mean and std by LeRobot's own parallel aggregation, quantiles as
its count-weighted mean (what its merges do).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDatasetMetadata
from lerobot.datasets.compute_stats import aggregate_stats
from lerobot.datasets.io_utils import load_nested_dataset
from lerobot.datasets.utils import EPISODES_DIR

PREFIX = "stats/"


def episodes_stats(meta: LeRobotDatasetMetadata, episodes: list[int]) -> dict[str, dict[str, np.ndarray]]:
    """The statistics of every feature over `episodes` (episode indices)."""
    if not episodes:
        raise ValueError("no episodes to take normalization statistics from")
    table = load_nested_dataset(Path(meta.root) / EPISODES_DIR)  # LeRobot's `meta.episodes` leaves stats/ out
    rows = {int(e): k for k, e in enumerate(table["episode_index"])}
    table = table.select([rows[e] for e in episodes]).with_format("numpy")
    columns = [c for c in table.column_names if c.startswith(PREFIX)]
    if not columns:
        raise ValueError(f"{meta.root} keeps no per-episode statistics in meta/episodes; re-save it with "
                         "LeRobot >= 0.4 (lerobot-edit-dataset) to take statistics from some of its episodes")
    per_episode: list[dict[str, dict[str, np.ndarray]]] = [defaultdict(dict) for _ in episodes]
    for column in columns:
        feature, stat = column[len(PREFIX):].rsplit("/", 1)
        for row, value in zip(per_episode, table[column], strict=True):
            row[feature][stat] = np.asarray(value, np.float64)
    return aggregate_stats([dict(row) for row in per_episode])


def where_constant(stats: dict[str, dict[str, np.ndarray]], fallback: dict[str, dict[str, np.ndarray]],
                   rel: float = 1e-3) -> dict[str, dict[str, np.ndarray]]:
    """`stats`, with `fallback`'s statistics in every dimension `stats` saw (nearly) constant: a range below
    `rel` of `fallback`'s. LeRobot's min-max normalization divides a zero range by an epsilon (1e-8), and a range
    of float jitter by itself: a value the constant never took (a demonstrator's exact-zero rate that a takeover
    sends; pen's fixed box, nudged 0.15 mm in a takeover, against a range of 1e-8 m) becomes 1e4-1e7, not an
    input or target a network can take; the wider set's range scales it instead."""
    out = {}
    for key, s in stats.items():
        f = fallback.get(key)
        if f is None or "min" not in s or np.shape(s["min"]) != np.shape(f["min"]):
            out[key] = s
            continue
        span, wide = np.asarray(s["max"]) - np.asarray(s["min"]), np.asarray(f["max"]) - np.asarray(f["min"])
        constant = (span <= rel * wide) & (wide > 0)
        out[key] = {k: np.where(constant, f[k], v) if k in f and np.shape(v) == np.shape(constant) else v
                    for k, v in s.items()}
    return out
