"""The state lane: each task's object state as `observation.environment_state`, the `tcp` state layout, and a
state-based diffusion policy through training, `rtot-sim-eval`, `lerobot-eval` and the OOD embedding."""

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest
import torch
import yaml
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.datasets import LeRobotDataset
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.utils.feature_utils import dataset_to_policy_features

from commands import readme_command
from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.envs import gym_id, register_envs
from lerobot_rtot.envs.configs import RtotSimEnvConfig
from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.experiment import ExperimentConfig
from lerobot_rtot.experiment.protocol import Protocol, TrainedPolicy
from lerobot_rtot.policy.checkpoint import load_policy, policy_config
from lerobot_rtot.policy.embeddings import PolicyEmbedder, embed_dataset_under
from lerobot_rtot.recording.demos import record_expert_demos, record_policy_rollouts, replay_demos
from lerobot_rtot.recording.record import RtotRecordConfig, rtot_record
from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.schema import CONTEXT, robot_dataset_features
from lerobot_rtot.scripts.train import unnormalized_inputs, warn_unnormalized
from lerobot_rtot.shipped import named
from lerobot_rtot.sim.catalog import task_facts
from lerobot_rtot.sim.features import TCP_NAMES, TILT_NAMES
from lerobot_rtot.sim.tasks import TASKS
from lerobot_rtot.sim.tasks.rice_scoop.rice_scoop import tilt_quat
from lerobot_rtot.teleoperators.sim_operator import SimOperatorConfig
from lerobot_rtot.training.presets import train_policy

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1", "WANDB_MODE": "disabled"}


def test_pen_state_is_where_the_trial_put_the_pen(worlds, paper_trial):
    w = worlds("pen_in_box")
    config = paper_trial("pen_in_box", 3)
    w.reset(config)
    s = dict(zip(TASKS["pen_in_box"].env_state_names, w.env_state(), strict=True))
    assert s["pen.x.pos"] == pytest.approx(config["pen_x"], abs=2e-3)
    assert s["pen.y.pos"] == pytest.approx(config["pen_y"], abs=2e-3)
    axis_yaw = np.arctan2(s["pen.axis_y.pos"], s["pen.axis_x.pos"])
    assert np.cos(axis_yaw - config["pen_yaw"]) == pytest.approx(1.0, abs=1e-3)
    assert (s["box.x.pos"], s["box.y.pos"]) == pytest.approx((0.12, 0.20), abs=1e-3)
    offset = [s[f"pen.{k}.pos"] - s[f"pen.d{k}.pos"] for k in "xyz"]  # pen − (pen − tcp)
    assert offset == pytest.approx(w.robot.tcp_pos().tolist(), abs=1e-6)


def test_rice_state_counts_the_grams_and_follows_the_bowl(worlds, paper_trial):
    w = worlds("rice_scoop")
    config = paper_trial("rice_scoop", 1)
    w.reset(config)
    s = dict(zip(TASKS["rice_scoop"].env_state_names, w.env_state(), strict=True))
    assert (s["bowl_b.x.pos"], s["bowl_b.y.pos"]) == pytest.approx((config["bowl_b_x"], config["bowl_b_y"]))
    assert s["bowl_a.grams.pos"] == pytest.approx(w.evaluate().details["grams_in_source"])
    assert s["bowl_b.grams.pos"] == 0 and s["scoop.grams.pos"] == 0
    assert np.hypot(s["pile.x.pos"] - s["bowl_a.x.pos"], s["pile.y.pos"] - s["bowl_a.y.pos"]) < 0.02
    # a grain flung across the table leaves the source bowl's count and its centroid, nothing else
    m, d = w.model, w.data
    q = m.jnt_qposadr[m.body_jntadr[w.task.grain_body[0]]]
    d.qpos[q:q + 3] = [0.4, -0.3, 0.01]
    mujoco.mj_kinematics(m, d)
    flung = dict(zip(TASKS["rice_scoop"].env_state_names, w.env_state(), strict=True))
    assert flung["bowl_a.grams.pos"] == s["bowl_a.grams.pos"] - 0.5
    assert [flung[f"pile.{k}.pos"] for k in "xyz"] == pytest.approx([s[f"pile.{k}.pos"] for k in "xyz"], abs=2e-3)


