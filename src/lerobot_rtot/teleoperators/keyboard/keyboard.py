from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from lerobot.teleoperators.utils import TeleopEvents

from ..twist_teleop import TwistTeleoperator
from .config_keyboard import KeyboardTwistConfig

# key -> (index into the 6-D twist, sign)
KEYMAP: dict[str, tuple[int, float]] = {
    "w": (0, 1.0), "s": (0, -1.0), "a": (1, 1.0), "d": (1, -1.0), "r": (2, 1.0), "f": (2, -1.0),
    "i": (3, 1.0), "k": (3, -1.0), "j": (4, 1.0), "l": (4, -1.0), "u": (5, 1.0), "o": (5, -1.0),
}
HELP = ("hold space: take over · w/s a/d r/f: move x/y/z · i/k j/l u/o: turn about x/y/z · g: gripper · "
        "→ next · Esc stop")


class KeyboardTwist(TwistTeleoperator):
    config_class = KeyboardTwistConfig
    name = "rtot_keyboard"

    def __init__(self, config: KeyboardTwistConfig, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(config)
        self.config, self.clock = config, clock
        self._seen: dict[str, float] = {}
        self._gripper = 0.0
        self._listener = None
        self._connected = False
        # LeRobot's session keys, as `init_keyboard_listener` would set them (→ next, ← redo, Esc stop)
        self.session_events = {"exit_early": False, "rerecord_episode": False, "stop_recording": False}

    def on_key(self, name: str) -> None:
        """A key event (press or auto-repeat) from the listener."""
        if name in ("right", "esc", "left"):
            self.session_events["exit_early"] = True
            self.session_events["stop_recording"] |= name == "esc"
            self.session_events["rerecord_episode"] |= name == "left"
        if name == self.config.gripper_key and not self._held(name):
            self._gripper = 1.0 - self._gripper
        self._seen[name] = self.clock()

    def _held(self, name: str) -> bool:
        return self.clock() - self._seen.get(name, -np.inf) <= self.config.repeat_timeout_s

    @property
    def is_connected(self) -> bool:
        return self._connected

    def connect(self, calibrate: bool = True) -> None:
        from lerobot.utils.keyboard_input import create_key_listener

        self._listener = create_key_listener(self.on_key, controls_help=HELP)
        if self._listener is None:
            raise RuntimeError("no keyboard to listen to (not a terminal, no X display); run in a terminal, or use "
                               "--teleop.type=rtot_network or rtot_gamepad")
        self._connected = True

    def get_action(self) -> dict[str, Any]:
        twist = np.zeros(6)
        for key, (axis, sign) in KEYMAP.items():
            if self._held(key):
                twist[axis] += sign * (self.config.speed if axis < 3 else self.config.turn_speed)
        return self.twist_action(twist[:3], twist[3:], self._gripper)

    def get_teleop_events(self) -> dict[TeleopEvents, bool]:
        return {TeleopEvents.IS_INTERVENTION: self._held(self.config.trigger_key)}

    def disconnect(self) -> None:
        if self._listener is not None:
            self._listener.stop()
            self._listener = None
        self._connected = False
