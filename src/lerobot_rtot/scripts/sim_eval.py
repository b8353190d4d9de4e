"""A policy alone on a fixed list of sim trials, every rollout recorded as a LeRobotDataset episode with its
trial, score and (with a detector) live OOD distance; prints the per-trial scores.

    rtot-sim-eval --policy.path=outputs/rounds/a/train/checkpoints/last/pretrained_model --task=pen_in_box \
        --split=paper --episodes=10 --repo_id=local/eval_pi_it_a --root=data/eval_pi_it_a \
        [--ood_detector=outputs/ood/detectors/pi_it_a]
"""

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lerobot.configs import PreTrainedConfig, parser

from ..ood.detector import MahalanobisDetector
from ..robots.rtot_sim import RtotSimConfig
from ..sim.demos import RecordedEpisode, record_policy_rollouts
from .entry import run_cli
from .record import policy_from_cli

logger = logging.getLogger(__name__)


@dataclass
class SimEvalConfig:
    repo_id: str = "local/rtot_eval"
    root: Path = Path("outputs/eval")
    policy: PreTrainedConfig | None = None  # --policy.path
    task: str = "pen_in_box"
    embodiment: str = "floating"
    image_size: int = 0  # 0: the policy's training image size (the cameras are the policy's too)
    split: str = "paper"  # paper (10), extended (50) or train
    episodes: int = 10
    batch_size: int = 10  # robots in lockstep on one policy call per tick (as lerobot-eval's --eval.batch_size)
    device: str = "cpu"  # where the policy runs (cuda on a GPU machine); the simulator is on the CPU
    ood_detector: Path | None = None

    def __post_init__(self) -> None:
        self.policy = policy_from_cli() or self.policy
        if self.policy is None:
            raise ValueError("pass --policy.path=<checkpoint>/pretrained_model")

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]


def sim_eval(cfg: SimEvalConfig) -> list[RecordedEpisode]:
    robot = RtotSimConfig.for_policy(cfg.policy, id="eval", task=cfg.task, embodiment=cfg.embodiment,
                                     trial_split=cfg.split, first_trial=0)
    if cfg.image_size:
        robot.image_size = cfg.image_size
    detector = MahalanobisDetector.load(cfg.ood_detector) if cfg.ood_detector else None
    return record_policy_rollouts(Path(cfg.policy.pretrained_path), robot, cfg.repo_id, cfg.root, cfg.episodes,
                                  detector, batch_size=cfg.batch_size, device=cfg.device)


@parser.wrap()
def sim_eval_cli(cfg: SimEvalConfig) -> None:
    results = sim_eval(cfg)
    scores = np.array([r.score for r in results])
    rows = "\n".join(f"{r.config['seed']:>8} {r.score:>7.2f} {r.frames:>6}" for r in results)
    logger.info("%s on %s (%s trials), rollouts in %s:\n%8s %7s %6s\n%s\nmean score %.3f ± %.3f",
                cfg.policy.pretrained_path, cfg.task, cfg.split, cfg.root, "trial", "score", "frames", rows,
                scores.mean(), scores.std())


def main() -> None:
    run_cli(sim_eval_cli)


if __name__ == "__main__":
    main()
