"""What a dataset holds, per source: episodes, seconds, takeovers and the share of context frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..columns import column
from ..episode_meta import read_episode_meta
from ..schema import context_flags
from .staging import DatasetRef


@dataclass
class SourceSummary:
    source: str  # dataset of origin, with the kind of demonstration and round where known
    episodes: int
    frames: int
    seconds: float
    takeovers: int
    context_frames: int

    @property
    def mean_s(self) -> float:
        return self.seconds / max(1, self.episodes)

    @property
    def context_share(self) -> float:
        return self.context_frames / max(1, self.frames)


def _source(row: dict, default: str) -> str:
    origin = (row.get("origin") or {}).get("repo_id", default)
    kind = row.get("source", "unknown")
    return f"{origin} [{kind}{', round ' + str(row['round']) if row.get('round') else ''}]"


def dataset_info(ref: DatasetRef) -> list[SourceSummary]:
    """One summary per source in order of first appearance, then the whole dataset as the last row."""
    ds = ref.load()
    episode = column(ds, "episode_index").reshape(-1)
    context = context_flags(ds)
    meta = read_episode_meta(ref.path)
    frames = np.bincount(episode, minlength=ds.meta.total_episodes)
    ctx = np.bincount(episode, weights=context, minlength=ds.meta.total_episodes).astype(int)
    groups: dict[str, list[int]] = {}
    for e in range(ds.meta.total_episodes):
        groups.setdefault(_source(meta.get(e, {}), ref.repo_id), []).append(e)

    def summary(name: str, eps: list[int]) -> SourceSummary:
        takeovers = sum(1 for e in eps if ctx[e] > 0 or meta.get(e, {}).get("source") == "takeover")
        return SourceSummary(name, len(eps), int(frames[eps].sum()), float(frames[eps].sum()) / ds.fps, takeovers,
                             int(ctx[eps].sum()))

    rows = [summary(name, eps) for name, eps in groups.items()]
    return [*rows, summary("all", list(range(ds.meta.total_episodes)))]


def format_info(rows: list[SourceSummary]) -> str:
    head = f"{'source':<62} {'episodes':>8} {'seconds':>9} {'mean s':>7} {'takeovers':>9} {'context':>8}"
    lines = [f"{r.source:<62} {r.episodes:>8} {r.seconds:>9.1f} {r.mean_s:>7.2f} {r.takeovers:>9} "
             f"{r.context_share:>7.1%}" for r in rows]
    return "\n".join([head, *lines])
