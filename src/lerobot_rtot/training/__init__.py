"""Training on takeover data through LeRobot's own `lerobot-train` loop."""

from .takeover_data import CONTEXT_MODES, TakeoverTrainingData

__all__ = ["CONTEXT_MODES", "TakeoverTrainingData"]
