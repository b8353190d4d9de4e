"""The stock LeRobot CLIs with this package's types: discovery, lerobot-record, lerobot-train, lerobot-eval."""

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from lerobot.datasets import LeRobotDataset

from lerobot_rtot.sim.features import ACTION_NAMES, STATE_NAMES

BIN = Path(sys.executable).parent
ENV = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}


def run(cmd: list[str], cwd: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    p = subprocess.run(cmd, cwd=cwd, env=ENV, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{' '.join(cmd)} failed:\n{p.stdout[-3000:]}\n{p.stderr[-3000:]}"
    return p


def test_lerobot_discovers_the_plugin_without_flags():
    """A fresh interpreter that never imports lerobot_rtot sees its types once LeRobot scans plugins."""
    code = ("from lerobot.utils.import_utils import register_third_party_plugins as r; r()\n"
            "from lerobot.robots.config import RobotConfig as R\n"
            "from lerobot.teleoperators.config import TeleoperatorConfig as T\n"
            "from lerobot.envs.configs import EnvConfig as E\n"
            "print('rtot_sim' in R.get_known_choices(), 'rtot_sim_expert' in T.get_known_choices(),"
            " 'rtot_sim' in E.get_known_choices())")
    out = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=120)
    assert out.stdout.split()[-3:] == ["True", "True", "True"], out.stderr[-2000:]


@pytest.mark.slow
def test_lerobot_teleoperate_drives_the_sim_robot(tmp_path):
    p = run([str(BIN / "lerobot-teleoperate"), "--robot.type=rtot_sim", "--robot.id=tele", "--robot.image_size=32",
             "--teleop.type=rtot_sim_expert", "--teleop.robot_id=tele", "--fps=10", "--teleop_time_s=1"],
            cwd=tmp_path)
    assert "RtotSim connected" in p.stderr
    assert p.stdout.count("Teleop loop time") >= 8  # ~10 ticks of expert action sent to the robot in 1 s


def test_gym_env_follows_the_api_and_sums_rewards_to_the_score():
    env = gym.make("lerobot_rtot/PenInBox-v0", image_size=64, trial_split="paper")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset()
    assert set(obs["pixels"]) == {"ee_cam", "scene_cam"} and obs["agent_pos"].shape == (len(STATE_NAMES),)
    world = env.unwrapped.world
    expert, total, done = world.expert(), 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(expert.act())
        total += reward
        done = terminated or truncated
    assert terminated and info["is_success"] and total == pytest.approx(info["task_score"]) == 1.0
    env.close()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Two short expert episodes recorded by the stock `lerobot-record` CLI."""
    root = tmp_path_factory.mktemp("rec") / "pen"
    run([str(BIN / "lerobot-record"), "--robot.type=rtot_sim", "--robot.id=sim0", "--robot.image_size=64",
         "--teleop.type=rtot_sim_expert", "--teleop.robot_id=sim0", "--dataset.repo_id=local/pen_rec",
         f"--dataset.root={root}", "--dataset.num_episodes=2", "--dataset.episode_time_s=2",
         "--dataset.reset_time_s=0", "--dataset.fps=10", "--dataset.push_to_hub=false",
         "--dataset.single_task=Put the pen into the box.", "--display_data=false", "--play_sounds=false"],
        cwd=root.parent)
    return root


@pytest.mark.slow
def test_lerobot_record_writes_a_dataset_that_loads(recorded):
    ds = LeRobotDataset("local/pen_rec", root=recorded)
    assert ds.num_episodes == 2 and ds.fps == 10
    assert ds.num_frames == pytest.approx(40, abs=2)  # 2 episodes x 2 s x 10 Hz
    assert ds.meta.robot_type == "rtot_sim"
    assert ds.features["observation.state"]["names"] == list(STATE_NAMES)
    assert ds.features["action"]["names"] == list(ACTION_NAMES)
    item = ds[5]
    assert item["observation.images.ee_cam"].shape == (3, 64, 64)
    assert item["observation.images.scene_cam"].shape == (3, 64, 64)
    cols = ds.hf_dataset.with_format("numpy")
    state, action, episode = (np.asarray(cols[k]) for k in ("observation.state", "action", "episode_index"))
    first, last = (state[episode == e] for e in (0, 1))
    # lerobot-record announced episode 1 and the sim started the next trial: back at the start pose, not where
    # episode 0 left off, and the expert drives again
    np.testing.assert_allclose(last[0], first[0], atol=1e-3)
    assert np.abs(last[0] - first[-1]).max() > 0.01
    assert all(np.abs(action[episode == e][:, :3]).max() > 0.05 for e in (0, 1))


@pytest.mark.slow
def test_lerobot_dataset_viz_saves_a_rerun_recording(recorded, tmp_path):
    run([str(BIN / "lerobot-dataset-viz"), "--repo-id=local/pen_rec", f"--root={recorded}", "--episode-index=1",
         "--save=1", f"--output-dir={tmp_path}", "--num-workers=0"], cwd=tmp_path)
    rrd = list(tmp_path.glob("*.rrd"))
    assert len(rrd) == 1 and rrd[0].stat().st_size > 10_000  # two camera streams and the scalars of 20 frames


@pytest.mark.slow
def test_lerobot_train_and_eval_run_on_the_sim(recorded, tmp_path):
    """A diffusion policy trained for two steps by `lerobot-train` is evaluated by `lerobot-eval` in the env."""
    out = tmp_path / "train"
    run([str(BIN / "lerobot-train"), "--dataset.repo_id=local/pen_rec", f"--dataset.root={recorded}",
         "--policy.type=diffusion", "--policy.device=cpu", "--policy.push_to_hub=false",
         "--policy.pretrained_backbone_weights=null", "--policy.down_dims=[32,64]", "--policy.horizon=8",
         "--policy.n_action_steps=4", "--policy.crop_shape=null", "--policy.num_inference_steps=2",
         "--steps=2", "--batch_size=2", "--num_workers=0", f"--output_dir={out}", "--wandb.enable=false",
         "--env_eval_freq=0", "--save_freq=2", "--log_freq=1"], cwd=tmp_path)
    ckpt = out / "checkpoints" / "last" / "pretrained_model"
    assert (ckpt / "model.safetensors").exists()
    ev = tmp_path / "eval"
    run([str(BIN / "lerobot-eval"), f"--policy.path={ckpt}", "--policy.device=cpu", "--env.type=rtot_sim",
         "--env.task=pen_in_box", "--env.image_size=64", "--env.episode_length=12", "--eval.n_episodes=2",
         "--eval.batch_size=2", "--eval.use_async_envs=false", f"--output_dir={ev}"], cwd=tmp_path)
    info = json.loads(next(ev.rglob("eval_info.json")).read_text())
    metrics = info["per_task"][0]["metrics"]
    assert info["per_task"][0]["task_group"] == "rtot_sim" and info["overall"]["n_episodes"] == 2
    assert len(metrics["sum_rewards"]) == 2 and all(np.isfinite(metrics["sum_rewards"]))
    assert all(Path(p).stat().st_size > 0 for p in metrics["video_paths"])  # env.render() made the videos
