"""What a crash-safe save costs, and whether it grows with the dataset: our writer's save (save, finalize,
commit, resume) against LeRobot's own, at the first and the last episodes of a long recording.

Both write the same episodes (30 frames, one 96 px camera, streaming encoding, as `rtot-record --takeover`
does) into a new dataset; ours is timed from queueing the save to its acknowledgement, LeRobot's is
`save_episode` alone, in this process, without a commit. Printed per tenth of the episodes: each one's mean
save beside LeRobot's, and each one's growth over the first tenth (1.0: a save costs the same at episode 500
as at episode 1). Run with nothing else on the machine: the writer process is niced and pinned to the cores
the loop leaves (one of two).

    python benchmarks/writer_commit.py --episodes 500
"""

from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset

from lerobot_rtot.takeover.writer import DatasetWriter
from lerobot_rtot.threads import forbid_realtime

FEATURES = {"observation.state": {"dtype": "float32", "shape": (6,), "names": [f"s{i}.pos" for i in range(6)]},
            "action": {"dtype": "float32", "shape": (7,), "names": [f"a{i}.vel" for i in range(7)]},
            "observation.images.cam": {"dtype": "video", "shape": (96, 96, 3),
                                       "names": ["height", "width", "channels"]}}
FRAMES = 30


def frames(rng: np.random.Generator) -> list[dict]:
    return [{"observation.state": rng.random(6, np.float32), "action": rng.random(7, np.float32), "task": "t",
             "observation.images.cam": rng.integers(0, 255, (96, 96, 3), np.uint8)} for _ in range(FRAMES)]


def ours(root: Path, episodes: int) -> list[float]:
    writer = DatasetWriter(dict(repo_id="local/ours", fps=10, features=FEATURES, root=root, robot_type="mock",
                                use_videos=True, streaming_encoding=True))
    rng, out = np.random.default_rng(0), []
    for e in range(episodes):
        for frame in frames(rng):
            writer.add_frame(frame)
        start = time.perf_counter()
        writer.save_episode(episode_index=e)
        while len(writer.on_disk) <= e:
            writer.poll()
            time.sleep(0.002)
        out.append(time.perf_counter() - start)
    writer.close()
    return out


def lerobots(root: Path, episodes: int) -> list[float]:
    ds = LeRobotDataset.create("local/plain", fps=10, features=FEATURES, root=root, robot_type="mock",
                               use_videos=True, streaming_encoding=True)
    rng, out = np.random.default_rng(0), []
    for _ in range(episodes):
        for f in frames(rng):
            ds.add_frame(f)
        start = time.perf_counter()
        ds.save_episode()
        out.append(time.perf_counter() - start)
    ds.finalize()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=40)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    forbid_realtime()  # LeRobot's in-process encoder must not turn this process real-time (threads.py)
    with tempfile.TemporaryDirectory() as tmp:
        a, b = ours(Path(tmp) / "ours", args.episodes), lerobots(Path(tmp) / "plain", args.episodes)
    tenths = [slice(k * args.episodes // 10, (k + 1) * args.episodes // 10) for k in range(10)]
    first_a, first_b = np.mean(a[tenths[0]]), np.mean(b[tenths[0]])
    print("episodes     ours (queue to acknowledgement)  LeRobot save_episode  ours / LeRobot  growth: ours, LeRobot")
    for t in tenths:
        ma, mb = np.mean(a[t]), np.mean(b[t])
        print(f"{t.start:4d}-{t.stop - 1:<4d}  {ma:8.3f} s{'':22s}{mb:8.3f} s{'':10s}{ma / mb:6.2f}x"
              f"{'':8s}{ma / first_a:.2f}, {mb / first_b:.2f}")
    print(f"median save: ours {np.median(a):.3f} s, LeRobot {np.median(b):.3f} s: {np.median(a) / np.median(b):.2f}x")


if __name__ == "__main__":
    main()