def test_tilt_layout_sees_the_spoons_tilt_where_tcp_cannot(worlds, paper_trial):
    w = worlds("rice_scoop")
    w.reset(paper_trial("rice_scoop", 0))
    seen = {}
    for phi in (-0.35, 0.15, 1.2, 2.0):  # the expert's tilts: tipped back, scooping, plunging, pouring
        w.robot.place(w.robot.tcp_pos(), tilt_quat(phi))
        s = dict(zip(TILT_NAMES, w.state("tilt"), strict=True))
        assert s["ee.tilt.pos"] == pytest.approx(phi, abs=1e-4)
        assert [s[k] for k in TILT_NAMES[:3]] == pytest.approx(w.robot.tcp_pos().tolist(), abs=1e-6)
        seen[phi] = w.state("tcp")
    assert seen[-0.35] == pytest.approx(seen[1.2], abs=1e-6)  # tcp's heading is blind to the tilt
    policy = DiffusionConfig(input_features={"observation.state": PolicyFeature(FeatureType.STATE, (5,))})
    assert RtotSimConfig.for_policy(policy, task="rice_scoop").state == "tilt"  # told from the state's length


def test_trousers_landmarks_move_with_the_garment(worlds):
    w = worlds("trousers_fold")
    names = TASKS["trousers_fold"].env_state_names
    w.reset({"dx": 0.0, "dy": 0.0, "yaw": 0.0})
    still = w.env_state()
    w.reset({"dx": 0.02, "dy": -0.01, "yaw": 0.0})
    shift = w.env_state() - still
    for name, d in zip(names, shift, strict=True):
        axis = name.split(".")[-2][-1]  # "dx": less the tool's position, which a reset puts in the same place
        assert d == pytest.approx({"x": 0.02, "y": -0.01, "z": 0.0}[axis], abs=2e-3), name


def test_trousers_landmarks_are_seen_from_the_tool(worlds):
    """As a wrist camera sees them: moving the tool over a still garment moves every landmark the other way."""
    w = worlds("trousers_fold")
    names = TASKS["trousers_fold"].env_state_names
    w.reset({"dx": 0.0, "dy": 0.0, "yaw": 0.0})
    before, tool = w.env_state(), w.robot.tcp_pos()
    w.robot.place(tool + [0.05, 0.03, -0.1], w.robot.tcp_quat())
    moved = w.robot.tcp_pos() - tool
    assert moved == pytest.approx([0.05, 0.03, -0.1], abs=1e-3)
    for name, d in zip(names, w.env_state() - before, strict=True):
        assert d == pytest.approx(-moved["xyz".index(name.split(".")[-2][-1])], abs=1e-4), name


@pytest.mark.parametrize("task", sorted(TASKS))
def test_robot_observes_tcp_state_and_env_state_as_separate_features(task):
    robot = RtotSim(RtotSimConfig(id=f"state_{task}", task=task, camera_names=[], state="tcp", env_state=True))
    features = robot_dataset_features(robot)
    assert features["observation.state"]["names"] == list(TCP_NAMES)
    assert features["observation.environment_state"]["names"] == list(TASKS[task].env_state_names)
    assert not any(k.startswith("observation.images") for k in features)
    robot.connect()
    try:
        obs = robot.get_observation()
        w = robot.world
        assert [obs[k] for k in TCP_NAMES[:3]] == pytest.approx(w.robot.tcp_pos().tolist(), abs=1e-6)
        assert np.hypot(obs["ee.heading_x.pos"], obs["ee.heading_y.pos"]) == pytest.approx(1.0, abs=1e-6)
        env = [obs[k] for k in TASKS[task].env_state_names]
        assert env == pytest.approx(w.env_state().tolist())
    finally:
        robot.disconnect()
    with pytest.raises(ValueError, match=r"--robot\.state"):
        RtotSimConfig(state="joints")


def test_gym_env_and_env_config_carry_the_environment_state(paper_trial):
    register_envs()
    env = gym.make(gym_id("pen_in_box"), cameras=(), state="tcp", env_state=True, trial_split="paper")
    try:
        obs, _ = env.reset(seed=0)
        assert set(obs) == {"agent_pos", "environment_state"} and obs["agent_pos"].shape == (6,)
        assert env.observation_space.contains(obs)
        assert obs["environment_state"][:2] == pytest.approx(
            [paper_trial("pen_in_box")["pen_x"], paper_trial("pen_in_box")["pen_y"]], abs=2e-3)
    finally:
        env.close()
    cfg = RtotSimEnvConfig(camera_names=[], state="tcp", env_state=True)
    assert cfg.features["environment_state"].shape == (10,)
    assert cfg.features_map["environment_state"] == "observation.environment_state"


