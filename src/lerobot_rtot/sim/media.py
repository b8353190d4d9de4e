"""Camera frames to pictures people look at: a PNG strip (one row per camera) and an mp4."""

from __future__ import annotations

from pathlib import Path

import av
import cv2
import numpy as np


def save_strip(path: Path, frames: list[dict[str, np.ndarray]], columns: int = 8) -> Path:
    """Evenly spaced frames of an episode; one row per camera, time running left to right."""
    if not frames:
        raise ValueError("no frames to draw; render cameras while running the episode")
    picks = np.linspace(0, len(frames) - 1, min(columns, len(frames))).round().astype(int)
    rows = [np.concatenate([frames[i][cam] for i in picks], axis=1) for cam in frames[0]]
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))
    return path


def save_video(path: Path, frames: list[dict[str, np.ndarray]], fps: int) -> Path:
    """All cameras side by side, one video frame per control tick; H.264 in yuv420p, as LeRobot writes it for
    browsers (OpenCV's mp4v plays in none)."""
    if not frames:
        raise ValueError("no frames to encode; render cameras while running the episode")
    tiles = [np.concatenate(list(f.values()), axis=1) for f in frames]
    h, w = tiles[0].shape[:2]
    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = w - w % 2, h - h % 2, "yuv420p"  # 4:2:0 needs even sizes
        for t in tiles:
            out.mux(stream.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(t[: h - h % 2, : w - w % 2]),
                                                            format="rgb24")))
        out.mux(stream.encode())
    return path
