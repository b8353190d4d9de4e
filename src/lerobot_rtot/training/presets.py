"""Training from a shipped preset (`configs/train/`, package data) or a config file, the way a user would: LeRobot's
CLI in a subprocess (a training run owns its process: accelerate, dataloader workers, its own logging)."""

from __future__ import annotations

import logging
import os
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

from ..datasets import DatasetRef
from ..shipped import config_file

logger = logging.getLogger(__name__)


def train_policy(dataset: DatasetRef, out: Path, config: str | Path = "tiny", *args: str,
                 tool: str = "rtot-train", threads: int | None = None, log: Path | None = None) -> Path:
    """Train with `tool` (`rtot-train` or `lerobot-train`) from a preset name or config file into a fresh `out`;
    returns the last checkpoint's `pretrained_model`. `threads`: torch's threads in the training (OpenMP's, which
    spin-wait: a two-thread training beside another busy process stalls); `log`: its output there, not here."""
    config = config_file(config, "train")
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(Path(sys.executable).parent / tool), f"--config_path={config}", f"--dataset.repo_id={dataset.repo_id}",
           f"--dataset.root={dataset.path}", f"--output_dir={out}", *args]
    env = {**os.environ, "OMP_NUM_THREADS": str(threads)} if threads else None
    logger.info("training: %s%s", " ".join(cmd), f" (log: {log})" if log else "")
    if log is None:
        subprocess.run(cmd, check=True, env=env)
    else:
        log.parent.mkdir(parents=True, exist_ok=True)
        with log.open("w") as sink:
            if subprocess.run(cmd, env=env, stdout=sink, stderr=subprocess.STDOUT).returncode:
                raise RuntimeError(f"training {out.name} failed; its log: {log}")
    return out / "checkpoints" / "last" / "pretrained_model"


def with_env_normalization(config: Path, mode: str) -> str | None:
    """The text of train config `config` with its environment state (`ENV`) normalized by `mode` (MIN_MAX,
    IDENTITY, ...), or None where it already says so: a run keys its trainings on the config's text, so runs on
    the preset as it is keep their keys. The mapping replaces the policy's defaults whole, so `config` must name
    it: a mapping of `ENV` alone would leave every other input raw."""
    data = yaml.safe_load(Path(config).read_text())
    mapping = (data.get("policy") or {}).get("normalization_mapping")
    if not mapping:
        raise ValueError(f"{config} names no policy.normalization_mapping to set ENV: {mode} in: write the whole "
                         "mapping into it, as configs/train/state.yaml does")
    if mapping.get("ENV") == mode:
        return None
    mapping["ENV"] = mode
    return f"# {Path(config).name} with the environment state normalized by {mode}\n" + yaml.safe_dump(
        data, sort_keys=False)
