"""Observations, limits and input validation of the simulated world."""

import logging

import numpy as np
import pytest

from lerobot_rtot.robots.rtot_sim import RtotSimConfig
from lerobot_rtot.sim import SimWorld, trial_configs
from lerobot_rtot.sim.trials import SPLITS


@pytest.mark.parametrize("task", ["pen_in_box", "trousers_fold", "rice_scoop"])
def test_camera_frames_change_when_the_robot_moves(worlds, paper_trial, task):
    w = worlds(task)
    before = w.reset(paper_trial(task)).images
    for _ in range(5):
        w.step([0.1, 0.1, 0.15, 0, 0, 0.5, 0])
    after = w.observe().images
    for cam in ("ee_cam", "scene_cam"):
        assert before[cam].shape == (64, 64, 3) and before[cam].dtype == np.uint8
        diff = np.abs(after[cam].astype(int) - before[cam].astype(int)).mean()
        assert diff > 1.0, f"{cam} did not change ({diff:.2f})"


def test_a_still_robot_renders_the_same_frame(worlds, paper_trial):
    w = worlds("pen_in_box")
    w.reset(paper_trial("pen_in_box"))
    a = w.observe().images["ee_cam"]
    assert np.array_equal(a, w.observe().images["ee_cam"])


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_pose_observation_is_a_rigid_transform_that_follows_the_twist(worlds, paper_trial, embodiment):
    w = worlds("pen_in_box", embodiment)
    t0 = w.reset(paper_trial("pen_in_box")).pose.reshape(4, 4)
    np.testing.assert_allclose(t0[:3, :3] @ t0[:3, :3].T, np.eye(3), atol=1e-5)
    np.testing.assert_allclose(t0[3], [0, 0, 0, 1])
    for _ in range(10):
        w.step([0.1, 0.0, 0.0, 0, 0, 0, 0])
    t1 = w.observe().pose.reshape(4, 4)
    moved = t1[:3, 3] - t0[:3, 3]
    assert 0.06 < moved[0] < 0.11 and abs(moved[1]) < 0.01 and abs(moved[2]) < 0.01  # 0.1 m/s for 1 s


def test_non_finite_commands_do_not_move_the_robot(worlds, paper_trial, caplog):
    w = worlds("pen_in_box")
    w.reset(paper_trial("pen_in_box"))
    start = w.robot.tcp_pos()
    with caplog.at_level(logging.WARNING):
        for _ in range(5):
            applied = w.step([np.nan, np.inf, -np.inf, np.nan, 0, 0, np.nan])
    assert np.all(np.isfinite(applied)) and np.allclose(applied[:6], 0)
    assert np.linalg.norm(w.robot.tcp_pos() - start) < 0.005
    assert np.all(np.isfinite(w.data.qpos))
    assert sum("non-finite" in r.message for r in caplog.records) == 1  # once per episode, not per tick


def test_out_of_range_commands_are_clamped_with_a_warning(worlds, paper_trial, caplog):
    w = worlds("pen_in_box")
    w.reset(paper_trial("pen_in_box"))
    with caplog.at_level(logging.WARNING):
        applied = w.step([5.0, -5.0, 0.0, 0.0, 0.0, 30.0, 7.0])
    lim = w.robot.limits
    assert applied[0] == pytest.approx(lim.v_max) and applied[1] == pytest.approx(-lim.v_max)
    assert np.linalg.norm(applied[3:6]) == pytest.approx(lim.w_max, rel=1e-5) and applied[6] == 1.0
    assert any("clamped" in r.message for r in caplog.records)


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_the_workspace_bounds_the_tool(worlds, paper_trial, embodiment):
    w = worlds("pen_in_box", embodiment)
    w.reset(paper_trial("pen_in_box"))
    for _ in range(40):
        w.step([0.25, 0.0, 0.25, 0, 0, 0, 0])
    hi = w.robot.limits.workspace[1]
    assert np.all(w.robot.tcp_pos() <= hi + 0.01)


def test_wrong_action_shape_is_refused(worlds):
    w = worlds("pen_in_box")
    with pytest.raises(ValueError, match="7 values"):
        w.step([0.0, 0.0, 0.0])


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"task": "cup_stacking"}, "choose one of"),
    ({"task": "pen_in_box", "embodiment": "ur5"}, "choose one of"),
    ({"task": "pen_in_box", "image_size": 4}, "16..1024"),
    ({"task": "pen_in_box", "fps": 0}, "1..100"),
    ({"task": "pen_in_box", "cameras": ("wrist",)}, "unknown camera"),
])
def test_bad_world_configs_name_the_fix(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SimWorld(**kwargs)


@pytest.mark.parametrize(("field", "value"), [("task", "cups"), ("embodiment", "ur5"), ("trial_split", "test"),
                                              ("camera_names", ["wrist"])])
def test_bad_robot_configs_name_the_flag(field, value):
    with pytest.raises(ValueError, match=rf"--robot\.{field}"):
        RtotSimConfig(**{field: value})


def test_trial_lists_are_fixed_and_disjoint():
    assert trial_configs("pen_in_box", "paper") == trial_configs("pen_in_box", "paper")
    assert len(trial_configs("rice_scoop", "paper")) == 10 and len(trial_configs("rice_scoop", "extended")) == 50
    seeds = {s: {c["seed"] for c in trial_configs("trousers_fold", s, min(50, SPLITS[s][1]))} for s in SPLITS}
    assert not (seeds["paper"] & seeds["extended"]) and not (seeds["train"] & seeds["paper"])
    with pytest.raises(ValueError, match="has 10 trials"):
        trial_configs("pen_in_box", "paper", 11)


def test_the_same_trial_replays_identically(worlds, paper_trial):
    w = worlds("trousers_fold")
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (15, 7))
    actions[:, 6] = (actions[:, 6] > 0).astype(float)
    ends = []
    for _ in range(2):
        w.reset(paper_trial("trousers_fold"))
        for a in actions:
            w.step(a)
        ends.append(w.data.qpos.copy())
    np.testing.assert_array_equal(*ends)


def test_env_walks_the_fixed_trial_list():
    import gymnasium as gym

    paper = trial_configs("rice_scoop", "paper")
    env = gym.make("lerobot_rtot/RiceScoop-v0", image_size=32, trial_split="paper", trial_start=1, trial_stride=2)
    assert env.reset()[1]["config"] == paper[1]  # unseeded: this sub-env's slice, 1, 3, 5, ...
    assert env.reset()[1]["config"] == paper[3]
    assert env.reset(seed=1004)[1]["config"] == paper[4]  # lerobot-eval's seed s -> trial s mod 10
    assert env.reset()[1]["config"] == paper[6]
    env.close()


def test_env_config_rejects_unknown_tasks():
    from lerobot_rtot.envs.configs import RtotSimEnvConfig

    with pytest.raises(ValueError, match=r"--env\.task"):
        RtotSimEnvConfig(task="PenInBox-v0")
    cfg = RtotSimEnvConfig(task="trousers_fold", camera_names=["scene_cam"], image_size=48)
    assert cfg.features["pixels/scene_cam"].shape == (48, 48, 3)
    assert cfg.features_map["pixels/scene_cam"] == "observation.images.scene_cam"
