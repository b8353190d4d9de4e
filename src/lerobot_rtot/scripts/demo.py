"""The main job, as far as the project goes today:

1. scripted demonstrations of every task, recorded into LeRobotDatasets through the project's LeRobot robot
   and replayed in the simulator to check they repeat;
2. a small diffusion policy π_I trained by `lerobot-train` on one task's demos, then one round: it is deployed
   with the simulated operator on standby, its takeovers (context + correction) recorded, merged into the
   demos, and π_IT^a trained on the union by `rtot-train` (context actions masked), with the lineage kept.

    rtot-sim-demo --config_path=configs/demo.yaml [--train_steps=100 --takeovers=2]
"""

import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import PreTrainedConfig, parser
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.utils.utils import init_logging

from ..datasets import DatasetRef, dataset_info
from ..datasets.info import format_info
from ..robots.rtot_sim import RtotSimConfig
from ..sim.demos import TASK_TEXT, record_expert_demos, replay_demos
from ..sim.media import save_strip
from ..sim.tasks import TASKS
from ..teleoperators.sim_operator import SimOperatorConfig
from ..training.presets import train_policy
from ..training.rounds import run_round
from .round import RoundConfig

logger = logging.getLogger(__name__)


@dataclass
class DemoConfig:
    tasks: list[str] = field(default_factory=lambda: list(TASKS))
    embodiment: str = "floating"
    episodes: int = 3
    image_size: int = 96
    output_dir: Path = Path("outputs/demo")
    overwrite: bool = True  # a re-run replaces the previous datasets
    takeover_task: str = "pen_in_box"
    train_steps: int = 100  # a smoke-scale policy: it is meant to fail, so the operator has work
    takeovers: int = 2  # takeovers the simulated operator collects in round a (0 skips the round)
    takeover_rollouts: int = 6  # at most this many rollouts for them


def run_demo(cfg: DemoConfig) -> list[str]:
    header = ("task", "episodes", "frames", "recorded", "replayed", "max |Δstate|")
    lines = ["{:<14} {:>8} {:>6} {:>9} {:>9} {:>12}  dataset".format(*header)]
    for task in cfg.tasks:
        root = cfg.output_dir / "datasets" / f"{task}_{cfg.embodiment}"
        if root.exists() and cfg.overwrite:
            shutil.rmtree(root)
        repo_id = f"local/rtot_demo_{task}"
        robot = RtotSimConfig(id=f"demo_{task}", task=task, embodiment=cfg.embodiment, image_size=cfg.image_size)
        recorded = record_expert_demos(robot, repo_id, root, cfg.episodes)
        replayed = replay_demos(robot, repo_id, root, keep_frames_of=1)
        strip = save_strip(cfg.output_dir / f"{task}_{cfg.embodiment}_replay.png", replayed[0].frames)
        frames = sum(r.frames for r in recorded)
        rec = sum(r.recorded_score for r in replayed) / len(replayed)
        rep = sum(r.replayed_score for r in replayed) / len(replayed)
        err = max(r.max_state_error for r in replayed)
        lines.append(f"{task:<14} {len(recorded):>8} {frames:>6} {rec:>9.2f} {rep:>9.2f} {err:>12.2e}  {root}")
        logger.info("%s: dataset %s, replay strip %s", task, root, strip)
    return lines


def run_demo_round(cfg: DemoConfig) -> str:
    """π_I on one task's demos, then round a: takeovers by the simulated operator, merge, retrain π_IT^a."""
    task = cfg.takeover_task
    demos = DatasetRef(f"local/rtot_demo_{task}", cfg.output_dir / "datasets" / f"{task}_{cfg.embodiment}")
    steps = [f"--steps={cfg.train_steps}", f"--save_freq={cfg.train_steps}"]
    ckpt = train_policy(demos, cfg.output_dir / "train" / f"{task}_pi_I", "tiny", *steps, tool="lerobot-train")
    out = cfg.output_dir / "rounds" / f"{task}_a"
    if out.exists() and cfg.overwrite:
        shutil.rmtree(out)
    policy = PreTrainedConfig.from_pretrained(ckpt)
    policy.pretrained_path = ckpt
    robot = RtotSimConfig(id="demo_takeover", task=task, embodiment=cfg.embodiment, image_size=cfg.image_size)
    lineage = run_round(RoundConfig(
        robot=robot, teleop=SimOperatorConfig(robot_id=robot.id), policy=policy, round_name="a",
        num_takeovers=cfg.takeovers, base_repo_id=demos.repo_id, base_root=str(demos.path),
        train_config="tiny", train_args=steps, output_dir=out,
        dataset=DatasetRecordConfig(repo_id=f"local/rtot_demo_{task}_takeovers_a", fps=robot.fps,
                                    num_episodes=cfg.takeover_rollouts, single_task=TASK_TEXT[task],
                                    episode_time_s=TASKS[task].episode_s, push_to_hub=False)))
    merged = lineage["done"]["merge"]
    info = format_info(dataset_info(DatasetRef(merged["repo_id"], Path(merged["root"]))))
    return f"π_IT^a: {lineage['done']['train']['policy']}\n{info}"


@parser.wrap()
def demo_cli(cfg: DemoConfig) -> None:
    lines = run_demo(cfg)
    logger.info("mean task score per episode as recorded and as replayed (rice in grams):\n%s", "\n".join(lines))
    if cfg.takeovers:
        logger.info("round a on %s's %d-step policy: %s", cfg.takeover_task, cfg.train_steps, run_demo_round(cfg))


def main() -> None:
    init_logging()
    demo_cli()


if __name__ == "__main__":
    main()
