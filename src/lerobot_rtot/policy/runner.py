"""A LeRobot policy checkpoint as a controller: observation frame in, robot action out.

Loading checks the checkpoint against the robot's dataset features first, so a mismatch fails before the
robot moves, with the flag that fixes it.
"""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.utils import make_robot_action, prepare_observation_for_inference

from ..ood.detector import Detector
from ..threads import loop_threads
from .checkpoint import load_policy, policy_config
from .embeddings import LiveEmbedding


def check_policy_features(cfg: PreTrainedConfig, ds_features: dict[str, dict]) -> None:
    """Raise if the policy's inputs or outputs are not what the robot's dataset features provide."""
    problems = []
    for key, feat in cfg.input_features.items():
        if key not in ds_features:
            problems.append(f"the policy reads {key!r}, which the robot does not provide "
                            f"(it has {sorted(k for k in ds_features if k.startswith('observation'))})")
        elif tuple(ds_features[key]["shape"]) != tuple(feat.shape) and not key.startswith("observation.images"):
            problems.append(f"{key!r} has shape {tuple(ds_features[key]['shape'])} on the robot but "
                            f"{tuple(feat.shape)} in the policy")
        elif key.startswith("observation.images") and tuple(ds_features[key]["shape"]) != (
                feat.shape[1], feat.shape[2], feat.shape[0]):
            problems.append(f"camera {key!r} is {tuple(ds_features[key]['shape'][:2])} px on the robot but the "
                            f"policy was trained on {tuple(feat.shape[1:])} (set the robot's image size)")
    action = cfg.output_features.get("action")
    if action is not None and tuple(action.shape) != tuple(ds_features["action"]["shape"]):
        problems.append(f"the policy outputs {tuple(action.shape)} actions, the robot takes "
                        f"{tuple(ds_features['action']['shape'])}")
    if problems:
        raise ValueError("the policy does not fit this robot: " + "; ".join(problems)
                         + ". Pass a --policy.path trained on this robot's features, or match --robot.* to it.")


class PolicyRunner:
    def __init__(self, path: str | Path, ds_features: dict[str, dict], device: str = "cpu",
                 task: str | None = None, robot_type: str | None = None, noise_seed: int | None = None) -> None:
        cfg = policy_config(path)
        check_policy_features(cfg, ds_features)
        if torch.device(device).type == "cpu":
            torch.set_num_threads(loop_threads())
        self.policy, self.pre, self.post = load_policy(cfg, device)
        self.ds_features, self.device = ds_features, torch.device(device)
        self.task, self.robot_type = task, robot_type
        self.use_amp = bool(getattr(cfg, "use_amp", False))
        self.noise_seed = noise_seed
        self._episode, self._calls, self._ticks = 0, 0, 0

        self.detector: Detector | None = None
        self.ood_distances = np.full(1, np.nan)  # per batch row, of the last observations the policy acted on

    @property
    def ood_distance(self) -> float:
        """The live loop's case: one robot."""
        return float(self.ood_distances[0])

    def start_episode(self, key: int) -> None:
        """Seed this episode's sampling noise from `key` (e.g. its trial's seed), with `noise_seed` set."""
        self._episode, self._calls = key, 0

    def _seed_noise(self) -> None:
        """A diffusion policy samples its chunks from torch's global generator. Seeded from (noise_seed, episode,
        call), the noise of a trial at a tick is the same for every policy run on it in the same batch position:
        an evaluation repeats, and two policies compared on the same trials meet the same noise (common random
        numbers), so a paired difference is paired in the sampling noise too."""
        if self.noise_seed is not None:
            torch.manual_seed(((self.noise_seed * 1_000_003 + self._episode) * 100_003 + self._calls) % 2**63)
            self._calls += 1

    def attach_detector(self, detector: Detector) -> None:
        """Score the observations the policy acts on (its own embedding, the paper's signal): every one, or every
        `detector.stride`-th since `reset` (a score that runs the policy, where it plans), holding it between."""
        self._embedding = LiveEmbedding(self.policy)
        detector.bind(self.policy)
        self.detector = detector

    def act(self, obs_frame: dict[str, np.ndarray]) -> dict[str, float]:
        return self.act_batch([obs_frame])[0]

    @torch.inference_mode()
    def act_batch(self, obs_frames: list[dict[str, np.ndarray]]) -> list[dict[str, float]]:
        """One policy call for several robots in lockstep (LeRobot's `predict_action`, batched as
        `lerobot-eval` batches its vector of envs): the batch size must stay the same until `reset`."""
        rows = [prepare_observation_for_inference(dict(f), self.device) for f in obs_frames]
        batch = {k: torch.cat([r[k] for r in rows]) for k, v in rows[0].items() if isinstance(v, torch.Tensor)}
        batch |= {"task": [self.task or ""] * len(rows), "robot_type": [self.robot_type or ""] * len(rows)}
        self._seed_noise()
        amp = torch.autocast(self.device.type) if self.device.type == "cuda" and self.use_amp else nullcontext()
        with amp:
            actions = self.post(self.policy.select_action(self.pre(batch))).cpu()
        if self.detector is None:
            self.ood_distances = np.full(len(rows), np.nan)
        elif self._ticks % self.detector.stride == 0:
            self.ood_distances = np.atleast_1d(self.detector.distance(self._embedding()))
        self._ticks += 1
        return [make_robot_action(a[None], self.ds_features) for a in actions]

    def reset(self) -> None:
        """Forget observation history and queued actions: after a takeover no stale chunk is replayed."""
        self._ticks = 0
        self.policy.reset()
        self.pre.reset()
        self.post.reset()
