"""Algorithm 1's embedding pass, frames/s: a camera-less dataset read from memory (`FrameTable`) against
`LeRobotDataset`'s own items, under the same state-lane policy, with the embeddings compared.

Records pen-in-box expert demos in the state lane (`tcp` state + environment state, no cameras), trains a
state policy for a few steps (its skill does not matter, only the cost of its encoder), then embeds every
frame both ways, one after the other in this process (torch's default pool of two threads, nothing beside it).
The experiment's `ood` stage embeds every training set and every rollout this way; trousers' took 30 min.

    MUJOCO_GL=egl python benchmarks/embed_throughput.py [--episodes 30]
"""

import argparse
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.policy.embeddings import PolicyEmbedder, embed_dataset_under
from lerobot_rtot.recording.demos import record_expert_demos
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.training.presets import train_policy

logger = logging.getLogger("embed_throughput")


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rtot_embed_bench_"))
    demos = DatasetRef("local/bench_embed", work / "demos")
    record_expert_demos(RtotSimConfig(id="bench", task="pen_in_box", camera_names=[], state="tcp", env_state=True),
                        demos.repo_id, demos.path, args.episodes)
    policy = train_policy(demos, work / "train", "state", "--steps=10", "--save_freq=10")
    embedder = PolicyEmbedder.load(policy)
    rates, out = {}, {}
    for from_memory in (True, False):
        t0 = time.perf_counter()
        (x,), _ = embed_dataset_under([embedder], demos.repo_id, demos.path, from_memory=from_memory)
        rates[from_memory], out[from_memory] = len(x) / (time.perf_counter() - t0), x
    same = np.allclose(out[True], out[False], atol=1e-5)
    logger.info("\nframes/s, %d pen-in-box expert episodes (%d frames), state policy, one job at a time\n"
                "embedding from memory | LeRobotDataset items   %6.0f | %6.0f   ratio %.1f   same embeddings: %s",
                args.episodes, len(out[True]), rates[True], rates[False], rates[True] / rates[False], same)


if __name__ == "__main__":
    main()
