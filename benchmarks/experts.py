"""Scripted-expert success and score over the extended trial list, per task and embodiment.

The issue's bar: pen >= 95 % success, trousers mean score >= 0.9, rice near the paper's best policy (49.2 g in
45 s). Cameras are not rendered (the experts read privileged state), so this measures the experts only.

    MUJOCO_GL=egl python benchmarks/experts.py [--trials 50] [--tasks pen_in_box ...] [--embodiments floating panda]
"""

import argparse
import logging
import os
import time

import numpy as np
from tqdm import tqdm

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_rtot.sim import SimWorld, trial_configs
from lerobot_rtot.sim.rollout import run_episode

BAR = {"pen_in_box": ("success", 0.95), "trousers_fold": ("mean score", 0.9), "rice_scoop": ("mean grams", 49.2)}
logger = logging.getLogger("experts")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--tasks", nargs="+", default=list(BAR))
    ap.add_argument("--embodiments", nargs="+", default=["floating", "panda"])
    args = ap.parse_args()
    rows = [f"{'task':<14} {'embodiment':<9} {'trials':>6} {'success':>8} {'mean':>7} {'std':>6} {'min':>6} "
            f"{'bar':>14} {'s/trial':>8}  failed trials"]
    for task in args.tasks:
        for emb in args.embodiments:
            with SimWorld(task, emb, image_size=32) as world:
                t0 = time.perf_counter()
                results = [run_episode(world, c) for c in tqdm(trial_configs(task, "extended", args.trials),
                                                               desc=f"{task}/{emb}", unit="trial")]
                secs = (time.perf_counter() - t0) / len(results)
            scores = np.array([r.score.score for r in results])
            success = np.mean([r.score.success for r in results])
            kind, bar = BAR[task]
            failed = [r.config["seed"] for r in results if not r.score.success]
            rows.append(f"{task:<14} {emb:<9} {len(results):>6} {success:>8.0%} {scores.mean():7.2f} "
                        f"{scores.std():6.2f} {scores.min():6.2f} {kind + ' ' + str(bar):>14} {secs:8.1f}  {failed}")
            logger.info(rows[-1])
    logger.info("\n%s", "\n".join(rows))


if __name__ == "__main__":
    main()
