"""Training throughput: `rtot-train` against the bare forward + backward + AdamW step of the same policy on
the same batches, and plain `lerobot-train` on the same dataset, per lane.

Records pen-in-box expert demos for each lane (state: `tcp` state + environment state, no cameras; visuomotor:
the EE camera at 64 px), then for each lane: `rtot-train` and `lerobot-train` with the lane's preset (LeRobot's
own per-step timing, update + data loading, from its last logging window), and the bare step in this process
after they finish (the policy built from the trained checkpoint's config, a batch of the dataset preprocessed
once, `update_policy`'s work: forward, backward, clip, AdamW). One heavy job at a time, torch's default pool of
two threads in each. Budget: rtot-train >= 0.8x the bare step's samples/s.

    MUJOCO_GL=egl python benchmarks/train_throughput.py [--lanes state visuomotor] [--steps 300]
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

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.datasets import LeRobotDataset
from lerobot.datasets.factory import resolve_delta_timestamps
from lerobot.policies import make_pre_post_processors
from lerobot.policies.factory import make_policy

from lerobot_rtot.recording.demos import record_expert_demos
from lerobot_rtot.robots.rtot_sim import RtotSimConfig

logger = logging.getLogger("train_throughput")
ROOT = Path(__file__).parents[1]
TIMING = re.compile(r"updt_s:([\d.]+) data_s:([\d.]+)")
LANES = {  # robot, preset, extra training flags
    "state": (dict(camera_names=[], state="tcp", env_state=True), "state", ()),
    "visuomotor": (dict(camera_names=["ee_cam"], image_size=64), "cpu", ("--num_workers=0",)),
}


def lane_demos(lane: str, work: Path, episodes: int) -> tuple[str, Path, Path, int, tuple]:
    """The lane's expert demos recorded under `work`: their repo id and folder, the lane's preset, its batch size
    and extra training flags."""
    robot, preset_name, extra = LANES[lane]
    preset = ROOT / "configs" / "train" / f"{preset_name}.yaml"
    repo_id, root = f"local/bench_{lane}", work / lane
    record_expert_demos(RtotSimConfig(id=lane, task="pen_in_box", **robot), repo_id, root, episodes)
    batch = int(re.search(r"^batch_size: (\d+)", preset.read_text(), re.M).group(1))
    return repo_id, root, preset, batch, extra


def lane_args(doc: str, steps: int, episodes: int) -> argparse.Namespace:
    """The training benchmarks' flags (`--lanes`, `--steps`, `--episodes`), with each benchmark's defaults."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("--lanes", nargs="+", default=list(LANES), choices=list(LANES))
    ap.add_argument("--steps", type=int, default=steps)
    ap.add_argument("--episodes", type=int, default=episodes)
    return ap.parse_args()


def train_rate(tool: str, repo_id: str, root: Path, out: Path, preset: Path, steps: int, batch: int,
               extra) -> float:
    cmd = [str(Path(sys.executable).parent / tool), f"--config_path={preset}", f"--dataset.repo_id={repo_id}",
           f"--dataset.root={root}", f"--output_dir={out}", f"--steps={steps}", f"--log_freq={steps // 3}",
           f"--save_freq={steps}", *extra]
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if p.returncode:
        raise RuntimeError(f"{tool} failed:\n{p.stderr[-3000:]}")
    update, data = (float(v) for v in TIMING.findall(p.stdout + p.stderr)[-1])
    return batch / (update + data)


def bare_rate(ckpt: Path, repo_id: str, root: Path, batch_size: int, steps: int = 30) -> float:
    """The policy's own step on one preprocessed batch of the dataset, nothing else."""
    cfg = PreTrainedConfig.from_pretrained(ckpt)
    meta = LeRobotDataset(repo_id, root=root).meta
    policy = make_policy(cfg, ds_meta=meta)
    policy.train()
    pre, _ = make_pre_post_processors(cfg, dataset_stats=meta.stats)
    ds = LeRobotDataset(repo_id, root=root, delta_timestamps=resolve_delta_timestamps(cfg, meta))
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=batch_size, shuffle=True)))
    for key in meta.camera_keys:
        batch[key] = batch[key].float() / 255.0
    batch = pre(batch)
    optimizer = cfg.get_optimizer_preset().build(policy.parameters())
    times = []
    for i in range(steps + 5):
        t0 = time.perf_counter()
        loss, _ = policy.forward(batch)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(policy.parameters(), 10.0)
        optimizer.step()
        optimizer.zero_grad()
        if i >= 5:
            times.append(time.perf_counter() - t0)
    return batch_size / float(np.median(times))


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    args = lane_args(__doc__, steps=300, episodes=60)
    work = Path(tempfile.mkdtemp(prefix="rtot_train_bench_"))
    rows = []
    for lane in args.lanes:
        repo_id, root, preset, batch, extra = lane_demos(lane, work, args.episodes)
        rates = {tool: train_rate(tool, repo_id, root, work / f"{lane}_{tool}", preset, args.steps, batch, extra)
                 for tool in ("rtot-train", "lerobot-train")}
        ckpt = work / f"{lane}_rtot-train" / "checkpoints" / "last" / "pretrained_model"
        bare = bare_rate(ckpt, repo_id, root, batch)
        ours, plain = rates["rtot-train"], rates["lerobot-train"]
        rows += [(f"{lane} ({preset.name}, batch {batch}): rtot-train | bare step", f"{ours:.0f} | {bare:.0f}",
                  f"ratio {ours / bare:.2f} >= 0.8"),
                 (f"{lane}: rtot-train | lerobot-train", f"{ours:.0f} | {plain:.0f}", f"ratio {ours / plain:.2f}")]
    logger.info("\nsamples/s, pen-in-box, %d expert episodes, %d training steps per run, one job at a time\n%s",
                args.episodes, args.steps, "\n".join(f"{n:<62} {v:>12}   {r}" for n, v, r in rows))


if __name__ == "__main__":
    main()
