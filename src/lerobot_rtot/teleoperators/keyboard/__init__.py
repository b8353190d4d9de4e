from .config_keyboard import KeyboardTwistConfig
from .keyboard import KEYMAP, KeyboardTwist

__all__ = ["KEYMAP", "KeyboardTwist", "KeyboardTwistConfig"]
