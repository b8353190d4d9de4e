"""Training on takeover data through LeRobot's own `lerobot-train` loop."""

from .takeover_data import CONTEXT_MODES, STATS_SOURCES, TakeoverTrainingData

__all__ = ["CONTEXT_MODES", "STATS_SOURCES", "TakeoverTrainingData"]
