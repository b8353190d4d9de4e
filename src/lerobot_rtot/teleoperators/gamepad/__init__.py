from ...lazy import exports
from .config_gamepad import GamepadTwistConfig

# the device: imported when first used
__getattr__ = exports(__name__, {"GamepadBackend": ".gamepad", "GamepadTwist": ".gamepad"})
__all__ = ["GamepadBackend", "GamepadTwist", "GamepadTwistConfig"]
