"""A LeRobotDataset's frames as numpy columns, read by feature and by entry name.

The analyses of recorded episodes (grasps, takeover openings, label consistency, operator seconds) each want a
few named entries of a feature ("gripper.pos" of `observation.state`) for every frame, and the frames grouped by
episode; they read them here, one feature at a time, so a dataset without what an analysis needs fails with one
line that says how to record it.
"""

from __future__ import annotations

import numpy as np
from lerobot.datasets import LeRobotDataset


def column(ds: LeRobotDataset, key: str) -> np.ndarray:
    """Every frame's `key` in row order, one row per frame: (frames, width), whatever shape it is stored in."""
    values = np.stack(ds.hf_dataset.select_columns([key]).with_format("numpy")[key])
    return values.reshape(len(values), -1)  # the table's own rows (a dataset being written counts its metadata's)


def flags(ds: LeRobotDataset, key: str) -> np.ndarray:
    """A one-entry flag column (`intervention`, `takeover.context`) as one bool per frame."""
    return column(ds, key).reshape(-1).astype(bool)


def entry_names(ds: LeRobotDataset, feature: str) -> list[str]:
    """The entry names of `feature`; none where the dataset lacks it."""
    return list(ds.features.get(feature, {}).get("names") or [])


def entries(ds: LeRobotDataset, feature: str, *wanted: str, recorded_by: str) -> list[np.ndarray]:
    """The `wanted` entries of `feature`, every frame, the feature read once; without them, a clear error that
    names what records them (`recorded_by`)."""
    names = entry_names(ds, feature)
    if missing := [n for n in wanted if n not in names]:
        named = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3 else "")
        raise ValueError(f"{ds.root} has no {named} in {feature}: read from {recorded_by}")
    values = column(ds, feature)
    return [values[:, names.index(n)] for n in wanted]


def episode_rows(ds: LeRobotDataset) -> dict[int, np.ndarray]:
    """Each episode's rows by its index, in episode order."""
    episode = column(ds, "episode_index").reshape(-1)
    return {int(e): np.flatnonzero(episode == e) for e in np.unique(episode)}
