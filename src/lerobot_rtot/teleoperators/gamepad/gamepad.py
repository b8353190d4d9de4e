from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from lerobot.teleoperators.utils import TeleopEvents

from ..twist_teleop import TwistTeleoperator
from .config_gamepad import GamepadTwistConfig


class GamepadBackend(Protocol):
    def read(self) -> tuple[list[float], list[bool]]:
        """Current axes (-1..1) and buttons."""

    def close(self) -> None: ...


class PygameBackend:
    """Reads a joystick through pygame (SDL), which needs no X display for joysticks."""

    def __init__(self, index: int) -> None:
        try:
            import pygame
        except ImportError as e:
            raise ImportError("the gamepad teleoperator reads pads through pygame: pip install pygame") from e
        pygame.joystick.init()
        pygame.display.init()
        if pygame.joystick.get_count() <= index:
            raise ConnectionError(f"no gamepad at index {index} ({pygame.joystick.get_count()} found); plug one "
                                  "in or pass --teleop.index")
        self.pygame, self.pad = pygame, pygame.joystick.Joystick(index)

    def read(self) -> tuple[list[float], list[bool]]:
        self.pygame.event.pump()
        if not self.pad.get_init():
            raise ConnectionError("gamepad disconnected")
        return ([self.pad.get_axis(i) for i in range(self.pad.get_numaxes())],
                [bool(self.pad.get_button(i)) for i in range(self.pad.get_numbuttons())])

    def close(self) -> None:
        self.pygame.joystick.quit()


class GamepadTwist(TwistTeleoperator):
    config_class = GamepadTwistConfig
    name = "rtot_gamepad"

    def __init__(self, config: GamepadTwistConfig, backend: GamepadBackend | None = None) -> None:
        super().__init__(config)
        self.config, self.backend = config, backend
        self._gripper, self._gripper_was_down = 0.0, False
        self._buttons: list[bool] = []

    @property
    def is_connected(self) -> bool:
        return self.backend is not None

    def connect(self, calibrate: bool = True) -> None:
        if self.backend is None:
            self.backend = PygameBackend(self.config.index)

    def _stick(self, axes: list[float], k: int) -> float:
        value = axes[self.config.axes[k]] * (-1.0 if self.config.invert[k] else 1.0)
        dz = self.config.deadzone
        return 0.0 if abs(value) < dz else np.sign(value) * (abs(value) - dz) / (1.0 - dz)  # rescaled past the deadzone

    def get_action(self) -> dict[str, Any]:
        axes, self._buttons = self.backend.read()
        c = self.config
        down = self._button(c.gripper_button)
        if down and not self._gripper_was_down:
            self._gripper = 1.0 - self._gripper
        self._gripper_was_down = down
        v = np.array([self._stick(axes, 0), self._stick(axes, 1), self._stick(axes, 2)]) * c.v_max
        w = np.array([0.0, 0.0, self._stick(axes, 3) * c.w_max])
        return self.twist_action(v, w, self._gripper)

    def _button(self, i: int) -> bool:
        return i < len(self._buttons) and self._buttons[i]

    def get_teleop_events(self) -> dict[TeleopEvents, bool]:
        """The deadman state read by the latest `get_action` (the loop reads both each tick)."""
        return {TeleopEvents.IS_INTERVENTION: self._button(self.config.trigger_button)}

    def disconnect(self) -> None:
        if self.backend is not None:
            self.backend.close()
            self.backend = None
