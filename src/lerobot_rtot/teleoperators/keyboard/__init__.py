from ...lazy import exports
from .config_keyboard import KeyboardTwistConfig

# the device: imported when first used
__getattr__ = exports(__name__, {"KEYMAP": ".keyboard", "KeyboardTwist": ".keyboard"})
__all__ = ["KEYMAP", "KeyboardTwist", "KeyboardTwistConfig"]
