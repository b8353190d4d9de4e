"""A LeRobotDataset as training data for a policy retrained on takeovers.

Context frames' actions are what the failing policy did, so by default they are no target: their steps of
each sample's action chunk are marked in `action_is_pad`, the mask LeRobot's policies already apply to the
action loss (copy-padding at episode ends; diffusion with `do_mask_loss_for_padding`). Their observations
still condition the chunks that follow. Optionally, samples are drawn so that a set share comes from
takeover episodes (IWR's balance); with LeRobot 0.6.1's diffusion policy, whose `forward` has no per-sample
`reduction`, drawing is how a weight reaches its loss (in expectation, the same). Optionally, the
normalization statistics are the initial demonstrations' alone. A dataset without cameras is read from
memory (`FrameTable`), so training a state-based policy is bound by the policy, not the reads.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from torch.utils.data import Dataset

from ..choices import check_choice
from ..columns import column
from ..datasets.episode_stats import episodes_stats, where_constant
from ..datasets.frame_table import FrameTable
from ..episode_meta import read_episode_meta
from ..schema import context_flags

# --context: mask the context frames' actions from the loss, or imitate them too. Not "include": draccus reads a
# flag value starting with "include" as a file to include (draccus issue 17), so no CLI could pass it.
CONTEXT_MODES = ("mask", "imitate")


# --normalization_stats: which episodes the policy's normalization statistics come from
STATS_SOURCES = ("all", "initial")


class TakeoverTrainingData(Dataset):
    """Wraps `base`; everything but the items (episodes, num_frames, ...) is the base dataset's, and so is `meta`
    unless `stats_from="initial"`: then its statistics are the initial demonstrations' alone, so the ranges the
    policy's inputs and outputs are scaled to stay those of the data it was first trained on, however far the
    takeovers reach (except in a dimension the demonstrations never varied: there the union's, `where_constant`)."""

    def __init__(self, base: LeRobotDataset, action_deltas: list[int] | None, mask_context: bool = True,
                 takeover_share: float | None = None, drop_n_last_frames: int = 0, seed: int = 0,
                 stats_from: str = "all") -> None:
        check_choice("normalization statistics from", stats_from, STATS_SOURCES)
        self._base = base
        self._frames = FrameTable(base) if FrameTable.fits(base) else base
        index = column(base, "index").reshape(-1).astype(np.int64)
        episode = column(base, "episode_index").reshape(-1).astype(np.int64)
        context = context_flags(base)
        eps = base.meta.episodes
        start, stop = np.asarray(eps["dataset_from_index"]), np.asarray(eps["dataset_to_index"])
        self._context = np.zeros(int(stop.max()), bool)  # by absolute frame index
        self._context[index] = context
        self._start, self._stop = start, stop
        self._deltas = np.asarray(action_deltas if action_deltas is not None else [0], np.int64)
        self._mask = mask_context
        self._order = None
        self.meta = base.meta
        if takeover_share is None and stats_from == "all":
            return  # neither needs to know which episodes are takeovers
        takeover_eps = self._takeover_episodes(episode, context)
        if takeover_share is not None:
            self._order = self._draw(index, episode, takeover_eps, takeover_share, drop_n_last_frames, seed)
        if stats_from == "initial":
            initial = sorted(set(range(base.meta.total_episodes)) - takeover_eps)
            self.meta = copy.copy(base.meta)
            self.meta.stats = where_constant(episodes_stats(base.meta, initial), base.meta.stats)

    def _takeover_episodes(self, episode: np.ndarray, context: np.ndarray) -> set[int]:
        """Episodes with context frames, or recorded as takeovers."""
        sources = read_episode_meta(self._base.root)
        return {int(e) for e in np.unique(episode[context])} | {
            e for e, m in sources.items() if m.get("source") == "takeover"}

    def _draw(self, index, episode, takeover_eps, share, drop_n, seed) -> np.ndarray:
        if not 0.0 < share < 1.0:
            raise ValueError(f"takeover_share must be in (0, 1), got {share}")
        is_takeover = np.isin(episode, list(takeover_eps))
        usable = index < self._stop[episode] - drop_n  # what LeRobot's sampler would draw from
        groups = [np.flatnonzero(usable & is_takeover), np.flatnonzero(usable & ~is_takeover)]
        if not all(len(g) for g in groups):
            raise ValueError("takeover_share needs both takeover and initial episodes in the dataset; merge "
                             "them first (rtot-dataset --operation.type=merge)")
        rng = np.random.default_rng(seed)
        n = len(index)
        from_takeovers = rng.random(n) < share
        return np.where(from_takeovers, rng.choice(groups[0], n), rng.choice(groups[1], n))

    def __len__(self) -> int:
        return len(self._base)

    def __getitem__(self, idx: int) -> dict[str, Any]:
        item = self._frames[int(self._order[idx]) if self._order is not None else idx]
        if self._mask and "action_is_pad" in item:
            i, e = int(item["index"]), int(item["episode_index"])
            window = np.clip(i + self._deltas, self._start[e], self._stop[e] - 1)
            item["action_is_pad"] = item["action_is_pad"] | torch.from_numpy(self._context[window])
        return item

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):  # also keeps unpickling (DataLoader workers) from recursing here
            raise AttributeError(name)
        return getattr(self._base, name)
