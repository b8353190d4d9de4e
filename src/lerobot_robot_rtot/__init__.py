"""Discovery shim: LeRobot's CLIs import this distribution by name; it registers everything lerobot_rtot ships."""

import lerobot_rtot.registration  # noqa: F401