@pytest.fixture(scope="module")
def state_policy(tmp_path_factory):
    """Pen demos in the state lane and a tiny diffusion policy trained on them by rtot-train."""
    base = tmp_path_factory.mktemp("state_lane")
    cfg = RtotSimConfig(id="state_demo", task="pen_in_box", camera_names=[], state="tcp", env_state=True)
    record_expert_demos(cfg, "local/pen_state", base / "demos", episodes=3)
    ckpt = train_policy(DatasetRef("local/pen_state", base / "demos"), base / "train", "tiny", "--num_workers=0")
    return base, ckpt


def test_expert_demos_send_no_rate_jitter(state_policy):
    """The deadband: a top-down expert's wx, wy are exact zeros, not contact jitter for min-max to stretch."""
    base, _ = state_policy
    ds = LeRobotDataset("local/pen_state", root=base / "demos")
    actions = np.stack(ds.hf_dataset.with_format("numpy")["action"])
    names = ds.features["action"]["names"]
    assert not actions[:, [names.index("ee.wx.vel"), names.index("ee.wy.vel")]].any()
    assert actions[:, names.index("ee.wz.vel")].any()  # the yaw to the pen is still sent
    assert ds.meta.stats["observation.environment_state"]["max"].shape == (10,)


@pytest.mark.slow
def test_state_preset_normalizes_the_environment_state(state_policy, tmp_path, monkeypatch):
    """LeRobot's diffusion defaults normalize no `ENV` feature: under them (the tiny preset) the policy sees the
    environment state raw; the state preset maps it to [-1, 1] as it does the robot's state (raw, rice's grams
    of 0-100 drowned every other input). Without a camera it trains on one torch thread unless told otherwise."""
    base, tiny = state_policy
    demos = DatasetRef("local/pen_state", base / "demos")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    log = tmp_path / "train.log"
    state = train_policy(demos, tmp_path / "train", "state", "--steps=1", "--save_freq=1", "--num_workers=0", log=log)
    assert "normalization statistics of all episodes, 1 torch threads" in log.read_text()
    frames = LeRobotDataset(demos.repo_id, root=demos.path).hf_dataset.with_format("numpy")
    batch = {k: torch.from_numpy(np.stack(frames[k])) for k in ("observation.state", "observation.environment_state")}
    raw = batch["observation.environment_state"]

    def seen(ckpt: Path) -> torch.Tensor:
        _, pre, _ = load_policy(policy_config(ckpt), "cpu")
        return pre({**batch, "task": [""] * len(raw), "robot_type": [""] * len(raw)})["observation.environment_state"]

    assert torch.equal(seen(tiny), raw)
    normalized = seen(state)
    varies = raw.amax(0) > raw.amin(0)  # the box's position is fixed: it stays at -1
    assert varies.sum() >= 5
    assert torch.allclose(normalized.amin(0), torch.full((raw.shape[1],), -1.0), atol=1e-5)
    assert torch.allclose(normalized.amax(0)[varies], torch.ones(int(varies.sum())), atol=1e-5)


def test_rtot_train_names_the_inputs_a_policy_leaves_unnormalized(state_policy, caplog):
    base, _ = state_policy
    features = dataset_to_policy_features(DatasetRef("local/pen_state", base / "demos").meta().features)
    assert unnormalized_inputs(DiffusionConfig(), features) == {"observation.environment_state": "ENV"}
    with caplog.at_level("WARNING", logger="lerobot_rtot.scripts.train"):
        warn_unnormalized(DiffusionConfig(), features)
    assert "observation.environment_state" in caplog.text and "ENV: MIN_MAX" in caplog.text
    preset = yaml.safe_load(named("train", "state").read_text())["policy"]["normalization_mapping"]
    assert unnormalized_inputs(DiffusionConfig(normalization_mapping={
        k: NormalizationMode(v) for k, v in preset.items()}), features) == {}


