"""Simulator ticks per second (physics step + both cameras at 96 px) per task and embodiment, on one core.

Prints each figure beside its budget (docs/design.md) and, measured in the same run, the physics-only and
render-only rates it is made of (this machine is noisy: read the ratios). The state lane renders nothing: its
rollouts run at the physics rate, which has a budget of its own where a protocol needs one (rice: 45 s trials).

    MUJOCO_GL=egl python benchmarks/sim_speed.py [--ticks 150] [--image-size 96]
"""

import argparse
import logging
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("LP_NUM_THREADS", "1")  # llvmpipe would otherwise render on every core

from lerobot_rtot.sim import SimWorld, trial_configs

BUDGET = {("pen_in_box", "floating"): 150, ("trousers_fold", "floating"): 25, ("rice_scoop", "floating"): 20,
          ("pen_in_box", "panda"): 30}
PHYSICS_BUDGET = {("rice_scoop", "floating"): 40}  # the state lane's rate: no camera
logger = logging.getLogger("sim_speed")


def measure(task: str, embodiment: str, ticks: int, image_size: int) -> dict[str, float]:
    with SimWorld(task, embodiment, image_size=image_size) as world:
        physics = render = 0.0
        done = 0
        configs = trial_configs(task, "extended")
        while done < ticks:
            world.reset(configs[done % len(configs)])
            expert = world.expert()
            for _ in range(min(world.max_ticks, ticks - done)):
                a = expert.act()
                t0 = time.perf_counter()
                world.step(a)
                t1 = time.perf_counter()
                world.observe()
                render += time.perf_counter() - t1
                physics += t1 - t0
                done += 1
                if world.is_done():
                    break
    return {"tick": done / (physics + render), "physics": done / physics, "render": done / render}


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=150)
    ap.add_argument("--image-size", type=int, default=96)
    args = ap.parse_args()
    rows = [f"{'task':<14} {'embodiment':<9} {'ticks/s':>8} {'budget':>7} {'ratio':>6}  {'physics/s':>9} "
            f"{'budget':>7} {'ratio':>6}  {'render/s':>8}  verdict"]

    def against(rate: float, budget: int | None) -> tuple[str, bool]:
        """The budget and the ratio to it, as columns, and whether it is met."""
        if budget is None:
            return f"{'-':>7} {'-':>6}", True
        return f"{budget:>7} {rate / budget:6.2f}", rate >= budget

    for task in ("pen_in_box", "trousers_fold", "rice_scoop"):
        for emb in ("floating", "panda"):
            r = measure(task, emb, args.ticks, args.image_size)
            (tick, tick_ok), (phys, phys_ok) = (against(r["tick"], BUDGET.get((task, emb))),
                                                against(r["physics"], PHYSICS_BUDGET.get((task, emb))))
            has = (task, emb) in BUDGET or (task, emb) in PHYSICS_BUDGET
            verdict = "no budget" if not has else ("ok" if tick_ok and phys_ok else "BELOW BUDGET")
            rows.append(f"{task:<14} {emb:<9} {r['tick']:8.1f} {tick}  {r['physics']:9.1f} {phys}  "
                        f"{r['render']:8.1f}  {verdict}")
            logger.info(rows[-1])
    logger.info("\nticks/s = one control tick (physics) + 2 cameras at %d px, LP_NUM_THREADS=%s\n%s",
                args.image_size, os.environ["LP_NUM_THREADS"], "\n".join(rows))


if __name__ == "__main__":
    main()
