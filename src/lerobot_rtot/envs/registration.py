"""Gymnasium ids for the three tasks (loaded by gymnasium's plugin entry point; imports nothing heavy)."""

from __future__ import annotations

import gymnasium as gym

from ..sim.catalog import TASK_FACTS, task_facts

NAMESPACE = "lerobot_rtot"


def gym_id(task: str) -> str:
    return f"{NAMESPACE}/{task_facts(task).gym_id}"


def register_envs() -> None:
    for task in TASK_FACTS:
        if gym_id(task) not in gym.registry:
            gym.register(gym_id(task), entry_point="lerobot_rtot.envs.gym_env:RtotSimEnv", kwargs={"task": task})
