"""Training from a shipped preset (`configs/train/`, package data) or a config file, the way a user would: LeRobot's
CLI in a subprocess (a training run owns its process: accelerate, dataloader workers, its own logging)."""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
from pathlib import Path

from ..datasets import DatasetRef
from ..shipped import config_file

logger = logging.getLogger(__name__)


def train_policy(dataset: DatasetRef, out: Path, config: str | Path = "tiny", *args: str,
                 tool: str = "rtot-train") -> Path:
    """Train with `tool` (`rtot-train` or `lerobot-train`) from a preset name or config file into a fresh `out`;
    returns the last checkpoint's `pretrained_model`."""
    config = config_file(config, "train")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(Path(sys.executable).parent / tool), f"--config_path={config}", f"--dataset.repo_id={dataset.repo_id}",
           f"--dataset.root={dataset.path}", f"--output_dir={out}", *args]
    logger.info("training: %s", " ".join(cmd))
    subprocess.run(cmd, check=True)
    return out / "checkpoints" / "last" / "pretrained_model"
