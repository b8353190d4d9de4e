"""How long a recorder waits for its dataset writer to be ready: the first writer of a process (which starts the
fork server and its imports), the writers after it (forked from the server), beside the reference, a spawned
interpreter importing what the server imports (what every writer cost before the server).

Each writer is timed from its construction to "ready" (its dataset created), then closed with no episode. Run
with nothing else on the machine; the spawned reference runs in the same run, so the ratio holds on a busy one.

    python benchmarks/writer_start.py --writers 5
"""

from __future__ import annotations

import argparse
import importlib
import logging
import multiprocessing as mp
import statistics
import tempfile
import time
from pathlib import Path

from lerobot_rtot.takeover.writer import PRELOAD, DatasetWriter

FEATURES = {"observation.state": {"dtype": "float32", "shape": (6,), "names": [f"s{i}.pos" for i in range(6)]},
            "action": {"dtype": "float32", "shape": (7,), "names": [f"a{i}.vel" for i in range(7)]}}


def _import_preload(done: mp.Queue) -> None:
    for name in PRELOAD:
        importlib.import_module(name)
    done.put(True)


def spawned_import_s() -> float:
    """A spawned interpreter, from its start to having imported the server's modules."""
    ctx = mp.get_context("spawn")
    done = ctx.Queue()
    start = time.perf_counter()
    proc = ctx.Process(target=_import_preload, args=(done,))
    proc.start()
    done.get()
    elapsed = time.perf_counter() - start
    proc.join()
    return elapsed


def writer_ready_s(root: Path) -> float:
    start = time.perf_counter()
    writer = DatasetWriter(dict(repo_id="local/start", fps=10, features=FEATURES, root=root, robot_type="mock",
                                use_videos=False))
    elapsed = time.perf_counter() - start
    writer.close()
    return elapsed


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)  # LeRobot configures it on import
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--writers", type=int, default=5, help="writers started one after another (≥ 2)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ready = [writer_ready_s(Path(tmp) / f"ds{i}") for i in range(max(2, args.writers))]
    reference = statistics.median(spawned_import_s() for _ in range(3))
    later = statistics.median(ready[1:])
    logging.info("first writer ready in %.2f s (starts the fork server)", ready[0])
    logging.info("writers after it: %.2f s (median of %d)", later, len(ready) - 1)
    logging.info("reference, a spawned interpreter importing the server's modules: %.2f s (median of 3)", reference)
    logging.info("a later writer waits %.1f%% of the reference", 100 * later / reference)


if __name__ == "__main__":
    main()
