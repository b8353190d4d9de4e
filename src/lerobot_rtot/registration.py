"""Registers this package's robot, teleoperator and env types with LeRobot's config registries."""

from . import robots, teleoperators  # noqa: F401
from .envs import configs  # noqa: F401
