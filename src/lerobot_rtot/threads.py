"""How many threads the control loop's own work may use on a CPU.

While recording, a dataset writer process encodes video beside the loop. Thread pools that span every core
(torch's intra-op pool for inference, Mesa llvmpipe's for rendering) then stall whenever the writer takes a
core from them: on 2 cores this tripled the p99 policy tick. Leaving the writer one core keeps the loop's
ticks as steady as LeRobot's DAgger loop, which encodes in its own process.
"""

from __future__ import annotations

import os


def loop_threads() -> int:
    return max(1, (os.cpu_count() or 1) - 1)


def limit_renderer_threads() -> None:
    """llvmpipe reads this when the first GL context is created; a GPU driver ignores it. A user's own
    LP_NUM_THREADS wins."""
    os.environ.setdefault("LP_NUM_THREADS", str(loop_threads()))
