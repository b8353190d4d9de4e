"""The pre-takeover ring buffer: the last `context_s` seconds of frames the policy drove.

LeRobot's `RolloutRingBuffer` bounds frames by count through `deque(maxlen=...)`, which drops the oldest
frame without updating its byte count; after long enough the count exceeds the memory cap and every append
empties the buffer. This subclass evicts by count itself, so both bounds hold for any rollout length.
"""

from __future__ import annotations

from lerobot.rollout.ring_buffer import RolloutRingBuffer, _estimate_frame_bytes


class ContextBuffer(RolloutRingBuffer):
    def __init__(self, context_s: float, fps: float, max_memory_mb: int = 1024) -> None:
        if context_s < 0:
            raise ValueError(f"context_s={context_s} must be >= 0 (seconds of pre-takeover frames to keep)")
        super().__init__(max_seconds=context_s, max_memory_mb=max_memory_mb, fps=fps)

    @property
    def capacity(self) -> int:
        return self._max_frames

    def append(self, frame: dict) -> None:
        if self._max_frames == 0:
            return
        if len(self._buffer) == self._max_frames:
            self._current_bytes -= _estimate_frame_bytes(self._buffer.popleft())
        super().append(frame)
