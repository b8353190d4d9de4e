"""Scripted demonstrations of every task, recorded into LeRobotDatasets through the project's LeRobot robot
and replayed in the simulator to check they repeat (the physics is deterministic: the scores must match).

    rtot-sim-demo --config_path=configs/demo.yaml [--episodes=10 --embodiment=panda]

The whole RTOT cycle (policies, takeover rounds, evaluation, report) is `rtot-experiment`.
"""

import logging
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.configs import parser

from ..recording.demos import record_expert_demos, replay_demos
from ..robots.rtot_sim import RtotSimConfig
from ..sim.catalog import TASK_FACTS
from ..sim.media import save_strip
from ..sim.options import check_sim_options
from .entry import run_cli

logger = logging.getLogger(__name__)


@dataclass
class DemoConfig:
    tasks: list[str] = field(default_factory=lambda: list(TASK_FACTS))  # which tasks to demonstrate
    embodiment: str = "floating"  # floating (a gripper alone) or panda
    episodes: int = 3  # expert episodes per task
    image_size: int = 96  # square camera images, pixels
    output_dir: Path = Path("outputs/demo")  # one dataset and strip per task
    overwrite: bool = True  # a re-run replaces the previous datasets

    def __post_init__(self) -> None:
        for task in self.tasks:
            check_sim_options("--", task=task, embodiment=self.embodiment, image_size=self.image_size)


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


@parser.wrap()
def demo_cli(cfg: DemoConfig) -> None:
    lines = run_demo(cfg)
    logger.info("mean task score per episode as recorded and as replayed (rice in grams):\n%s", "\n".join(lines))


def main() -> None:
    run_cli(demo_cli)


if __name__ == "__main__":
    main()
