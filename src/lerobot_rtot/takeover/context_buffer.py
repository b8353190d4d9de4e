"""The pre-takeover context: the last `context_s` seconds of frames the policy drove, held by the writer process.

Each policy frame goes to the writer in the tick it happens (one one-frame queue put); the writer keeps the last
`capacity` of them in a ring, and a press makes them the new episode's first frames with a marker, so the tick
that takes over sends no frames. The capacity is `context_s` seconds, at most `max_memory_mb` of frames; all
frames of one recording have the same features, so both bounds are one count, the same in either process.
(LeRobot's `RolloutRingBuffer` bounds both as well, but its byte count drifts once `deque(maxlen=...)` starts
evicting, and after long enough every append empties it.)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator
from typing import Any

from ..lerobot_internals import frame_bytes


def check_context_s(context_s: float) -> None:
    if context_s < 0:
        raise ValueError(f"context_s={context_s} must be >= 0 (seconds of pre-takeover frames to keep)")


def context_capacity(context_s: float, fps: float, frame: dict[str, Any], max_memory_mb: int = 1024) -> int:
    """How many frames like `frame` the context holds."""
    check_context_s(context_s)
    return min(int(context_s * fps), max_memory_mb * 2**20 // frame_bytes(frame))


class ContextRing:
    """The last `capacity` frames the policy drove, oldest first (0: none held): the next takeover's context."""

    def __init__(self, capacity: int = 0) -> None:
        self._frames: deque[dict[str, Any]] = deque(maxlen=capacity)

    def resize(self, capacity: int) -> None:
        self._frames = deque(self._frames, maxlen=capacity)

    def append(self, frame: dict[str, Any]) -> None:
        self._frames.append(frame)

    def forget(self) -> None:
        self._frames.clear()

    def drain(self) -> Iterator[dict[str, Any]]:
        """Every held frame, oldest first, each let go of as it is taken."""
        while self._frames:
            yield self._frames.popleft()
