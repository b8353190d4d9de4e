"""Run a task's scripted expert over trial configurations; print per-trial scores, save a PNG strip / video.

    rtot-sim-expert --env.task=rice_scoop --env.embodiment=panda --eval.n_episodes=3 --env.trial_split=paper \
        --video=true
"""


import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from lerobot.configs import parser
from tqdm import tqdm

from ..sim import SimWorld, trial_configs
from ..sim.media import save_strip, save_video
from ..sim.rollout import EpisodeResult, run_episode
from .entry import run_cli
from .trial_flags import TrialEnv, TrialRun

logger = logging.getLogger(__name__)


@dataclass
class RunExpertConfig:
    env: TrialEnv = field(default_factory=TrialEnv)  # --env.task, --env.embodiment, --env.trial_split, ...
    eval: TrialRun = field(default_factory=TrialRun)  # --eval.n_episodes
    output_dir: Path = Path("outputs/expert")  # strips and videos
    strip: bool = True  # PNG strip of the first episode
    video: bool = False  # mp4 of every episode


def run_expert(cfg: RunExpertConfig) -> list[EpisodeResult]:
    e = cfg.env
    configs = trial_configs(e.task, e.trial_split, cfg.eval.n_episodes)
    results = []
    with SimWorld(e.task, e.embodiment, image_size=e.image_size) as world:
        for i, config in enumerate(tqdm(configs, desc=f"{e.task} expert on {e.embodiment}", unit="trial")):
            keep = cfg.video or (cfg.strip and i == 0)
            r = run_episode(world, config, keep_frames=keep)
            stem = cfg.output_dir / f"{e.task}_{e.embodiment}_trial{config['seed']}"
            if cfg.strip and i == 0:
                logger.info("strip: %s", save_strip(stem.with_suffix(".png"), r.frames))
            if cfg.video:
                logger.info("video: %s", save_video(stem.with_suffix(".mp4"), r.frames, world.fps))
            r.frames = []
            results.append(r)
    return results


def format_results(task: str, results: list[EpisodeResult]) -> str:
    lines = [f"{'trial':>8} {'score':>7} {'ok':>3} {'ticks':>5}  details"]
    lines += [f"{r.config['seed']:>8} {r.score.score:>7.2f} {'yes' if r.score.success else 'no':>3} {r.ticks:>5}  "
              f"{r.score.details}" for r in results]
    scores = np.array([r.score.score for r in results])
    lines.append(f"{task}: mean score {scores.mean():.3f} ± {scores.std():.3f}, "
                 f"success {np.mean([r.score.success for r in results]):.0%} over {len(results)} trials")
    return "\n".join(lines)


@parser.wrap()
def run_expert_cli(cfg: RunExpertConfig) -> None:
    logger.info("\n%s", format_results(cfg.env.task, run_expert(cfg)))


def main() -> None:
    run_cli(run_expert_cli)


if __name__ == "__main__":
    main()
