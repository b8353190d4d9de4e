from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("rtot_gamepad")
@dataclass
class GamepadTwistConfig(TeleoperatorConfig):
    """Analog sticks -> twist, a shoulder button as the deadman trigger (SDL/pygame button numbering;
    the defaults fit an Xbox-style pad)."""

    index: int = 0  # which joystick
    trigger_button: int = 4  # left shoulder: hold to take over
    gripper_button: int = 0  # A: toggles the gripper
    axes: tuple[int, int, int, int] = (1, 0, 4, 3)  # sticks -> vx, vy, vz, wz (left y, left x, right y, right x)
    invert: tuple[bool, bool, bool, bool] = (True, True, True, True)  # stick up / left is +x / +y / +z / +wz
    deadzone: float = 0.12  # stick deflection (0..1) read as zero
    v_max: float = 0.2  # m/s at full deflection
    w_max: float = 1.0  # rad/s at full deflection
