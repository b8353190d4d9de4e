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


_CAP_SYS_NICE = 23
_CAPABILITY_VERSION_3 = 0x20080522


def forbid_realtime() -> None:
    """Drop CAP_SYS_NICE from this thread and the threads it starts, so none of them can run real-time.

    Run as root, libsvtav1 (LeRobot's default video codec) makes its encoder threads SCHED_FIFO at priority
    99, and the thread that encodes (the caller of `save_episode` without streaming encoding) too, for good;
    every process it starts then inherits priority 99. Such threads ignore niceness: on the one core left to
    the dataset writer a busy encoder thread starved the writer's own Python thread to the kernel's 5 %
    real-time slack (minutes per episode, deaf to kill -9 for as long), and a real-time sim loop starves the
    renderer and torch threads beside it. Without the capability the encoder runs normal threads.
    Capabilities are per thread and inherited by the threads it starts: call this before starting them. A
    process without the capability (not root) is left as it is."""
    import ctypes

    class Header(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]

    class Data(ctypes.Structure):
        _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32),
                    ("inheritable", ctypes.c_uint32)]

    libc = ctypes.CDLL(None, use_errno=True)
    header, data = Header(_CAPABILITY_VERSION_3, 0), (Data * 2)()
    if libc.capget(ctypes.byref(header), data) != 0:
        return  # not Linux capabilities (or no permission to ask): nothing to drop
    bit = ~(1 << _CAP_SYS_NICE) & 0xFFFFFFFF
    data[0].effective &= bit
    data[0].permitted &= bit
    data[0].inheritable &= bit
    if libc.capset(ctypes.byref(header), data) != 0:
        raise OSError(ctypes.get_errno(), "could not drop CAP_SYS_NICE in the dataset writer")
