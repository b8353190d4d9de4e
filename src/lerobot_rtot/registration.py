"""Registers this package's robot, teleoperator and env types with LeRobot, and its gymnasium ids."""

from . import robots, teleoperators  # noqa: F401
from .envs import configs, register_envs  # noqa: F401

register_envs()
