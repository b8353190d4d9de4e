"""A low-dimensional LeRobotDataset held in memory as column tensors, with LeRobot's items.

`LeRobotDataset.__getitem__` reads each frame and each delta-timestamp window through the Arrow table, about
7 ms a sample here: on two cores that, not the policy, bounds training a small state-based policy (≈ 145
samples/s against ≈ 530 for the model's own step). A state dataset is a few MB, so the table is read once
into tensors and an item is a few tensor indexings. Items are LeRobot's own (same keys, windows clamped to
the episode, `<key>_is_pad`, the task string), which `tests/test_training.py` checks key by key.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.feature_utils import get_delta_indices


class FrameTable:
    """The frames of `base` (its selected episodes) and its delta-timestamp windows, from memory."""

    def __init__(self, base: LeRobotDataset) -> None:
        if not self.fits(base):
            raise ValueError(f"{base.repo_id} has cameras {base.meta.camera_keys}: frames decode from video, use "
                             "the dataset itself")
        table = base.hf_dataset.with_format("numpy")[:]
        self._cols: dict[str, torch.Tensor] = {k: torch.from_numpy(np.stack(v)) for k, v in table.items()}
        self._index = self._cols["index"].numpy().astype(np.int64)
        self._episode = self._cols["episode_index"].numpy().astype(np.int64)
        eps = base.meta.episodes
        self._from = np.asarray(eps["dataset_from_index"], np.int64)
        self._to = np.asarray(eps["dataset_to_index"], np.int64)
        # absolute frame index -> row of the table (episodes may be a selection)
        self._row = np.full(int(self._index.max()) + 1, -1, np.int64)
        self._row[self._index] = np.arange(len(self._index))
        deltas = get_delta_indices(base.delta_timestamps, base.meta.fps) if base.delta_timestamps else {}
        self._deltas = {k: np.asarray(d, np.int64) for k, d in deltas.items()}
        self._tasks = list(base.meta.tasks.index)

    @staticmethod
    def fits(base: LeRobotDataset) -> bool:
        """Only datasets without cameras: decoded video would not fit in memory, nor be the bottleneck."""
        return not base.meta.camera_keys

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, idx: int) -> dict[str, Any]:
        item = {k: col[idx] for k, col in self._cols.items()}
        i, e = self._index[idx], self._episode[idx]
        start, stop = self._from[e], self._to[e]
        for key, deltas in self._deltas.items():
            want = i + deltas
            item[key] = self._cols[key][self._row[np.clip(want, start, stop - 1)]]
            item[f"{key}_is_pad"] = torch.from_numpy((want < start) | (want >= stop))
        item["task"] = self._tasks[int(item["task_index"])]
        return item
