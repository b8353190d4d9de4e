"""Scripted demonstrations and policy rollouts through the LeRobot robot, into a LeRobotDataset, and back.

Recording goes through `RtotSim` (and `SimExpert` for demos) exactly as `lerobot-record` would drive them,
but without the wall-clock pacing a real robot needs; every episode keeps its trial configuration and score.
Replay resets the simulator to each episode's stored trial configuration and re-sends the recorded actions:
the physics is deterministic, so the score must repeat.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from lerobot.datasets import LeRobotDataset
from lerobot.utils.feature_utils import build_dataset_frame
from tqdm import tqdm

from ..columns import column
from ..episode_meta import read_episode_meta, save_episode
from ..ood.detector import Detector
from ..policy.runner import PolicyRunner
from ..robots.rtot_sim import RtotSim, RtotSimConfig
from ..schema import robot_dataset_features, rtot_frame
from ..sim.catalog import task_facts
from ..sim.features import ACTION_NAMES
from ..sim.trials import trial_configs
from ..teleoperators.sim_expert import SimExpert, SimExpertConfig

logger = logging.getLogger(__name__)



@dataclass
class RecordedEpisode:
    index: int
    frames: int
    score: float
    config: dict
    success: bool = False


class _ExpertDriver:
    """The scripted expert through its teleoperator (one robot); an episode ends when it lets go."""

    source = "scripted_expert"

    def __init__(self, robot_cfg: RtotSimConfig) -> None:
        self.teleop = SimExpert(SimExpertConfig(robot_id=robot_cfg.id))
        self.teleop.connect()

    def reset(self, trials: list[dict]) -> None:
        """The expert is rebuilt by the teleop when the trial changes."""

    def act(self, frames: list[dict[str, np.ndarray]]) -> list[dict[str, float]]:
        return [self.teleop.get_action()]

    def columns(self, k: int, action: np.ndarray) -> dict[str, np.ndarray]:
        return rtot_frame(len(action), intervention=True)

    def finished(self, world) -> bool:
        return self.teleop.finished

    def close(self) -> None:
        self.teleop.disconnect()


class _PolicyDriver:
    """A policy checkpoint alone (evaluation rollouts), one batched call for all robots; an episode ends with the
    task."""

    source = "policy_rollout"

    def __init__(self, runner: PolicyRunner) -> None:
        self.runner = runner

    def reset(self, trials: list[dict]) -> None:
        """A new group of trials: fresh queues, and the group's noise keyed on its first trial."""
        self.runner.reset()
        self.runner.start_episode(trials[0]["seed"])

    def act(self, frames: list[dict[str, np.ndarray]]) -> list[dict[str, float]]:
        return self.runner.act_batch(frames)

    def columns(self, k: int, action: np.ndarray) -> dict[str, np.ndarray]:
        return rtot_frame(len(action), intervention=False, policy_action=action,
                          ood_distance=self.runner.ood_distances[k])

    def finished(self, world) -> bool:
        return world.is_done()

    def close(self) -> None:
        """Nothing to release."""


def _record_lockstep(robots: list[RtotSim], driver, repo_id: str, root: Path, episodes: int, use_videos: bool,
                     **meta) -> list[RecordedEpisode]:
    """`episodes` episodes of `driver` on the connected `robots` in lockstep, one per robot at a time, each
    from the next trial configuration of the first robot's split (from its `first_trial`), each saved with its
    trial configuration and task score in `meta/rtot_episodes.jsonl`, in trial order."""
    cfg = robots[0].config
    dataset = LeRobotDataset.create(repo_id, fps=cfg.fps, features=robot_dataset_features(robots[0], use_videos),
                                    root=root, robot_type=robots[0].name, use_videos=use_videos)
    text = task_facts(cfg.task).instruction
    trials = trial_configs(cfg.task, cfg.trial_split, cfg.first_trial + episodes)[cfg.first_trial:]
    out = []
    try:
        with tqdm(total=episodes, desc=f"{driver.source} {cfg.task}", unit="episode") as bar:
            for start in range(0, episodes, len(robots)):
                group = trials[start:start + len(robots)]  # the last group may be smaller: a new batch size
                for robot, config in zip(robots, group, strict=False):
                    robot.reset_episode(config)
                driver.reset(group)
                frames = _run_group(robots[:len(group)], driver, dataset.features, text)
                for k in range(len(group)):
                    for frame in frames[k]:
                        dataset.add_frame(frame)
                    score = robots[k].world.evaluate()
                    index = save_episode(dataset, source=driver.source, trial=group[k], score=score.score,
                                         success=score.success, task=cfg.task, embodiment=cfg.embodiment, **meta)
                    out.append(RecordedEpisode(index, len(frames[k]), score.score, group[k], score.success))
                    bar.update()
    finally:
        dataset.finalize()
        driver.close()
        for robot in robots:
            robot.disconnect()
    return out


