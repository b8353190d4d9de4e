"""A policy alone on a fixed list of sim trials, with `lerobot-eval`'s flags and its `eval_info.json`, and every
rollout recorded as a LeRobotDataset episode with its trial, score and (with a detector) live OOD distance.

    rtot-sim-eval --policy.path=outputs/rounds/a/train/checkpoints/last/pretrained_model --env.task=pen_in_box \
        --env.trial_split=paper --eval.n_episodes=10 --output_dir=outputs/eval/pi_it_a \
        [--policy.device=cuda] [--ood_detector=outputs/ood/detectors/pi_it_a]

The rollouts are the dataset `--repo_id` in `<output_dir>/rollouts`.
"""

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lerobot.configs import PreTrainedConfig, parser

from ..ood.detector import load_detector
from ..policy.checkpoint import policy_from_cli
from ..recording.demos import RecordedEpisode, record_policy_rollouts
from ..robots.rtot_sim import RtotSimConfig
from .entry import run_cli
from .trial_flags import TrialEnv, TrialRun

logger = logging.getLogger(__name__)


@dataclass
class EvalEnv(TrialEnv):
    """The cameras and state layout are the policy's, and so is the image size unless given."""

    image_size: int | None = None  # None: the policy's training image size


@dataclass
class EvalRun(TrialRun):
    batch_size: int = 10  # robots in lockstep on one policy call per tick, as lerobot-eval's vector envs

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.batch_size < 1:
            raise ValueError(f"--eval.batch_size={self.batch_size}: at least one robot")


@dataclass
class SimEvalConfig:
    policy: PreTrainedConfig | None = None  # --policy.path (and --policy.device: where it runs, e.g. cuda)
    env: EvalEnv = field(default_factory=EvalEnv)  # --env.task, --env.trial_split, ...
    eval: EvalRun = field(default_factory=EvalRun)  # --eval.n_episodes, --eval.batch_size
    output_dir: Path = Path("outputs/eval")  # eval_info.json, and the rollouts dataset in rollouts/
    repo_id: str = "local/rtot_eval"  # the rollouts dataset's repo id
    ood_detector: Path | None = None  # a detector for this policy (rtot-ood): the live distance per frame
    seed: int | None = 1000  # seeds the policy's sampling noise per trial group and tick (lerobot-eval's --seed)

    def __post_init__(self) -> None:
        self.policy = policy_from_cli() or self.policy
        if self.policy is None:
            raise ValueError("pass --policy.path=<checkpoint>/pretrained_model")
        if (self.output_dir / "eval_info.json").exists() or (self.output_dir / "rollouts").exists():
            raise FileExistsError(f"{self.output_dir} already holds an evaluation; pass a new --output_dir")

    @classmethod
    def __get_path_fields__(cls) -> list[str]:
        return ["policy"]


def sim_eval(cfg: SimEvalConfig) -> list[RecordedEpisode]:
    e = cfg.env
    robot = RtotSimConfig.for_policy(cfg.policy, id="eval", task=e.task, embodiment=e.embodiment,
                                     trial_split=e.trial_split, first_trial=0)
    if e.image_size:
        robot.image_size = e.image_size
    detector = load_detector(cfg.ood_detector) if cfg.ood_detector else None
    return record_policy_rollouts(Path(cfg.policy.pretrained_path), robot, cfg.repo_id, cfg.output_dir / "rollouts",
                                  cfg.eval.n_episodes, detector, batch_size=cfg.eval.batch_size,
                                  device=cfg.policy.device or "cpu", noise_seed=cfg.seed)


def eval_info(results: list[RecordedEpisode], seconds: float) -> dict:
    """`lerobot-eval`'s layout (per episode, overall); the sum of rewards is the task score."""
    scores = [r.score for r in results]
    return {"per_episode": [{"episode_ix": r.index, "sum_reward": r.score, "success": r.success,
                             "seed": r.config["seed"], "frames": r.frames} for r in results],
            "overall": {"avg_sum_reward": float(np.mean(scores)),
                        "pc_success": 100.0 * float(np.mean([r.success for r in results])),
                        "n_episodes": len(results), "eval_s": seconds, "eval_ep_s": seconds / len(results)}}


@parser.wrap()
def sim_eval_cli(cfg: SimEvalConfig) -> None:
    start = time.perf_counter()
    results = sim_eval(cfg)
    info = eval_info(results, time.perf_counter() - start)
    (cfg.output_dir / "eval_info.json").write_text(json.dumps(info, indent=2))
    rows = "\n".join(f"{r.config['seed']:>8} {r.score:>7.2f} {r.frames:>6}" for r in results)
    logger.info("%s on %s (%s trials), rollouts in %s:\n%8s %7s %6s\n%s\nmean score %.3f, success %.0f %%",
                cfg.policy.pretrained_path, cfg.env.task, cfg.env.trial_split, cfg.output_dir / "rollouts",
                "trial", "score", "frames", rows, info["overall"]["avg_sum_reward"], info["overall"]["pc_success"])


def main() -> None:
    run_cli(sim_eval_cli)


if __name__ == "__main__":
    main()
