"""The operator's trigger: `hold` (engaged while pressed, like Quest2ROS' side trigger) or `toggle`."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from ..choices import check_choice


class Edge(StrEnum):
    PRESS = "press"
    RELEASE = "release"


TRIGGER_MODES = ("hold", "toggle")


@dataclass
class Trigger:
    mode: str = "hold"
    engaged: bool = False
    _raw: bool = False

    def __post_init__(self) -> None:
        check_choice("trigger mode", self.mode, TRIGGER_MODES)

    def update(self, pressed: bool) -> Edge | None:
        """Feed this tick's raw button state; returns the engagement edge it causes, if any."""
        rising = pressed and not self._raw
        self._raw = pressed
        engaged = pressed if self.mode == "hold" else (self.engaged != rising)
        edge = None if engaged == self.engaged else (Edge.PRESS if engaged else Edge.RELEASE)
        self.engaged = engaged
        return edge

    def force_release(self) -> Edge | None:
        """Disengage (teleop lost, shutdown): the operator can no longer be in control."""
        self._raw = False
        if self.engaged:
            self.engaged = False
            return Edge.RELEASE
        return None
