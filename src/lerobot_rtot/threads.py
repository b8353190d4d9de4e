"""How the CPU cores are split between the control loop and the dataset writer process.

While recording, the writer encodes video beside the loop. Thread pools that span every core (torch's
intra-op pool for inference, Mesa llvmpipe's for rendering) then stall whenever the writer takes a core from
them: on 2 cores this tripled the p99 policy tick. So the loop's pools take the first half of the cores (all
but one on 2-3 cores) and the writer, niced, is pinned to the rest: the loop's ticks stay as steady as
LeRobot's DAgger loop, which encodes in threads of its own process.
"""

from __future__ import annotations

import os


def _cores() -> list[int]:
    return sorted(os.sched_getaffinity(0))


def loop_threads() -> int:
    n = len(_cores())
    return max(1, min(n - 1, n // 2))


def writer_cores() -> set[int]:
    """The cores the writer runs on: those the loop's pools leave (all cores on a single-core machine)."""
    cores = _cores()
    return set(cores[loop_threads():]) or set(cores)


def limit_renderer_threads() -> None:
    """llvmpipe reads this when the first GL context is created; a GPU driver ignores it. A user's own
    LP_NUM_THREADS wins."""
    os.environ.setdefault("LP_NUM_THREADS", str(loop_threads()))
