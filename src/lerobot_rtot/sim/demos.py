"""Scripted demonstrations through the LeRobot robot and teleoperator, into a LeRobotDataset, and back.

Recording goes through `RtotSim` and `SimExpert` exactly as `lerobot-record` would drive them, but without
the wall-clock pacing a real robot needs. Replay resets the simulator to each episode's stored trial
configuration and re-sends the recorded actions: the physics is deterministic, so the score must repeat.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset
from lerobot.utils.feature_utils import build_dataset_frame
from tqdm import tqdm

from ..episode_meta import append_episode_meta, read_episode_meta
from ..robots.rtot_sim import RtotSim, RtotSimConfig
from ..schema import robot_dataset_features, rtot_frame
from ..teleoperators.sim_expert import SimExpert, SimExpertConfig
from .features import ACTION_NAMES

logger = logging.getLogger(__name__)

TASK_TEXT = {"pen_in_box": "Put the pen into the box.", "trousers_fold": "Fold both trouser legs over the waist.",
             "rice_scoop": "Scoop rice from the full bowl into the empty bowl."}


@dataclass
class RecordedEpisode:
    index: int
    frames: int
    score: float
    config: dict


def record_expert_demos(robot_cfg: RtotSimConfig, repo_id: str, root: Path, episodes: int,
                        use_videos: bool = True) -> list[RecordedEpisode]:
    """`episodes` expert demonstrations, each from the next trial configuration, each ended by the expert."""
    robot = RtotSim(robot_cfg)
    teleop = SimExpert(SimExpertConfig(robot_id=robot_cfg.id))
    robot.connect()
    teleop.connect()
    dataset = LeRobotDataset.create(repo_id, fps=robot_cfg.fps, features=robot_dataset_features(robot, use_videos),
                                    root=root, robot_type=robot.name, use_videos=use_videos)
    text = TASK_TEXT[robot_cfg.task]
    out = []
    try:
        for _ in tqdm(range(episodes), desc=f"recording {robot_cfg.task}", unit="episode"):
            config = robot.reset_episode()
            world = robot.world
            for frames in range(1, world.max_ticks + 1):  # noqa: B007 (the count is the episode length)
                obs = robot.get_observation()
                sent = robot.send_action(teleop.get_action())
                dataset.add_frame({**build_dataset_frame(dataset.features, obs, "observation"),
                                   **build_dataset_frame(dataset.features, sent, "action"),
                                   **rtot_frame(len(ACTION_NAMES), intervention=True), "task": text})
                if teleop.finished:
                    break
            score = world.evaluate()
            index = dataset.num_episodes
            dataset.save_episode()
            append_episode_meta(root, index, source="scripted_expert", trial=config, score=score.score,
                                success=score.success, task=robot_cfg.task, embodiment=robot_cfg.embodiment)
            out.append(RecordedEpisode(index, frames, score.score, config))
    finally:
        dataset.finalize()
        teleop.disconnect()
        robot.disconnect()
    return out


@dataclass
class ReplayedEpisode:
    index: int
    recorded_score: float
    replayed_score: float
    max_state_error: float  # largest |replayed - recorded| over every observation.state entry and frame
    frames: list[dict[str, np.ndarray]]


def replay_demos(robot_cfg: RtotSimConfig, repo_id: str, root: Path, keep_frames_of: int = 0) -> list[ReplayedEpisode]:
    """Re-run every episode's recorded actions from its stored trial configuration."""
    dataset = LeRobotDataset(repo_id, root=root)
    meta = read_episode_meta(root)
    cols = dataset.hf_dataset.select_columns(["episode_index", "action", "observation.state"]).with_format("numpy")
    ep_index = np.asarray(cols["episode_index"])
    actions, states = np.stack(cols["action"]), np.stack(cols["observation.state"])
    robot = RtotSim(robot_cfg)
    robot.connect()
    out = []
    try:
        for ep in tqdm(range(dataset.num_episodes), desc=f"replaying {robot_cfg.task}", unit="episode"):
            rows = np.flatnonzero(ep_index == ep)
            robot.reset_episode(meta[ep]["trial"])
            errors, frames = [], []
            for r in rows:
                obs = robot.get_observation()
                state = np.array([obs[k] for k in dataset.features["observation.state"]["names"]])
                errors.append(np.abs(state - states[r]).max())
                if ep < keep_frames_of:
                    frames.append({c: obs[c] for c in robot_cfg.camera_names})
                robot.send_action(dict(zip(ACTION_NAMES, actions[r], strict=True)))
            out.append(ReplayedEpisode(ep, meta[ep]["score"], robot.world.evaluate().score, float(max(errors)), frames))
    finally:
        robot.disconnect()
    return out
