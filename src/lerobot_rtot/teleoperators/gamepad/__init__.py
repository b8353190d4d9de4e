from .config_gamepad import GamepadTwistConfig
from .gamepad import GamepadBackend, GamepadTwist

__all__ = ["GamepadBackend", "GamepadTwist", "GamepadTwistConfig"]
