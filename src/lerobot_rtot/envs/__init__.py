"""Gymnasium environments and the LeRobot `EnvConfig` for the simulated tasks."""

from .registration import gym_id, register_envs

__all__ = ["gym_id", "register_envs"]
