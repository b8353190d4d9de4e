"""Scripted demonstrations and policy rollouts through the LeRobot robot, into a LeRobotDataset, and back.

Recording goes through `RtotSim` (and `SimExpert` for demos) exactly as `lerobot-record` would drive them,
but without the wall-clock pacing a real robot needs; every episode keeps its trial configuration and score.
Replay resets the simulator to each episode's stored trial configuration and re-sends the recorded actions:
the physics is deterministic, so the score must repeat.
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
from ..ood.detector import MahalanobisDetector
from ..robots.rtot_sim import RtotSim, RtotSimConfig
from ..schema import robot_dataset_features, rtot_frame
from ..takeover.policy_runner import PolicyRunner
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


class _ExpertDriver:
    """The scripted expert through its teleoperator; an episode ends when it lets go."""

    source = "scripted_expert"

    def __init__(self, robot_cfg: RtotSimConfig) -> None:
        self.teleop = SimExpert(SimExpertConfig(robot_id=robot_cfg.id))
        self.teleop.connect()

    def reset(self) -> None:
        """The expert is rebuilt by the teleop when the trial changes."""

    def act(self, frame: dict[str, np.ndarray]) -> dict[str, float]:
        return self.teleop.get_action()

    def columns(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return rtot_frame(len(action), intervention=True)

    def finished(self, world) -> bool:
        return self.teleop.finished

    def close(self) -> None:
        self.teleop.disconnect()


class _PolicyDriver:
    """A policy checkpoint alone (an evaluation rollout); an episode ends with the task."""

    source = "policy_rollout"

    def __init__(self, runner: PolicyRunner) -> None:
        self.runner = runner

    def reset(self) -> None:
        self.runner.reset()

    def act(self, frame: dict[str, np.ndarray]) -> dict[str, float]:
        return self.runner.act(frame)

    def columns(self, action: np.ndarray) -> dict[str, np.ndarray]:
        return rtot_frame(len(action), intervention=False, policy_action=action,
                          ood_distance=self.runner.ood_distance)

    def finished(self, world) -> bool:
        return world.is_done()

    def close(self) -> None:
        """Nothing to release."""


def _record(robot: RtotSim, driver, repo_id: str, root: Path, episodes: int, use_videos: bool,
            **meta) -> list[RecordedEpisode]:
    """`episodes` episodes of `driver` on the connected `robot`, each from the next trial configuration, each
    saved with its trial configuration and task score in `meta/rtot_episodes.jsonl`."""
    cfg = robot.config
    dataset = LeRobotDataset.create(repo_id, fps=cfg.fps, features=robot_dataset_features(robot, use_videos),
                                    root=root, robot_type=robot.name, use_videos=use_videos)
    text = TASK_TEXT[cfg.task]
    out = []
    try:
        for i in tqdm(range(episodes), desc=f"{driver.source} {cfg.task}", unit="episode"):
            # connecting set up the first trial (first_trial); each later episode takes the next one
            config = robot.world.config if i == 0 else robot.reset_episode()
            driver.reset()
            world = robot.world
            for frames in range(1, world.max_ticks + 1):  # noqa: B007 (the count is the episode length)
                frame = build_dataset_frame(dataset.features, robot.get_observation(), "observation")
                action = build_dataset_frame(dataset.features, robot.send_action(driver.act(frame)), "action")
                dataset.add_frame({**frame, **action, **driver.columns(action["action"]), "task": text})
                if driver.finished(world):
                    break
            score = world.evaluate()
            index = dataset.num_episodes
            dataset.save_episode()
            append_episode_meta(root, index, source=driver.source, trial=config, score=score.score,
                                success=score.success, task=cfg.task, embodiment=cfg.embodiment, **meta)
            out.append(RecordedEpisode(index, frames, score.score, config))
    finally:
        dataset.finalize()
        driver.close()
        robot.disconnect()
    return out


def record_expert_demos(robot_cfg: RtotSimConfig, repo_id: str, root: Path, episodes: int,
                        use_videos: bool = True) -> list[RecordedEpisode]:
    """`episodes` expert demonstrations, each from the next trial configuration, each ended by the expert."""
    robot = RtotSim(robot_cfg)
    robot.connect()
    return _record(robot, _ExpertDriver(robot_cfg), repo_id, root, episodes, use_videos)


def record_policy_rollouts(policy_path: Path, robot_cfg: RtotSimConfig, repo_id: str, root: Path, episodes: int,
                           detector: MahalanobisDetector | None = None) -> list[RecordedEpisode]:
    """The policy alone on the next `episodes` trial configurations (set `robot_cfg.trial_split` /
    `first_trial` for a fixed evaluation list): every frame recorded, the outcome per episode, and with a
    `detector` the live OOD distance per frame."""
    robot = RtotSim(robot_cfg)
    robot.connect()
    features = robot_dataset_features(robot)
    runner = PolicyRunner(policy_path, features, task=TASK_TEXT[robot_cfg.task], robot_type=robot.name)
    if detector is not None:
        runner.attach_detector(detector)
    return _record(robot, _PolicyDriver(runner), repo_id, root, episodes, True, policy=str(policy_path))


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
