"""Fixed trial configurations, so every policy is evaluated on the same initial conditions.

`paper` is the paper's 10 trials; `extended` a longer list for tighter statistics; `train` is where data
collection draws from, disjoint from both (different seed ranges).
"""

from __future__ import annotations

import numpy as np

from ..choices import pick
from .tasks import TrialConfig, make_task

SPLITS = {"train": (0, 100_000), "paper": (1_000_000, 10), "extended": (2_000_000, 50)}


def trial_configs(task: str, split: str = "paper", n: int | None = None) -> list[TrialConfig]:
    """The first `n` (default: all) configurations of `split`, each with the seed that made it."""
    base, size = pick("trial split", split, SPLITS)
    n = size if n is None else n
    if not 0 < n <= size:
        raise ValueError(f"split {split!r} has {size} trials; asked for {n}")
    t = make_task(task)
    return [{"seed": base + i, **t.sample_config(np.random.default_rng(base + i))} for i in range(n)]