def _run_group(robots: list[RtotSim], driver, features: dict, text: str) -> list[list[dict]]:
    """One episode on each robot, all acting on one driver call per tick; a robot whose episode ended keeps
    showing its last observation to the driver and no longer moves. Returns each robot's frames."""
    frames: list[list[dict]] = [[] for _ in robots]
    obs = [build_dataset_frame(features, r.get_observation(), "observation") for r in robots]
    running = [True] * len(robots)
    for _ in range(robots[0].world.max_ticks):
        actions = driver.act(obs)
        for k, (robot, action) in enumerate(zip(robots, actions, strict=True)):
            if not running[k]:
                continue
            sent = build_dataset_frame(features, robot.send_action(action), "action")
            frames[k].append({**obs[k], **sent, **driver.columns(k, sent["action"]), "task": text})
            if driver.finished(robot.world):
                running[k] = False
            else:
                obs[k] = build_dataset_frame(features, robot.get_observation(), "observation")
        if not any(running):
            break
    return frames


def record_expert_demos(robot_cfg: RtotSimConfig, repo_id: str, root: Path, episodes: int,
                        use_videos: bool = True) -> list[RecordedEpisode]:
    """`episodes` expert demonstrations, each from the next trial configuration, each ended by the expert."""
    robot = RtotSim(robot_cfg)
    robot.connect()
    return _record_lockstep([robot], _ExpertDriver(robot_cfg), repo_id, root, episodes, use_videos)


def record_policy_rollouts(policy_path: Path, robot_cfg: RtotSimConfig, repo_id: str, root: Path, episodes: int,
                           detector: Detector | None = None, batch_size: int = 1,
                           device: str = "cpu", noise_seed: int | None = 0) -> list[RecordedEpisode]:
    """The policy alone on the next `episodes` trial configurations (set `robot_cfg.trial_split` /
    `first_trial` for a fixed evaluation list): every frame recorded, the outcome per episode, and with a
    `detector` the live OOD distance per frame. `batch_size` robots run in lockstep on one policy call per
    tick (as `lerobot-eval --eval.batch_size`); the trials are the same whatever the batch size. With a
    `noise_seed` (None: torch's generator as it stands) the policy's sampling noise is seeded per trial group and
    tick, so the same policy, trials, batch size and seed give the same rollouts, and two policies evaluated
    alike meet the same noise on each trial."""
    if batch_size < 1:
        raise ValueError(f"batch_size={batch_size}: pass at least 1 robot per policy call")
    robots = [RtotSim(replace(robot_cfg, id=f"{robot_cfg.id}_{k}")) for k in range(max(1, min(batch_size, episodes)))]
    for robot in robots:
        robot.connect()
    features = robot_dataset_features(robots[0])
    runner = PolicyRunner(policy_path, features, device=device, task=task_facts(robot_cfg.task).instruction,
                          robot_type=robots[0].name, noise_seed=noise_seed)
    if detector is not None:
        runner.attach_detector(detector)
    return _record_lockstep(robots, _PolicyDriver(runner), repo_id, root, episodes, True, policy=str(policy_path))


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
    ep_index = column(dataset, "episode_index").reshape(-1)
    actions, states = column(dataset, "action"), column(dataset, "observation.state")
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
