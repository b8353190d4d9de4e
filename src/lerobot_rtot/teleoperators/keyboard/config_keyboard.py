from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("rtot_keyboard")
@dataclass
class KeyboardTwistConfig(TeleoperatorConfig):
    """Velocity keys and a trigger key; works in a plain terminal (no X) through LeRobot's key listener.

    Terminals report key presses, not releases: a key counts as held while its auto-repeat keeps arriving,
    i.e. for `repeat_timeout_s` after its last event (longer than the usual 0.5 s repeat delay).
    """

    trigger_key: str = "space"  # hold to take over
    gripper_key: str = "g"  # toggles open / closed
    speed: float = 0.1  # m/s per held key
    turn_speed: float = 0.5  # rad/s per held key
    repeat_timeout_s: float = 0.6  # a key counts as held this long after its last repeat
