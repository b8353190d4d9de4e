"""Training throughput of `rtot-train` (context masking on) against plain `lerobot-train`, and merge time.

Records 60 + 40 expert episodes of pen-in-box (the second set stands in for takeovers: merge time and the
masking view's per-sample cost do not depend on which frames are flagged), merges them with `rtot-dataset`'s
merge, then trains both entries on the merged dataset with the same preset, alternating, and reads LeRobot's
own per-step timing (update + data loading) from the last logging window of each run. Budget: rtot-train
>= 0.95x plain lerobot-train samples/s.

    MUJOCO_GL=egl python benchmarks/train_throughput.py [--preset configs/train/cpu.yaml] [--steps 30]
"""

import argparse
import logging
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_rtot.datasets import DatasetRef, merge
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.sim.demos import record_expert_demos

logger = logging.getLogger("train_throughput")
ROOT = Path(__file__).parents[1]
TIMING = re.compile(r"updt_s:([\d.]+) data_s:([\d.]+)")


def samples_per_s(tool: str, merged: DatasetRef, out: Path, preset: Path, steps: int, batch: int) -> float:
    cmd = [str(Path(sys.executable).parent / tool), f"--config_path={preset}", f"--dataset.repo_id={merged.repo_id}",
           f"--dataset.root={merged.path}", f"--output_dir={out}", f"--steps={steps}", f"--batch_size={batch}",
           f"--log_freq={steps // 3}", f"--save_freq={steps}", "--save_checkpoint=false"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if p.returncode:
        raise RuntimeError(f"{tool} failed:\n{p.stderr[-3000:]}")
    update, data = (float(v) for v in TIMING.findall(p.stdout + p.stderr)[-1])
    return batch / (update + data)


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", type=Path, default=ROOT / "configs" / "train" / "cpu.yaml")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--image-size", type=int, default=64)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rtot_train_bench_"))
    parts = []
    for name, first, n in (("initial", 0, 60), ("takeovers", 60, 40)):
        cfg = RtotSimConfig(id=name, task="pen_in_box", image_size=args.image_size, first_trial=first)
        record_expert_demos(cfg, f"local/{name}", work / name, episodes=n)
        parts.append(DatasetRef(f"local/{name}", work / name))
    t0 = time.perf_counter()
    merged = merge(parts, DatasetRef("local/merged", work / "merged"))
    merge_s = time.perf_counter() - t0
    frames = merged.load().num_frames

    rates: dict[str, list[float]] = {"lerobot-train": [], "rtot-train": []}
    for r in range(args.repeats):
        for tool in rates:
            rates[tool].append(samples_per_s(tool, merged, work / f"{tool}_{r}", args.preset, args.steps, args.batch))
            logger.info("%s run %d: %.1f samples/s", tool, r, rates[tool][-1])
    plain, ours = (float(np.median(rates[t])) for t in ("lerobot-train", "rtot-train"))
    rows = [("merge 60 + 40 episodes, s", f"{merge_s:.1f}", f"{frames} frames"),
            ("samples/s: rtot-train | lerobot-train", f"{ours:.1f} | {plain:.1f}", f"ratio {ours / plain:.3f} >= 0.95")]
    logger.info("\n%s, batch %d, %d steps, %d px, median of %d runs each\n%s", args.preset.name, args.batch,
                args.steps, args.image_size, args.repeats,
                "\n".join(f"{name:<40} {value:>16}   {ref}" for name, value, ref in rows))


if __name__ == "__main__":
    main()
