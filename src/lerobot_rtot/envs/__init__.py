"""Gymnasium environments and the LeRobot `EnvConfig` for the simulated tasks."""

from .registration import GYM_IDS, gym_id, register_envs

__all__ = ["GYM_IDS", "gym_id", "register_envs"]
