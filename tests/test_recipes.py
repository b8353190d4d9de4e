"""CONTRIBUTING.md's recipes, each done once: a fourth task is one folder and every part of the package takes it."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import lerobot_rtot

RECIPES = Path(__file__).parent / "recipes"
PACKAGE = Path(lerobot_rtot.__file__).parent

# run in a fresh interpreter on a copy of the package with the task's folder added under sim/tasks/, as a
# contributor adds it: nothing else changes
NEW_TASK = """
import json, sys
import gymnasium as gym
from lerobot.datasets import LeRobotDataset
from lerobot_rtot.envs import gym_id, register_envs
from lerobot_rtot.recording.demos import record_expert_demos
from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.sim.catalog import TASK_FACTS

register_envs()
env = gym.make(gym_id("reach_mark"), cameras=(), env_state=True)
obs, _ = env.reset(seed=0)
robot = RtotSimConfig(id="recipe", task="reach_mark", camera_names=[], env_state=True)
episodes = record_expert_demos(robot, "local/reach_mark", sys.argv[1], 2, use_videos=False)
ds = LeRobotDataset("local/reach_mark", root=sys.argv[1])
print(json.dumps({"tasks": sorted(TASK_FACTS), "env_state": list(obs["environment_state"].shape),
                  "success": [e.success for e in episodes], "frames": [e.frames for e in episodes],
                  "dataset_frames": ds.num_frames, "instruction": ds[0]["task"]}))
"""


def test_a_fourth_task_is_one_folder(tmp_path):
    copy = tmp_path / "src" / "lerobot_rtot"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(RECIPES / "reach_mark", copy / "sim" / "tasks" / "reach_mark")
    env = {**os.environ, "PYTHONPATH": str(copy.parent)}
    out = subprocess.run([sys.executable, "-c", NEW_TASK, str(tmp_path / "ds")], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["tasks"] == ["pen_in_box", "reach_mark", "rice_scoop", "trousers_fold"]
    assert got["env_state"] == [2]
    assert got["success"] == [True, True] and all(n > 1 for n in got["frames"])
    assert got["dataset_frames"] == sum(got["frames"])
    assert got["instruction"] == "Move the gripper over the red mark."