def test_embeddings_from_memory_are_the_datasets_own(state_policy):
    """Algorithm 1 reads a camera-less dataset from memory: the same embeddings, frame for frame, as through
    LeRobotDataset's items (history padded at episode starts alike)."""
    base, ckpt = state_policy
    embedder = PolicyEmbedder.load(ckpt)
    (fast,), where = embed_dataset_under([embedder], "local/pen_state", base / "demos", batch_size=16)
    (slow,), where_slow = embed_dataset_under([embedder], "local/pen_state", base / "demos", batch_size=16,
                                              from_memory=False)
    np.testing.assert_allclose(fast, slow, atol=1e-6)
    assert all(np.array_equal(where[k], where_slow[k]) for k in where)
    assert fast.shape[0] == LeRobotDataset("local/pen_state", root=base / "demos").num_frames


@pytest.mark.slow
def test_state_policy_runs_through_sim_eval_lerobot_eval_and_embeddings(state_policy):
    base, ckpt = state_policy
    subprocess.run([str(BIN / "rtot-sim-eval"), f"--policy.path={ckpt}", "--eval.n_episodes=1",
                    "--repo_id=local/st_eval", f"--output_dir={base / 'eval'}"], env=ENV, capture_output=True,
                   text=True, check=True)
    rollout = LeRobotDataset("local/st_eval", root=base / "eval" / "rollouts")
    assert rollout.features["observation.environment_state"]["shape"] == (10,)
    assert read_episode_meta(base / "eval" / "rollouts")[0]["trial"]["seed"] == 1_000_000
    x, _ = PolicyEmbedder.load(ckpt).embed_dataset("local/st_eval", base / "eval" / "rollouts")
    assert x.shape == (rollout.num_frames, 2 * (6 + 10)) and np.isfinite(x).all()  # 2 steps x (state + env)
    # lerobot-eval as the README prints it (its policy path this one's), in a folder of its own: it writes
    # outputs/eval/ under the working directory
    ev = base / "lerobot_eval"
    ev.mkdir()
    p = subprocess.run([str(BIN / "lerobot-eval"), *readme_command("lerobot-eval", {"--policy.path": str(ckpt)})],
                       cwd=ev, env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    info = json.loads(next(ev.rglob("eval_info.json")).read_text())
    assert info["overall"]["n_episodes"] == 2
    videos = info["per_task"][0]["metrics"]["video_paths"]  # the scene camera, rendered for viewing only
    assert videos and all((ev / v).stat().st_size > 0 for v in videos)  # under its working directory


def test_batched_rollouts_record_each_robot_on_its_own_trial(state_policy, tmp_path):
    """Three robots on one policy call per tick: the episodes come in trial order, and replaying each one's
    recorded actions from its trial reproduces its recorded states exactly (no row of the batch mixed up)."""
    _, ckpt = state_policy
    cfg = RtotSimConfig(id="batched", task="pen_in_box", camera_names=[], state="tcp", env_state=True,
                        trial_split="paper", first_trial=2)
    recorded = record_policy_rollouts(ckpt, cfg, "local/batched", tmp_path / "b", episodes=4, batch_size=3)
    assert [r.config["seed"] for r in recorded] == [1_000_002, 1_000_003, 1_000_004, 1_000_005]
    ds = LeRobotDataset("local/batched", root=tmp_path / "b")
    assert ds.num_episodes == 4 and ds.num_frames == sum(r.frames for r in recorded)
    replayed = replay_demos(replace(cfg, id="replay"), "local/batched", tmp_path / "b")
    assert [r.max_state_error for r in replayed] == [0.0] * 4
    assert [r.replayed_score for r in replayed] == [r.recorded_score for r in replayed]


def test_an_evaluation_repeats_and_its_noise_is_the_seeds(state_policy, tmp_path):
    """The policy's sampling noise is seeded per trial group and tick: the same policy, trials and seed give the
    same rollouts whatever torch's generator held before; another seed gives other rollouts."""
    _, ckpt = state_policy
    cfg = RtotSimConfig(id="noise", task="pen_in_box", camera_names=[], state="tcp", env_state=True,
                        trial_split="paper", first_trial=0)

    def actions(name: str, seed: int) -> np.ndarray:
        torch.manual_seed(len(name))  # whatever the global generator holds, the evaluation is the seed's
        record_policy_rollouts(ckpt, cfg, f"local/{name}", tmp_path / name, episodes=2, batch_size=2,
                               noise_seed=seed)
        return np.stack(LeRobotDataset(f"local/{name}", root=tmp_path / name).hf_dataset.with_format("numpy")["action"])

    first = actions("first", 0)
    np.testing.assert_array_equal(actions("repeated", 0), first)
    other = actions("other_seed", 1)
    assert other.shape != first.shape or np.abs(other - first).max() > 1e-3


def test_a_robot_plays_the_trials_it_is_given_in_order():
    robot = RtotSim(RtotSimConfig(id="picked", camera_names=[], state="tcp", trial_split="paper", trials=[4, 1]))
    robot.connect()
    try:
        seeds = [robot.world.config["seed"], robot.reset_episode()["seed"], robot.reset_episode()["seed"]]
    finally:
        robot.disconnect()
    assert seeds == [1_000_004, 1_000_001, 1_000_004]  # in order, then again
    with pytest.raises(ValueError, match=r"--robot.trials=\[10\].*\(0 to 9\)"):
        RtotSimConfig(trial_split="paper", trials=[10])


def test_a_takeover_rollout_is_its_policy_alone_until_the_first_press(state_policy, tmp_path):
    """In simulation a rollout's sampling noise is keyed by its trial's seed, as an evaluation's: up to the
    operator's first press a takeover rollout is the policy alone on that trial (at batch size 1), so a round over
    the trials its driver fails alone (rtot-experiment --round_trials=failing) replays each failure until then."""
    _, ckpt = state_policy
    robot = RtotSimConfig(id="replays", camera_names=[], state="tcp", env_state=True, trial_split="paper",
                          trials=[3])
    rec = rtot_record(RtotRecordConfig(
        robot=robot, teleop=SimOperatorConfig(robot_id="replays", patience_s=0.5), policy=policy_config(ckpt),
        takeover=True, context_s=30.0, noise_seed=7, play_sounds=False,
        dataset=DatasetRecordConfig(repo_id="local/replays", root=str(tmp_path / "round"), num_episodes=1,
                                    episode_time_s=15, fps=10, single_task=task_facts("pen_in_box").instruction,
                                    push_to_hub=False)))
    record_policy_rollouts(ckpt, replace(robot, id="alone", trials=None, first_trial=3), "local/alone",
                           tmp_path / "alone", episodes=1, batch_size=1, noise_seed=7)

    def columns(name: str) -> dict[str, np.ndarray]:
        ds = LeRobotDataset(f"local/{name}", root=tmp_path / name)
        cols = ds.hf_dataset.with_format("numpy")
        return {k: np.asarray(cols[k]) for k in ("episode_index", "observation.state", "action")} | (
            {"context": np.asarray(cols[CONTEXT]).reshape(-1)} if CONTEXT in ds.features else {})

    round_, alone = columns("round"), columns("alone")
    before = (round_["episode_index"] == 0) & round_["context"]  # the policy's frames before the first press
    assert read_episode_meta(tmp_path / "round")[0]["trial"]["seed"] == 1_000_003 and before.sum() >= 3
    # the operator finishes the trial once in, so the policy drove exactly the frames before the press
    assert rec.episodes == 1 and rec.policy_s == pytest.approx(before.sum() / 10)
    for key in ("observation.state", "action"):
        np.testing.assert_array_equal(round_[key][before], alone[key][:before.sum()])


def test_a_round_over_failing_trials_plays_only_those_its_driver_fails_alone(state_policy, tmp_path):
    """--round_trials=failing: the driver alone on the round's candidate trials (one cached stage), then only the
    trials it failed, in order; the round's key names them."""
    base, ckpt = state_policy
    cfg = ExperimentConfig(name="t", state_only=True, state="tcp", env_state=True, takeover_rollouts=3,
                           round_trials="failing", output_dir=tmp_path / "run", hub=tmp_path / "hub")
    proto = Protocol(cfg)
    driver = TrainedPolicy("pi_I_3", "π_I^3", 3, DatasetRef("local/pen_state", base / "demos"), ckpt, "k")
    robot = proto.robot("round_a", first_trial=10_000)
    failing = proto.failing_trials("a", driver, robot)
    alone = read_episode_meta(proto.hub_ref("alone_a").path)
    assert [m["trial"]["seed"] for m in alone.values()] == [10_000, 10_001, 10_002]
    assert failing == [10_000 + i for i, m in alone.items() if not m["success"]] and failing
    assert proto.failing_trials("a", driver, robot) == failing  # the stage is done: taken, not rerun
    assert proto.round_inputs("d", "b", 10_000, failing) != proto.round_inputs("d", "b", 10_000)
