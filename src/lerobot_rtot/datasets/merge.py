"""D_I ∪ D_T^a ∪ … as one dataset, through LeRobot's `aggregate_datasets`, keeping where each episode came from.

Before anything is written, the sources are checked against each other and a mismatch is named (fps, robot
type, cameras, action or state spaces). Sources recorded without the RTOT columns (plain `lerobot-record`,
LeRobot's DAgger) get them filled in a scratch copy, so they merge as they are. The merged dataset's
`meta/rtot_episodes.jsonl` keeps each episode's facts (source, round, policy, trial) plus its `origin`: the
source dataset and episode index it was copied from (the first origin, across merges of merges).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from lerobot.datasets import LeRobotDatasetMetadata, add_features, aggregate_datasets

from .. import scratch
from ..columns import column, flags
from ..episode_meta import read_episode_meta, write_episode_meta
from ..schema import INTERVENTION, context_flags, rtot_columns, rtot_features
from .staging import DatasetRef, staged

logger = logging.getLogger(__name__)


def _spaces(meta: LeRobotDatasetMetadata) -> dict[str, object]:
    """What must agree for episodes to be training data of one policy, each with the fix if it does not."""
    f = meta.features
    cams = {k: tuple(v["shape"]) for k, v in f.items() if v["dtype"] in ("video", "image")}
    named = {k: (tuple(v["shape"]), tuple(v.get("names") or ())) for k, v in f.items()
             if k.startswith(("action", "observation.")) and k not in cams}
    return {"fps": meta.fps, "robot type": meta.robot_type, "cameras": cams, "action and state spaces": named}


def check_mergeable(sources: list[DatasetRef]) -> list[LeRobotDatasetMetadata]:
    """Raise, naming the first mismatch, if the sources cannot form one training dataset."""
    if len(sources) < 2:
        raise ValueError("merge needs at least two datasets")
    for s in sources:
        s.verify()
    metas = [s.meta() for s in sources]
    ref = _spaces(metas[0])
    for src, meta in zip(sources[1:], metas[1:], strict=True):
        for what, value in _spaces(meta).items():
            if value != ref[what]:
                raise ValueError(f"cannot merge {src.repo_id} with {sources[0].repo_id}: {what} differ "
                                 f"({value} vs {ref[what]}); record both with the same robot, cameras and fps, "
                                 "or convert one first (lerobot-edit-dataset)")
    return metas


def _with_rtot_columns(src: DatasetRef, meta: LeRobotDatasetMetadata, copies: Path) -> DatasetRef:
    """`src`, or a scratch copy with the RTOT columns it lacks: an operator drove every frame it did not mark
    as the policy's (LeRobot's `intervention`), the policy's frames are context (`context_flags`), no OOD
    distance was measured."""
    missing = {k: v for k, v in rtot_features(meta.features["action"]["names"]).items() if k not in meta.features}
    if not missing:
        return src
    ds = src.load()
    n = ds.num_frames
    action = column(ds, "action").astype(np.float32)
    operator = flags(ds, INTERVENTION).reshape(n, 1) if INTERVENTION in meta.features else np.ones((n, 1), bool)
    values = rtot_columns(operator, context_flags(ds).reshape(n, 1), np.where(operator, np.float32(0.0), action),
                          np.full((n, 1), np.nan))
    logger.info("%s lacks %s: filling them in a scratch copy", src.repo_id, sorted(missing))
    out = DatasetRef(src.repo_id, copies / f"{len(list(copies.iterdir()))}")
    add_features(ds, {k: (values[k], ft) for k, ft in missing.items()}, output_dir=out.path, repo_id=src.repo_id)
    return out


def merged_episode_meta(sources: list[DatasetRef], counts: list[int]) -> list[dict]:
    rows, offset = [], 0
    for src, n in zip(sources, counts, strict=True):
        meta = read_episode_meta(src.path)
        for e in range(n):
            row = dict(meta.get(e, {}))
            row.setdefault("origin", {"repo_id": src.repo_id, "root": str(src.path), "episode_index": e})
            rows.append({**row, "episode_index": offset + e})
        offset += n
    return rows


def point_episode_rows_at_their_files(root: Path) -> int:
    """Set each `meta/episodes` row's `meta/episodes/chunk_index, file_index` to the file it is in; returns how
    many rows were wrong. LeRobot 0.6.1's `aggregate_datasets` copies them from a source with several metadata
    files (a recording that resumed: ours saves each episode so) but packs the rows into one file, and the next
    aggregate of the result then looks for files that do not exist."""
    wrong = 0
    for path in sorted(Path(root).glob("meta/episodes/chunk-*/file-*.parquet")):
        chunk, file = (int(part.split("-")[1]) for part in (path.parent.name, path.stem))
        table = pq.read_table(path)
        cols = {"meta/episodes/chunk_index": chunk, "meta/episodes/file_index": file}
        bad = pc.sum(pc.or_(*(pc.not_equal(table[c], v) for c, v in cols.items()))).as_py() or 0
        if bad:
            for c, v in cols.items():
                i = table.schema.get_field_index(c)
                table = table.set_column(i, table.schema.field(i), pa.array([v] * table.num_rows, table[c].type))
            pq.write_table(table, path)
            wrong += bad
    return wrong


def merge(sources: list[DatasetRef], dst: DatasetRef, overwrite: bool = False) -> DatasetRef:
    """Merge `sources` in order into `dst` (episodes renumbered consecutively); all or nothing."""
    metas = check_mergeable(sources)
    with staged(dst.path, overwrite) as tmp, scratch.folder(dst.path.parent, f".{dst.path.name}.scratch-") as copies:
        ready = [_with_rtot_columns(s, m, copies) for s, m in zip(sources, metas, strict=True)]
        aggregate_datasets([r.repo_id for r in ready], dst.repo_id, roots=[r.path for r in ready], aggr_root=tmp)
        point_episode_rows_at_their_files(tmp)
        write_episode_meta(tmp, merged_episode_meta(sources, [m.total_episodes for m in metas]))
    logger.info("%s: %d episodes from %s", dst.path, sum(m.total_episodes for m in metas),
                ", ".join(s.repo_id for s in sources))
    return dst
