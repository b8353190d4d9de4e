"""Algorithm 1's embedding pass, frames/s, against the straightforward way in the same run: LeRobot's own items
with the policy's observation history, each window through the policy's conditioning. The product's pass
(`embed_dataset_under`) encodes each frame once, as a history of one step, and puts every frame's embedding
together from its history's steps; a camera-less dataset is also read from memory (`FrameTable`). The
embeddings are compared frame for frame.

Records pen-in-box expert demos in the lane asked for (the training benchmark's lanes: `state`, `tcp` state +
environment state, no cameras; `visuomotor`, the wrist camera at 64 px), trains its preset for a few steps (its
skill does not matter, only the cost of its encoder), then embeds every frame each way, one after the other in
this process (one torch thread: the experiment's stages run one thread each, two side by side).

    MUJOCO_GL=egl python benchmarks/embed_throughput.py [--lane visuomotor] [--episodes 10]
"""

import argparse
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.policy.embeddings import PolicyEmbedder, embed_dataset_under
from lerobot_rtot.training.presets import train_policy
from train_throughput import LANES, lane_demos

logger = logging.getLogger("embed_throughput")


def history_windows(embedder: PolicyEmbedder, ref: DatasetRef, batch_size: int = 64) -> np.ndarray:
    """The reference: LeRobot's items with the policy's history (each image decoded and encoded once per step of
    every window it is in)."""
    loader = torch.utils.data.DataLoader(embedder.dataset(ref.repo_id, ref.path), batch_size=batch_size)
    keys = embedder.config.input_features
    return np.concatenate([embedder.embed(embedder.pre({k: b[k] for k in keys})).numpy() for b in loader])


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lane", choices=sorted(LANES), default="state")
    ap.add_argument("--episodes", type=int, default=10)
    args = ap.parse_args()
    torch.set_num_threads(1)
    work = Path(tempfile.mkdtemp(prefix="rtot_embed_bench_"))
    repo_id, root, preset, _, _ = lane_demos(args.lane, work, args.episodes)
    demos = DatasetRef(repo_id, root)
    embedder = PolicyEmbedder.load(train_policy(demos, work / "train", preset, "--steps=2", "--save_freq=2",
                                                threads=1))
    ways = {"per step (the product)": lambda: embed_dataset_under([embedder], demos.repo_id, demos.path)[0][0],
            "history windows, LeRobot items (reference)": lambda: history_windows(embedder, demos)}
    if args.lane == "state":
        ways["per step, LeRobot items"] = lambda: embed_dataset_under([embedder], demos.repo_id, demos.path,
                                                                      from_memory=False)[0][0]
    rates, out = {}, {}
    for name, way in ways.items():
        t0 = time.perf_counter()
        out[name] = way()
        rates[name] = len(out[name]) / (time.perf_counter() - t0)
    ref = "history windows, LeRobot items (reference)"
    logger.info("\nframes/s, %s lane, %d pen-in-box expert episodes (%d frames), one torch thread, one way at a time",
                args.lane, args.episodes, len(out[ref]))
    for name, rate in rates.items():
        logger.info("  %-44s %7.0f   × %.1f of the reference   max |Δ| %.1e", name, rate, rate / rates[ref],
                    np.abs(out[name] - out[ref]).max())


if __name__ == "__main__":
    main()
