"""Where a second torch thread pays in training on this 2-core machine: `rtot-train` samples/s per lane at one
and at two threads (OMP_NUM_THREADS), alone and beside one busy process (a Python loop on a core, as a
recorder, an evaluation or another training would be).

Two OpenMP threads spin-wait on each other; beside anything else on the second core the wait is the step. The
default `rtot-train` picks (one thread without cameras, torch's default with them) is judged by these rows.

    MUJOCO_GL=egl python benchmarks/train_threads.py [--lanes state visuomotor] [--steps 150]
"""

import logging
import os
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from train_throughput import lane_args, lane_demos, train_rate

logger = logging.getLogger("train_threads")


def rate(threads: int, busy: bool, *args) -> float:
    """`train_rate(*args)` at `threads` torch threads, beside a spinning process if `busy`."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    spinner = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
    try:
        return train_rate(*args)
    finally:
        if spinner is not None:
            spinner.kill()
            spinner.wait()


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    args = lane_args(__doc__, steps=150, episodes=20)
    work = Path(tempfile.mkdtemp(prefix="rtot_threads_bench_"))
    lines = []
    for lane in args.lanes:
        repo_id, root, preset, batch, extra = lane_demos(lane, work, args.episodes)
        rates = {(t, busy): rate(t, busy, "rtot-train", repo_id, root, work / f"{lane}_{t}_{busy}", preset,
                                 args.steps, batch, extra) for busy in (False, True) for t in (1, 2)}
        for busy in (False, True):
            one, two = rates[1, busy], rates[2, busy]
            lines.append(f"{lane:<11} {'beside a busy process' if busy else 'alone':<22} one thread {one:6.0f}   "
                         f"two {two:6.0f}   two / one {two / one:.2f}")
    logger.info("\nsamples/s, rtot-train, pen-in-box, %d expert episodes, %d steps per run, one run at a time\n%s",
                args.episodes, args.steps, "\n".join(lines))


if __name__ == "__main__":
    main()
