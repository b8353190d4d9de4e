"""The training presets under `configs/train/` and one way to run them: LeRobot's CLI in a subprocess, as a
user would (a training run owns its process: accelerate, dataloader workers, its own logging)."""

from __future__ import annotations

import logging
import shutil
import subprocess
import sys
from pathlib import Path

from ..datasets import DatasetRef

logger = logging.getLogger(__name__)
PRESETS = Path(__file__).resolve().parents[3] / "configs" / "train"


def preset(name: str) -> Path:
    path = PRESETS / f"{name}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"no training preset {path}; the presets ship with the repository's configs/train "
                                f"({sorted(p.stem for p in PRESETS.glob('*.yaml'))}), or pass a config file")
    return path


def config_file(config: str | Path) -> Path:
    """A preset name (tiny, cpu, gpu) or a config file, as the file."""
    return Path(config) if str(config).endswith((".yaml", ".json")) else preset(str(config))


def train_policy(dataset: DatasetRef, out: Path, config: str | Path = "tiny", *args: str,
                 tool: str = "rtot-train") -> Path:
    """Train with `tool` (`rtot-train` or `lerobot-train`) from a preset name or config file into a fresh `out`;
    returns the last checkpoint's `pretrained_model`."""
    config = config_file(config)
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(Path(sys.executable).parent / tool), f"--config_path={config}", f"--dataset.repo_id={dataset.repo_id}",
           f"--dataset.root={dataset.path}", f"--output_dir={out}", *args]
    logger.info("training: %s", " ".join(cmd))
    subprocess.run(cmd, check=True)
    return out / "checkpoints" / "last" / "pretrained_model"
