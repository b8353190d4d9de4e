"""Episode-level facts RTOT keeps beside a LeRobotDataset: `meta/rtot_episodes.jsonl`, one JSON object per
episode (`episode_index` plus free-form fields: trial configuration, score, source, round...).

A sidecar rather than extra columns in LeRobot's own `meta/episodes` parquet, whose schema LeRobot owns;
pandas reads it with `pd.read_json(path, lines=True)`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

FILENAME = "meta/rtot_episodes.jsonl"
# the recording's own note of its finished rollouts (`recording.resume`): the recorder's, not the writer's
ROLLOUTS = "meta/rtot_rollouts.json"
# the writer's copies of the episodes it was handed and has not yet made durable (`datasets.spool`)
SPOOL = "meta/rtot_spool"


def save_episode(dataset: Any, **fields: Any) -> int:
    """Save a LeRobotDataset's buffered episode with `fields` beside it; returns its index. The one way an
    episode is written, live (`takeover/writer.py`) or in lockstep (`recording/demos.py`). Its cameras are
    encoded one after another: LeRobot's parallel encoding starts a process per camera per save, each
    importing the recording program anew (spawn), seconds each against a fraction of a second of encoding."""
    index = dataset.num_episodes
    dataset.save_episode(parallel_encoding=False)
    append_episode_meta(dataset.root, index, **fields)
    return index


def append_episode_meta(root: Path, episode_index: int, **fields: Any) -> None:
    path = Path(root) / FILENAME
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as f:
        f.write(json.dumps({"episode_index": episode_index, **fields}, default=float) + "\n")


def read_episode_meta(root: Path) -> dict[int, dict[str, Any]]:
    path = Path(root) / FILENAME
    if not path.exists():
        return {}
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {r["episode_index"]: r for r in rows}


def write_episode_meta(root: Path, rows: list[dict[str, Any]]) -> None:
    """Replace the sidecar with `rows` (each with its `episode_index`); no rows, no file."""
    path = Path(root) / FILENAME
    path.unlink(missing_ok=True)
    for row in rows:
        append_episode_meta(root, **row)
