"""Gymnasium ids for the three tasks (loaded by gymnasium's plugin entry point; imports nothing heavy)."""

from __future__ import annotations

import gymnasium as gym

NAMESPACE = "lerobot_rtot"
GYM_IDS = {"pen_in_box": "PenInBox-v0", "trousers_fold": "TrousersFold-v0", "rice_scoop": "RiceScoop-v0"}


def gym_id(task: str) -> str:
    return f"{NAMESPACE}/{GYM_IDS[task]}"


def register_envs() -> None:
    for task, env_id in GYM_IDS.items():
        full = f"{NAMESPACE}/{env_id}"
        if full not in gym.registry:
            gym.register(full, entry_point="lerobot_rtot.envs.gym_env:RtotSimEnv", kwargs={"task": task})
