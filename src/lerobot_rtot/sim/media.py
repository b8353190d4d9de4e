"""Camera frames to pictures people look at: a PNG strip (one row per camera) and an mp4."""

from __future__ import annotations

from pathlib import Path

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
    """All cameras side by side, one video frame per control tick."""
    if not frames:
        raise ValueError("no frames to encode; render cameras while running the episode")
    tiles = [np.concatenate(list(f.values()), axis=1) for f in frames]
    h, w = tiles[0].shape[:2]
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    try:
        for t in tiles:
            writer.write(cv2.cvtColor(t, cv2.COLOR_RGB2BGR))
    finally:
        writer.release()
    return path
