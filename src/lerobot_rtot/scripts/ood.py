"""The paper's Algorithm 1 on recorded rollouts: a Mahalanobis detector per policy (fitted on its own training
data), distances of every rollout frame under every policy, violin and per-trial PNGs.

    rtot-ood --config_path=ood.yaml      # models: [{name, policy, repo_id, root}], rollouts: [{repo_id, root}]
    rtot-ood --config_path=ood.yaml --estimator=oas --output_dir=outputs/ood
"""

import logging
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser
from lerobot.utils.utils import init_logging

from ..ood.analysis import ModelSpec, RolloutSpec, run_algorithm1
from ..ood.estimators import ESTIMATORS

logger = logging.getLogger(__name__)


@dataclass
class OodConfig:
    models: list[ModelSpec] = field(default_factory=list)
    rollouts: list[RolloutSpec] = field(default_factory=list)
    estimator: str = "mcd"  # mcd | sklearn_mcd | empirical | oas | ledoit_wolf
    alpha: float = 0.05  # the calibrated threshold's false-alarm rate on in-distribution frames
    ridge: float = 0.0
    batch_size: int = 64
    output_dir: Path = Path("outputs/ood")

    def __post_init__(self) -> None:
        if not self.models or not self.rollouts:
            raise ValueError("give at least one model ({name, policy, repo_id, root}) and one rollout dataset "
                             "({repo_id, root}), e.g. in a YAML passed as --config_path")
        if self.estimator not in ESTIMATORS:
            raise ValueError(f"--estimator={self.estimator!r}: choose one of {sorted(ESTIMATORS)}")


@parser.wrap()
def rtot_ood(cfg: OodConfig) -> None:
    df = run_algorithm1(cfg.models, cfg.rollouts, cfg.output_dir, cfg.estimator, cfg.alpha, cfg.ridge, cfg.batch_size)
    summary = df.groupby(["model", "rollout"])["distance"].describe()[["count", "mean", "50%", "max"]]
    logger.info("distances (%s) in %s:\n%s", cfg.estimator, cfg.output_dir / "distances.parquet", summary)


def main() -> None:
    init_logging()
    rtot_ood()


if __name__ == "__main__":
    main()
