"""Small real LeRobotDatasets whose frames say where they came from (dataset tag, episode, frame)."""

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
from lerobot.datasets import LeRobotDataset

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.episode_meta import append_episode_meta
from lerobot_rtot.schema import INTERVENTION, rtot_features, rtot_frame

FPS, CAM = 10, "observation.images.cam"


def make(root: Path, tag: int, lengths: list[int], context: int = 0, rtot: bool = True, fps: int = FPS,
         action_names=("x.vel",), source: str = "teleop", camera: bool = True, dagger: int | None = None) -> DatasetRef:
    """Episodes whose state is (dataset tag, episode, frame) and whose camera shows the frame number. With
    `dagger`, as LeRobot's DAgger strategy records them (no RTOT columns): the policy drove each episode's
    first `dagger` frames (`intervention` false), the operator the rest."""
    feats = {"observation.state": {"dtype": "float32", "shape": (3,), "names": ["tag.pos", "ep.pos", "i.pos"]},
             "action": {"dtype": "float32", "shape": (len(action_names),), "names": list(action_names)}}
    if camera:
        feats[CAM] = {"dtype": "video", "shape": (64, 64, 3), "names": ["height", "width", "channels"]}
    if rtot:
        feats |= rtot_features(list(action_names))
    if dagger is not None:
        feats[INTERVENTION] = {"dtype": "bool", "shape": (1,), "names": None}
    ds = LeRobotDataset.create(f"local/d{tag}", fps=fps, features=feats, root=root, robot_type="mock",
                               use_videos=True)
    for e, n in enumerate(lengths):
        for i in range(n):
            frame = {"observation.state": np.array([tag, e, i], np.float32), "task": "t",
                     "action": np.full(len(action_names), 10 * tag + i, np.float32)}
            if camera:
                frame[CAM] = np.full((64, 64, 3), (40 * tag + 8 * i) % 256, np.uint8)
            if rtot:
                ctx = i < context
                frame |= rtot_frame(len(action_names), intervention=not ctx, context=ctx,
                                    policy_action=frame["action"] if ctx else None)
            if dagger is not None:
                frame[INTERVENTION] = np.array([i >= dagger])
            ds.add_frame(frame)
        ds.save_episode()
        if rtot:
            append_episode_meta(root, e, source=source, round="a" if source == "takeover" else None)
    ds.finalize()
    return DatasetRef(f"local/d{tag}", root)


def nan_free(root: Path) -> list[str]:
    """The files under `root` holding a NaN or infinity: JSON a strict parser refuses, parquet floats."""
    def refuse(constant: str):
        raise ValueError(constant)

    bad = []
    for f in sorted(Path(root).rglob("*")):
        try:
            if f.suffix == ".json":
                json.loads(f.read_text(), parse_constant=refuse)
            elif f.suffix == ".jsonl":
                for line in f.read_text().splitlines():
                    json.loads(line, parse_constant=refuse)
            elif f.suffix == ".parquet":
                for col in pq.read_table(f).columns:
                    values = col.combine_chunks()
                    while pa.types.is_list(values.type) or pa.types.is_fixed_size_list(values.type):
                        values = values.flatten()
                    if pa.types.is_floating(values.type) and (
                            values.null_count or not pc.all(pc.is_finite(values)).as_py()):
                        raise ValueError(f"non-finite or null values in {col}")
        except ValueError:
            bad.append(f.relative_to(root).as_posix())
    return bad


def columns(ref: DatasetRef) -> dict[str, np.ndarray]:
    ds = ref.load()
    cols = ds.hf_dataset.with_format("numpy")
    n = ds.num_frames
    return {k: np.asarray(cols[k]).reshape(n, -1) for k in ds.hf_dataset.column_names
            if k not in ("task_index",)} | {"n": n}
