"""What the live OOD signal costs per control tick: a trained policy driving the sim robot, its ticks timed
with and without the detector attached (alternating blocks of ticks on the same rollout, so both see the same
mix of planning and queued ticks). The detector re-embeds every tick's observation (an image-encoder pass the
policy itself makes only when it plans) and scores it.

    python benchmarks/live_ood.py --experiment outputs/experiment/cpu/pen_in_box_ee_cam [--policy pi_I_20]
    python benchmarks/live_ood.py --experiment <a run with --policy_scores> --estimator denoising_loss  # held
        # between plans: the score runs the policy, so it is taken where the policy plans
    python benchmarks/live_ood.py --policy_path <pretrained_model> --detector <its detector> --task pen_in_box
"""

import argparse
import json
import logging
import time
from pathlib import Path

import numpy as np
from lerobot.configs import PreTrainedConfig
from lerobot.utils.feature_utils import build_dataset_frame

from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.ood import load_detector
from lerobot_rtot.policy.runner import PolicyRunner
from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.schema import robot_dataset_features
from lerobot_rtot.sim.catalog import task_facts

logger = logging.getLogger("live_ood")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)  # after lerobot configured it
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--experiment", type=Path, default=Path("outputs/experiment/cpu/pen_in_box_ee_cam"))
    ap.add_argument("--policy", default="pi_I_20")
    ap.add_argument("--estimator", default="mcd", help="its detector folder: an estimator or a policy score")
    ap.add_argument("--detector", type=Path, help="a detector folder (default: the experiment's, for --estimator)")
    ap.add_argument("--policy_path", type=Path, help="a pretrained_model folder, instead of the experiment's --policy")
    ap.add_argument("--task", help="the sim task, with --policy_path")
    ap.add_argument("--ticks", type=int, default=800)
    ap.add_argument("--block", type=int, default=40)
    args = ap.parse_args()
    if args.policy_path:
        if not (args.task and args.detector):
            ap.error("--policy_path needs --task and --detector")
        path, task, detector = args.policy_path, args.task, load_detector(args.detector)
    else:
        stages = json.loads((args.experiment / "stages.json").read_text())
        path = Path(stages[f"train_{args.policy}"]["policy"] if f"train_{args.policy}" in stages
                    else stages[f"round_{args.policy.removeprefix('pi_IT_')}"]["policy"])
        detector = load_detector(args.detector or args.experiment / "ood" / "detectors" / args.estimator / args.policy)
        task = read_episode_meta(Path(stages["collect"]["root"]))[0]["task"]
    cfg = PreTrainedConfig.from_pretrained(path)
    robot = RtotSim(RtotSimConfig.for_policy(cfg, id="bench_live", task=task))
    robot.connect()
    features = robot_dataset_features(robot)
    runner = PolicyRunner(path, features, task=task_facts(task).instruction, robot_type=robot.name)
    runner.attach_detector(detector)
    times = {"without": [], "with": []}
    runner.reset()
    for i in range(args.ticks):
        scored = (i // args.block) % 2 == 1
        runner.detector = detector if scored else None
        frame = build_dataset_frame(features, robot.get_observation(), "observation")
        t0 = time.perf_counter()
        action = runner.act(frame)
        times["with" if scored else "without"].append(time.perf_counter() - t0)
        robot.send_action(action)
        if robot.world.is_done():
            robot.reset_episode()
            runner.reset()
    robot.disconnect()
    w, wo = (np.array(times[k]) * 1e3 for k in ("with", "without"))
    logger.info("%s (%s, %d-dim embedding, cameras %s), %d | %d ticks", args.policy_path or args.policy,
                args.detector or args.estimator, detector.dim, {k: f.shape[1:] for k, f in cfg.image_features.items()},
                len(w), len(wo))
    for name, q in (("median", 50), ("p90", 90), ("p99", 99)):
        a, b = np.percentile(w, q), np.percentile(wo, q)
        logger.info("%-44s %7.2f | %7.2f   ratio %.2f", f"policy tick {name}, ms: with | without OOD", a, b, a / b)
    logger.info("%-44s %7.2f ms of the 100 ms tick at 10 fps", "mean OOD cost per tick", w.mean() - wo.mean())


if __name__ == "__main__":
    main()
