"""A trained policy on disk, loaded the way LeRobot's CLIs load one: config, weights, saved processors.

A path that is not a checkpoint is named with the folder to pass instead; LeRobot would take it for a Hub
repo id and fail offline without saying which path it tried.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch
from huggingface_hub import constants
from lerobot.configs import PreTrainedConfig, parser
from lerobot.policies import get_policy_class, make_pre_post_processors

HINT = "pass the folder a training run saved, e.g. outputs/train/<run>/checkpoints/last/pretrained_model"


def policy_config(path: str | Path, cli_overrides: list[str] | None = None) -> PreTrainedConfig:
    """The config of the policy saved at `path` (a local folder or, online, a Hub repo id), with its
    `pretrained_path`."""
    p = Path(path)
    if p.is_dir() and not (p / "config.json").is_file():
        inner = next((str(c) for c in (p / "pretrained_model", p / "checkpoints" / "last" / "pretrained_model")
                      if (c / "config.json").is_file()), None)
        raise FileNotFoundError(f"no trained policy in {p} (no config.json): "
                                + (f"did you mean {inner}?" if inner else HINT))
    if not p.exists() and (constants.HF_HUB_OFFLINE or p.is_absolute() or str(path).startswith(".")):
        raise FileNotFoundError(f"no trained policy at {p}: the folder does not exist"
                                + (" (and the Hub is offline)" if constants.HF_HUB_OFFLINE else "") + f"; {HINT}")
    cfg = PreTrainedConfig.from_pretrained(path, cli_overrides=cli_overrides or [])
    # absolute and without `..`, links kept (checkpoints/last stays last)
    cfg.pretrained_path = Path(os.path.abspath(p)) if p.is_dir() else path
    return cfg


def load_policy(cfg: PreTrainedConfig, device: str = "cpu"):
    """(policy in eval mode, preprocessor, postprocessor) of the checkpoint `cfg` was read from, on `device`.
    On the CPU its weights are laid out channels-last: PyTorch then runs a convolution of one image through
    oneDNN too, where in the default layout it takes a slower path for a batch of one at the small feature maps
    of a 96 px ResNet-18 (1.8× the encoder's time for one image, here; benchmarks/live_ood.py); a batch's
    outputs are the same to float rounding."""
    cfg.device = device
    policy = get_policy_class(cfg.type).from_pretrained(cfg.pretrained_path, config=cfg).eval()
    if torch.device(device).type == "cpu":
        policy.to(memory_format=torch.channels_last)
    pre, post = make_pre_post_processors(cfg, pretrained_path=str(cfg.pretrained_path),
                                         preprocessor_overrides={"device_processor": {"device": device}})
    return policy, pre, post


def policy_from_cli() -> PreTrainedConfig | None:
    """The checkpoint's config from `--policy.path` (with any `--policy.x=y` overrides), as LeRobot's CLIs load it."""
    path = parser.get_path_arg("policy")
    if not path:
        return None
    return policy_config(path, parser.get_cli_overrides("policy"))
