"""The paper's Algorithm 1 on recorded rollouts: a Mahalanobis detector per policy (fitted on its own training
data), distances of every rollout frame under every policy, violin and per-trial PNGs.

    rtot-ood --config_path=ood.yaml      # models: [{name, policy, repo_id, root}], rollouts: [{repo_id, root}]
    rtot-ood --config_path=ood.yaml --estimators='[mcd, oas]' --output_dir=outputs/ood   # figures: the first
    rtot-ood --config_path=ood.yaml --policy_scores='[denoising_loss, chunk_spread, unet_mid, learned_risk]'
        # the scores that read the policy, on the rollouts that name it as their `policy`
"""

import logging
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser

from ..choices import check_choices
from ..ood.analysis import ModelSpec, RolloutSpec, run_algorithm1
from ..ood.estimators import ESTIMATORS
from ..ood.policy_scores import SCORES as POLICY_SCORES
from .entry import run_cli

logger = logging.getLogger(__name__)


@dataclass
class OodConfig:
    models: list[ModelSpec] = field(default_factory=list)  # [{name, policy, repo_id, root}]: a detector each
    rollouts: list[RolloutSpec] = field(default_factory=list)  # [{repo_id, root, name?}]: frames to score
    estimators: list[str] = field(default_factory=lambda: ["mcd"])  # mcd | sklearn_mcd | empirical | oas | ledoit_wolf
    # the scores that read the policy, each on the rollouts that name it as their `policy`: its own failure scores
    # (denoising_loss | chunk_spread | plan_loss), where it plans, each scored frame a few of its plans (plan_loss
    # one, live the policy's own); unet_mid, the distance in its U-Net's features, every frame; learned_risk,
    # learned from those rollouts' outcomes and judged out of fold
    policy_scores: list[str] = field(default_factory=list)
    alpha: float = 0.05  # the calibrated threshold's false-alarm rate on in-distribution frames
    ridge: float = 0.0  # added to the covariance diagonal (for fewer frames than dimensions)
    batch_size: int = 64  # frames per embedding batch
    output_dir: Path = Path("outputs/ood")  # distances.parquet, figures, detectors/

    def __post_init__(self) -> None:
        if not self.models or not self.rollouts:
            raise ValueError("give at least one model ({name, policy, repo_id, root}) and one rollout dataset "
                             "({repo_id, root}), e.g. in a YAML passed as --config_path")
        check_choices("--estimators", self.estimators, ESTIMATORS, at_least_one=True)
        check_choices("--policy_scores", self.policy_scores, POLICY_SCORES)
        for m in self.models:  # before anything is written
            if not (Path(m.policy) / "config.json").is_file():
                raise FileNotFoundError(f"model {m.name}: no policy at {m.policy}; pass its pretrained_model folder")


@parser.wrap()
def rtot_ood(cfg: OodConfig) -> None:
    df = run_algorithm1(cfg.models, cfg.rollouts, cfg.output_dir, cfg.estimators, cfg.alpha, cfg.ridge,
                        cfg.batch_size, policy_scores=cfg.policy_scores)
    summary = df.groupby(["estimator", "model", "rollout"])["distance"].describe()[["count", "mean", "50%", "max"]]
    logger.info("distances in %s:\n%s", cfg.output_dir / "distances.parquet", summary)


def main() -> None:
    run_cli(rtot_ood)


if __name__ == "__main__":
    main()
