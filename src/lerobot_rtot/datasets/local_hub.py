"""A local hub: a folder laid out like the Hugging Face Hub, `<hub>/<repo_id>`.

With `HF_LEROBOT_HOME=<hub>`, `LeRobotDataset(repo_id)` and `lerobot-train --dataset.repo_id=<repo_id>` find a
pushed dataset with no `root`; with `--dataset.root=<hub>/<repo_id>` they do anywhere. Nothing goes online:
for the real Hub, use LeRobot's own `LeRobotDataset.push_to_hub`.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

from .staging import DatasetRef, staged

logger = logging.getLogger(__name__)


def push_local(src: DatasetRef, hub: str, repo_id: str | None = None, overwrite: bool = False) -> DatasetRef:
    """Copy `src` (checked loadable first) to `<hub>/<repo_id>`, replacing an older push only if `overwrite`."""
    src.load()
    repo_id = repo_id or src.repo_id
    dst = DatasetRef(repo_id, Path(hub) / repo_id)
    with staged(dst.path, overwrite) as tmp:
        shutil.copytree(src.path, tmp)
    logger.info("pushed %s to the local hub %s as %s", src.path, hub, dst.repo_id)
    return dst
