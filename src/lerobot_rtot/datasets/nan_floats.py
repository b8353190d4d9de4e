"""NaN stays NaN: LeRobot 0.6.1 copies episodes through pandas, which writes a NaN in a one-value float
column (`takeover.ood_distance`, a one-joint `takeover.policy_action`) as a null, and a null makes every item
of the dataset fail to load ("Could not infer dtype of NoneType"). Copies made here are repaired in place."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq


def _filled(arr: pa.Array) -> tuple[pa.Array, int]:
    """`arr` with null floats (also inside lists, as LeRobot stores vectors) as NaN, and how many there were."""
    if pa.types.is_floating(arr.type):
        return pc.fill_null(arr, pa.scalar(np.nan, arr.type)), arr.null_count
    if pa.types.is_fixed_size_list(arr.type) or pa.types.is_list(arr.type):
        values, n = _filled(arr.values)
        if not n:
            return arr, 0
        if pa.types.is_fixed_size_list(arr.type):
            return pa.FixedSizeListArray.from_arrays(values, arr.type.list_size, type=arr.type), n
        return pa.ListArray.from_arrays(arr.offsets, values, type=arr.type), n
    return arr, 0


def restore_nans(root: Path) -> int:
    """Replace null floats in the dataset's data files by NaN; returns how many were replaced."""
    fixed = 0
    for path in sorted(Path(root).glob("data/*/*.parquet")):
        table = pq.read_table(path)
        changed = False
        for i in range(table.num_columns):
            arr, n = _filled(table.column(i).combine_chunks())
            if n:
                table, changed, fixed = table.set_column(i, table.field(i), arr), True, fixed + n
        if changed:
            pq.write_table(table, path)
    return fixed
