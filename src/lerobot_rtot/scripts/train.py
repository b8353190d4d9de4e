"""`lerobot-train` on takeover data: context frames' actions masked from the loss, optionally balanced.

Every `lerobot-train` flag works as it does there (it is LeRobot's training loop, given this project's view of
the dataset); added flags:

    --context=mask|imitate   context frames' actions as targets? (default mask; imitate = the paper's reading)
    --takeover_share=0.5     draw this share of samples from takeover episodes (IWR's balance; default: natural)
    --normalization_stats=initial  normalize with the initial demonstrations' statistics alone (default: all)
    --camera=ee_cam          train on this camera only (the paper uses one), default: every camera

    rtot-train --config_path=configs/train/cpu.yaml --dataset.repo_id=local/d_it_a --dataset.root=data/d_it_a \
        --camera=ee_cam --output_dir=outputs/train/pi_it_a
    accelerate launch --multi_gpu --num_processes=2 -m lerobot_rtot.scripts.train ...   # multi-GPU, same flags
"""

import contextlib
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass

import lerobot.policies  # noqa: F401  registers the policy types --policy.type chooses from
import torch
from huggingface_hub import constants
from lerobot.configs import PreTrainedConfig, parser
from lerobot.configs.train import TrainPipelineConfig
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.utils.feature_utils import dataset_to_policy_features

from ..choices import check_choice
from ..datasets import DatasetRef
from ..lerobot_internals import run_training, training_datasets
from ..training import CONTEXT_MODES, STATS_SOURCES, TakeoverTrainingData
from .entry import run_cli

logger = logging.getLogger(__name__)


@dataclass
class RtotTrainConfig(TrainPipelineConfig):
    context: str = "mask"  # mask: no loss on takeover context actions (the policy's own); imitate: train on them
    takeover_share: float | None = None  # oversample takeover episodes to this share of each batch (None: as recorded)
    camera: str | None = None  # the one camera the policy sees (None: every camera of the dataset)
    # all: the statistics of every episode (LeRobot's); initial: of the non-takeover episodes alone, so takeovers do
    # not widen the ranges the policy's inputs and actions are scaled to
    normalization_stats: str = "all"

    def validate(self) -> None:
        super().validate()
        check_choice("--context", self.context, CONTEXT_MODES)
        check_choice("--normalization_stats", self.normalization_stats, STATS_SOURCES)


def select_camera(cfg: RtotTrainConfig) -> None:
    """Give the policy the state and one camera as inputs (it would otherwise take every camera)."""
    meta = DatasetRef(cfg.dataset.repo_id, cfg.dataset.root).meta()
    features = dataset_to_policy_features(meta.features)
    key = f"observation.images.{cfg.camera}"
    if key not in features:
        raise ValueError(f"--camera={cfg.camera}: the dataset has "
                         f"{[k.removeprefix('observation.images.') for k in meta.camera_keys]}")
    cfg.policy.input_features = {k: f for k, f in features.items() if f.type is not FeatureType.ACTION and (
        f.type is not FeatureType.VISUAL or k == key)}


def unnormalized_inputs(policy: PreTrainedConfig, features: dict[str, PolicyFeature]) -> dict[str, str]:
    """The features (and their types) the policy's normalizer passes through raw: LeRobot normalizes by feature
    type, and a type its `normalization_mapping` does not name is left as it is. Its diffusion defaults name no
    `ENV`, which fed rice's grams (0-100) to the network beside positions in metres."""
    mapping = getattr(policy, "normalization_mapping", {})
    return {k: f.type.value for k, f in features.items() if f.type.value not in mapping}


def warn_unnormalized(policy: PreTrainedConfig, features: dict[str, PolicyFeature]) -> None:
    if raw := unnormalized_inputs(policy, features):
        types = sorted(set(raw.values()))
        logger.warning("%s reach the policy unnormalized: its normalization_mapping names no %s. If that is not "
                       "meant, add %s under policy.normalization_mapping in the config, as configs/train/state.yaml "
                       "does for ENV", sorted(raw), " or ".join(types), ", ".join(f"{t}: MIN_MAX" for t in types))


@contextlib.contextmanager
def takeover_view(cfg: RtotTrainConfig) -> Iterator[None]:
    """While LeRobot trains, its training split is seen through `TakeoverTrainingData`."""
    def view(train_cfg, train, evaluation):
        policy = train_cfg.policy
        return TakeoverTrainingData(train, policy.action_delta_indices, mask_context=cfg.context == "mask",
                                    takeover_share=cfg.takeover_share,
                                    drop_n_last_frames=getattr(policy, "drop_n_last_frames", 0),
                                    seed=cfg.seed or 0, stats_from=cfg.normalization_stats), evaluation

    with training_datasets(view):
        yield


def one_thread_without_cameras(camera_keys: list[str]) -> None:
    """A policy that sees no camera trains on one torch thread unless OMP_NUM_THREADS says otherwise: on two cores
    a second thread buys the state preset 7 % alone (12.0 against 11.2 steps/s) and stalls it beside any other
    busy process (OpenMP's threads spin-wait). With cameras torch's default stands."""
    if not camera_keys and "OMP_NUM_THREADS" not in os.environ:
        torch.set_num_threads(1)


def rtot_train(cfg: RtotTrainConfig) -> None:
    if cfg.dataset.root or constants.HF_HUB_OFFLINE:  # a local dataset: name a missing folder or damaged file
        ref = DatasetRef(cfg.dataset.repo_id, cfg.dataset.root)
        ref.verify()
        meta = ref.meta()  # before LeRobot looks for it on the Hub
        if cfg.policy is not None:
            warn_unnormalized(cfg.policy, dataset_to_policy_features(meta.features))
        one_thread_without_cameras(meta.camera_keys)
    if cfg.policy is not None and cfg.context == "mask" and hasattr(cfg.policy, "do_mask_loss_for_padding"):
        cfg.policy.do_mask_loss_for_padding = True  # diffusion applies action_is_pad only with this on
    if cfg.camera and cfg.policy is not None:
        select_camera(cfg)
    logger.info("training with context frames' actions %s%s, normalization statistics of %s episodes, %d torch "
                "threads", "masked" if cfg.context == "mask" else "imitated",
                f", {cfg.takeover_share:.0%} of samples from takeovers" if cfg.takeover_share else "",
                cfg.normalization_stats, torch.get_num_threads())
    with takeover_view(cfg):
        run_training(cfg)


@parser.wrap()
def rtot_train_cli(cfg: RtotTrainConfig) -> None:
    rtot_train(cfg)


def main() -> None:
    run_cli(rtot_train_cli, plugins=True, configs="train")


if __name__ == "__main__":
    main()
