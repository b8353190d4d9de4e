"""The per-frame columns RTOT adds to a LeRobotDataset (docs/design.md, "Dataset schema").

None starts with `observation` or `action`, so policies never see them as inputs or targets. Initial demos
carry them too (operator in control, no context, no policy action), so every dataset of a project merges
without feature surgery. No value is NaN: what was not measured is 0 beside the flag that says so (the policy's
action exists where it drove, `intervention` false; the distance where `takeover.ood_measured`), so every JSON
parser and stock LeRobot tool reads the files.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.constants import OBS_ENV_STATE
from lerobot.utils.feature_utils import hw_to_dataset_features

from .columns import flags

if TYPE_CHECKING:
    from lerobot.datasets import LeRobotDataset

INTERVENTION = "intervention"  # the name LeRobot's DAgger strategy writes
CONTEXT = "takeover.context"
POLICY_ACTION = "takeover.policy_action"
OOD_DISTANCE = "takeover.ood_distance"
OOD_MEASURED = "takeover.ood_measured"


def rtot_features(action_names: list[str]) -> dict[str, dict]:
    return {
        INTERVENTION: {"dtype": "bool", "shape": (1,), "names": None},
        CONTEXT: {"dtype": "bool", "shape": (1,), "names": None},
        POLICY_ACTION: {"dtype": "float32", "shape": (len(action_names),), "names": list(action_names)},
        OOD_DISTANCE: {"dtype": "float32", "shape": (1,), "names": None},
        OOD_MEASURED: {"dtype": "bool", "shape": (1,), "names": None},
    }


def rtot_columns(intervention: np.ndarray, context: np.ndarray, policy_action: np.ndarray,
                 ood_distance: np.ndarray) -> dict[str, np.ndarray]:
    """The RTOT columns of a frame or of many (each flag and distance with a last axis of one, the policy action
    with one of its length): one definition for the recorder and for the merge that fills in what a source lacks.
    A distance that is not a finite number (no detector) is 0 with `takeover.ood_measured` false."""
    measured = np.isfinite(ood_distance)
    return {INTERVENTION: np.asarray(intervention, bool), CONTEXT: np.asarray(context, bool),
            POLICY_ACTION: np.asarray(policy_action, np.float32),
            OOD_DISTANCE: np.where(measured, ood_distance, 0.0).astype(np.float32), OOD_MEASURED: measured}


def rtot_frame(n_actions: int, *, intervention: bool, context: bool = False,
               policy_action: np.ndarray | None = None, ood_distance: float = math.nan) -> dict[str, np.ndarray]:
    """The RTOT columns of one frame; no policy action (the operator drove) is zeros."""
    pa = np.zeros(n_actions, np.float32) if policy_action is None else policy_action
    return rtot_columns(np.array([intervention]), np.array([context]), pa, np.array([ood_distance], np.float64))


def context_flags(ds: LeRobotDataset) -> np.ndarray:
    """Per frame, in row order: was it the policy's, kept as context (no action target)?

    RTOT's own `takeover.context` where the dataset has it; else, in a LeRobot DAgger dataset, every frame
    its `intervention` flag gives to the policy (its autonomous segments are the context of the corrections
    that follow); else none (plain `lerobot-record` demonstrations are all the operator's)."""
    name = CONTEXT if CONTEXT in ds.features else INTERVENTION if INTERVENTION in ds.features else None
    if name is None:
        return np.zeros(ds.num_frames, bool)
    marked = flags(ds, name)
    return marked if name == CONTEXT else ~marked


def robot_dataset_features(robot: Robot, use_videos: bool = True) -> dict[str, dict]:
    """LeRobot's features for the robot's observations and actions, plus the RTOT columns.

    A robot that lists `environment_state_names` (the simulator with `env_state`) gets those scalars as
    `observation.environment_state` rather than in `observation.state`: LeRobot's policies read the two as
    separate inputs. (Stock `lerobot-record` knows only `observation.state` and puts them there.)"""
    env_names = list(getattr(robot, "environment_state_names", ()))
    obs = {k: v for k, v in robot.observation_features.items() if k not in env_names}
    features = hw_to_dataset_features(obs, "observation", use_video=use_videos)
    if env_names:
        features[OBS_ENV_STATE] = {"dtype": "float32", "shape": (len(env_names),), "names": env_names}
    return {**features, **hw_to_dataset_features(robot.action_features, "action", use_video=use_videos),
            **rtot_features(list(robot.action_features))}
