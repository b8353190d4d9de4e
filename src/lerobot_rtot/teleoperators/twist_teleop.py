"""Shared base of the velocity teleoperators: a 6-D twist + gripper in the sim robot's action names, a
trigger, and no calibration or feedback."""

from __future__ import annotations

from typing import Any

import numpy as np
from lerobot.teleoperators.teleoperator import Teleoperator

from ..sim.features import ACTION_NAMES


class TwistTeleoperator(Teleoperator):
    @property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_NAMES, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """No feedback channel."""

    @staticmethod
    def twist_action(v: np.ndarray, w: np.ndarray, gripper: float) -> dict[str, float]:
        return dict(zip(ACTION_NAMES, map(float, (*v, *w, gripper)), strict=True))
