"""Training on takeover data through LeRobot's own `lerobot-train` loop."""

from .takeover_data import TakeoverTrainingData

__all__ = ["TakeoverTrainingData"]
