"""The main job, as far as the project goes today:

1. scripted demonstrations of every task, recorded into LeRobotDatasets through the project's LeRobot robot
   and replayed in the simulator to check they repeat;
2. a small diffusion policy trained by `lerobot-train` on one task's demos, then deployed with the simulated
   operator on standby: `rtot-record --takeover=true` records its takeovers (context + correction).

    rtot-sim-demo --config_path=configs/demo.yaml [--train_steps=100 --takeover_rollouts=3]
"""

import logging
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import PreTrainedConfig, parser
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.utils.utils import init_logging

from ..robots.rtot_sim import RtotSimConfig
from ..sim.demos import TASK_TEXT, record_expert_demos, replay_demos
from ..sim.media import save_strip
from ..sim.tasks import TASKS
from ..teleoperators.sim_operator import SimOperatorConfig
from .record import RtotRecordConfig, rtot_record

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
    takeover_rollouts: int = 3  # 0 skips the takeover stage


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


def train_smoke_policy(dataset_root: Path, repo_id: str, out: Path, steps: int) -> Path:
    """`lerobot-train` at a size that runs in a minute on a CPU; returns the checkpoint's pretrained_model."""
    if out.exists():
        shutil.rmtree(out)
    cmd = [str(Path(sys.executable).parent / "lerobot-train"), f"--dataset.repo_id={repo_id}",
           f"--dataset.root={dataset_root}", "--policy.type=diffusion", "--policy.device=cpu",
           "--policy.push_to_hub=false", "--policy.pretrained_backbone_weights=null", "--policy.down_dims=[32,64]",
           "--policy.horizon=8", "--policy.n_action_steps=4", "--policy.crop_shape=null",
           "--policy.num_inference_steps=4", f"--steps={steps}", "--batch_size=8", "--num_workers=0",
           f"--output_dir={out}", "--wandb.enable=false", "--env_eval_freq=0", f"--save_freq={steps}",
           f"--log_freq={max(1, steps // 5)}"]
    logger.info("training a smoke-scale diffusion policy: %s", " ".join(cmd))
    subprocess.run(cmd, check=True)
    return out / "checkpoints" / "last" / "pretrained_model"


def run_takeovers(cfg: DemoConfig) -> str:
    task = cfg.takeover_task
    demos = cfg.output_dir / "datasets" / f"{task}_{cfg.embodiment}"
    ckpt = train_smoke_policy(demos, f"local/rtot_demo_{task}", cfg.output_dir / "train" / task, cfg.train_steps)
    root = cfg.output_dir / "datasets" / f"{task}_{cfg.embodiment}_takeovers"
    if root.exists() and cfg.overwrite:
        shutil.rmtree(root)
    policy = PreTrainedConfig.from_pretrained(ckpt)
    policy.pretrained_path = ckpt
    robot = RtotSimConfig(id="demo_takeover", task=task, embodiment=cfg.embodiment, image_size=cfg.image_size)
    rec = RtotRecordConfig(robot=robot, teleop=SimOperatorConfig(robot_id=robot.id), takeover=True, policy=policy,
                           round_name="a", dataset=DatasetRecordConfig(
                               repo_id=f"local/rtot_demo_{task}_takeovers", root=str(root), fps=robot.fps,
                               num_episodes=cfg.takeover_rollouts, single_task=TASK_TEXT[task],
                               episode_time_s=TASKS[task].episode_s, push_to_hub=False))
    ds = rtot_record(rec)
    return (f"{cfg.takeover_rollouts} rollouts of the {cfg.train_steps}-step policy on {task}: {ds.num_episodes} "
            f"takeover episodes, {ds.num_frames} frames, in {root}")


@parser.wrap()
def demo_cli(cfg: DemoConfig) -> None:
    lines = run_demo(cfg)
    logger.info("mean task score per episode as recorded and as replayed (rice in grams):\n%s", "\n".join(lines))
    if cfg.takeover_rollouts:
        logger.info("takeovers by the simulated operator: %s", run_takeovers(cfg))


def main() -> None:
    init_logging()
    demo_cli()


if __name__ == "__main__":
    main()
