"""Scripted demonstrations through the LeRobot robot and teleop into a dataset, and their replay."""

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset

from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.ood import MahalanobisDetector
from lerobot_rtot.policy.embeddings import PolicyEmbedder
from lerobot_rtot.recording.demos import record_policy_rollouts, replay_demos
from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.schema import CONTEXT, INTERVENTION, OOD_DISTANCE, OOD_MEASURED, POLICY_ACTION
from lerobot_rtot.scripts.demo import DemoConfig, run_demo
from lerobot_rtot.teleoperators.sim_expert import SimExpert, SimExpertConfig


def test_demos_hold_the_rtot_columns_and_end_with_the_expert(pen_demos):
    _, root, recorded = pen_demos
    ds = LeRobotDataset("local/t_pen", root=root)
    assert ds.num_episodes == 3 and ds.num_frames == sum(r.frames for r in recorded)
    assert all(r.score == 1.0 for r in recorded) and all(20 < r.frames < 120 for r in recorded)
    item = ds[0]
    assert bool(item[INTERVENTION]) and not bool(item[CONTEXT])  # an operator demo, no pre-takeover context
    assert not item[POLICY_ACTION].numpy().any() and not item[OOD_DISTANCE].numpy().any()  # not measured: 0
    assert not bool(item[OOD_MEASURED])  # as its flag says
    meta = read_episode_meta(root)
    assert [meta[i]["trial"]["seed"] for i in range(3)] == [0, 1, 2]  # consecutive training configurations


def test_replay_repeats_the_recorded_episodes(pen_demos):
    cfg, root, recorded = pen_demos
    replayed = replay_demos(cfg, "local/t_pen", root, keep_frames_of=1)
    assert [r.replayed_score for r in replayed] == [r.score for r in recorded]
    assert max(r.max_state_error for r in replayed) < 1e-5  # float32-exact commands replay bit for bit
    assert len(replayed[0].frames) == recorded[0].frames


@pytest.mark.slow
def test_demo_job_records_and_replays_every_task(tmp_path):
    lines = run_demo(DemoConfig(episodes=1, image_size=64, output_dir=tmp_path))
    assert len(lines) == 4  # header + one row per task
    for task in ("pen_in_box", "trousers_fold", "rice_scoop"):
        assert (tmp_path / f"{task}_floating_replay.png").stat().st_size > 0
        row = next(line.split() for line in lines if line.startswith(task))
        assert row[3] == row[4], f"{task}: replayed score differs from the recorded one"


def test_robot_rejects_actions_without_its_keys():
    robot = RtotSim(RtotSimConfig(id="t_keys", image_size=32))
    robot.connect()
    try:
        with pytest.raises(ValueError, match="missing"):
            robot.send_action({"ee.vx.vel": 0.0})
        obs = robot.get_observation()
        assert set(robot.observation_features) == set(obs)
    finally:
        robot.disconnect()


def test_expert_teleop_needs_its_robot_connected():
    teleop = SimExpert(SimExpertConfig(robot_id="nobody"))
    teleop.connect()
    with pytest.raises(RuntimeError, match=r"--teleop\.robot_id"):
        teleop.get_action()


@pytest.mark.slow
def test_policy_rollouts_on_fixed_trials_keep_outcomes_and_live_distances(pen_demos, pen_policy, tmp_path):
    cfg, root, _ = pen_demos
    ckpt = pen_policy
    x, _ = PolicyEmbedder.load(ckpt).embed_dataset("local/t_pen", root)
    detector = MahalanobisDetector.fit(x, "oas")
    eval_cfg = replace(cfg, id="t_eval", trial_split="paper", first_trial=0)
    recorded = record_policy_rollouts(ckpt, eval_cfg, "local/t_eval", tmp_path / "eval", episodes=2,
                                      detector=detector)
    ds = LeRobotDataset("local/t_eval", root=tmp_path / "eval")
    meta = read_episode_meta(tmp_path / "eval")
    assert ds.num_episodes == 2 and ds.num_frames == sum(r.frames for r in recorded)
    assert [meta[i]["trial"]["seed"] for i in range(2)] == [r.config["seed"] for r in recorded]
    assert [r.config["seed"] for r in recorded] == [1_000_000, 1_000_001]  # the paper's first two trials
    assert [m["source"] for m in meta.values()] == ["policy_rollout"] * 2 and meta[0]["policy"] == str(ckpt)
    assert [m["score"] for m in meta.values()] == [r.score for r in recorded]
    cols = ds.hf_dataset.with_format("numpy")
    n = ds.num_frames
    assert not np.asarray(cols[INTERVENTION]).any()
    np.testing.assert_array_equal(np.asarray(cols[POLICY_ACTION]).reshape(n, -1),
                                  np.asarray(cols["action"]).reshape(n, -1))
    ood = np.asarray(cols[OOD_DISTANCE]).reshape(-1)
    assert np.isfinite(ood).all() and (ood > 0).all()
    # the same as a CLI (cameras and image size from the policy): the fixed list starts at the same trial
    out = subprocess.run([str(Path(sys.executable).parent / "rtot-sim-eval"), f"--policy.path={ckpt}",
                          "--policy.device=cpu", "--eval.n_episodes=1", "--repo_id=local/t_cli",
                          f"--output_dir={tmp_path / 'cli'}"],
                         env={**os.environ, "HF_HUB_OFFLINE": "1"}, capture_output=True, text=True, check=True)
    assert "mean score" in out.stderr + out.stdout
    assert read_episode_meta(tmp_path / "cli" / "rollouts")[0]["trial"]["seed"] == recorded[0].config["seed"]
    info = json.loads((tmp_path / "cli" / "eval_info.json").read_text())  # lerobot-eval's layout
    assert info["overall"]["n_episodes"] == 1 and info["per_episode"][0]["seed"] == recorded[0].config["seed"]
    assert info["overall"]["avg_sum_reward"] == info["per_episode"][0]["sum_reward"]
