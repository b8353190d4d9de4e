"""Evaluation rollouts/s: robots in lockstep on one batched policy call per tick against one at a time, and two
batched evaluations side by side (the experiment's `eval_workers: 2`, a process each) against one.

The same policy, the same trials (the extended list), recorded as `rtot-sim-eval` records them; the policy runs
on the loop's single torch thread (as in evaluation), so one evaluation leaves the second core idle. Without
`--policy`, a state-lane policy is trained for `--steps` on fresh expert demos first (its skill does not
matter here, only the cost of its calls, which a failing policy pays for the whole episode).

    MUJOCO_GL=egl python benchmarks/eval_throughput.py [--policy <pretrained_model>] [--episodes 20] [--batch 10]
"""

import argparse
import logging
import os
import tempfile
import time
from functools import partial
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot.configs import PreTrainedConfig

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.experiment.protocol import record_evaluation
from lerobot_rtot.experiment.stages import Stages
from lerobot_rtot.recording.demos import record_expert_demos, record_policy_rollouts
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.training.presets import train_policy

logger = logging.getLogger("eval_throughput")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--policy", type=Path)
    ap.add_argument("--task", default="pen_in_box")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--batch", type=int, default=10)
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rtot_eval_bench_"))
    if args.policy is None:
        demos = RtotSimConfig(id="demos", task=args.task, camera_names=[], state="tcp", env_state=True)
        record_expert_demos(demos, "local/demos", work / "demos", 20)
        args.policy = train_policy(DatasetRef("local/demos", work / "demos"), work / "train", "state",
                                   f"--steps={args.steps}", f"--save_freq={args.steps}")
    robot = RtotSimConfig.for_policy(PreTrainedConfig.from_pretrained(args.policy), id="bench", task=args.task,
                                     trial_split="extended", first_trial=0)
    rates = {}
    for batch in (1, args.batch):
        t0 = time.perf_counter()
        eps = record_policy_rollouts(args.policy, robot, f"local/b{batch}", work / f"b{batch}", args.episodes,
                                     batch_size=batch)
        seconds = time.perf_counter() - t0
        rates[batch] = (args.episodes / seconds, sum(e.frames for e in eps) / seconds)
    t0 = time.perf_counter()
    Stages(work / "side").run_all([(f"eval_{k}", {"k": k}, partial(
        record_evaluation, args.policy, robot, DatasetRef(f"local/side{k}", work / f"side{k}"), args.episodes,
        args.batch, "cpu")) for k in range(2)], workers=2)
    side = 2 * args.episodes / (time.perf_counter() - t0)
    (one, one_ticks), (many, many_ticks) = rates[1], rates[args.batch]
    logger.info("\n%s, %d episodes per run, policy %s\n%-44s %8.2f | %.2f   ratio %.2f\n%-44s %8.0f | %.0f\n"
                "%-44s %8.2f | %.2f   ratio %.2f", args.task, args.episodes, args.policy,
                f"rollouts/s: batch {args.batch} | one at a time", many, one, many / one,
                "ticks/s recorded: batched | one at a time", many_ticks, one_ticks,
                "rollouts/s: two evaluations side by side | one", side, many, side / many)


if __name__ == "__main__":
    main()
