"""The observation embedding a LeRobot diffusion policy conditions its denoiser on (the paper's 1056-dim vector:
n_obs_steps × (image features + state)), for every frame of a dataset or for the live tick.

It is the policy's own computation (`lerobot_internals.global_conditioning`), run on inputs prepared the way the
policy prepares them (its saved preprocessor, cameras stacked in its order, the observation history it keeps), so
a detector sees exactly what the policy saw.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from lerobot.datasets import LeRobotDataset
from lerobot.utils.constants import OBS_IMAGES, OBS_STATE
from tqdm import tqdm

from ..datasets import DatasetRef
from ..datasets.frame_table import FrameTable
from ..lerobot_internals import global_conditioning, observation_queues, watch_plans
from .checkpoint import load_policy, policy_config

WHERE = ("episode_index", "frame_index", "timestamp")  # which frame each embedding is


class PolicyEmbedder:
    """Embeddings of a loaded diffusion policy (`policy` with its preprocessor `pre`); `load` reads a checkpoint."""

    def __init__(self, policy, pre) -> None:
        if policy.config.type != "diffusion":
            raise ValueError(f"a {policy.config.type!r} policy: embeddings are defined for diffusion policies")
        self.policy, self.pre, self.config = policy, pre, policy.config

    @classmethod
    def load(cls, path: str | Path, device: str = "cpu") -> PolicyEmbedder:
        policy, pre, _ = load_policy(policy_config(path), device)
        return cls(policy, pre)

    @torch.no_grad()
    def embed(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """(B, D) embeddings of a preprocessed batch with an observation history (B, n_obs_steps, ...)."""
        b = dict(batch)
        if self.config.image_features:
            b[OBS_IMAGES] = torch.stack([b[k] for k in self.config.image_features], dim=-4)
        return global_conditioning(self.policy, b)

    @property
    def reads(self) -> tuple:
        """What it reads of a dataset: its inputs and their history. Embedders that read alike share one pass."""
        return tuple(sorted(self.config.input_features)), tuple(self.config.observation_delta_indices)

    def dataset(self, repo_id: str, root: str | Path | None, episodes: list[int] | None = None) -> LeRobotDataset:
        """The dataset with the policy's observation history per frame (its inputs only, no other camera)."""
        ref = DatasetRef(repo_id, root)
        deltas = [i / ref.info().fps for i in self.config.observation_delta_indices]
        return ref.load(episodes=episodes, delta_timestamps={k: deltas for k in self.config.input_features})

    def embed_dataset(self, repo_id: str, root: str | Path | None, batch_size: int = 64,
                      episodes: list[int] | None = None, num_workers: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Embeddings of every frame (history padded at episode starts, as in training) and their
        `episode_index`."""
        (x,), frames = embed_dataset_under([self], repo_id, root, batch_size, episodes, num_workers)
        return x, frames["episode_index"]


class LiveEmbedding:
    """The embedding of the observation history the policy acts on, tick by tick (`rtot-record`'s live score),
    each observation encoded once. The conditioning is one block of features per step of the history; a block is
    kept with the observation it encodes (the very tensor in the policy's queue), so a tick encodes only the
    newest observation, and none where the policy has just planned: the plan's own conditioning is taken
    (`watch_plans`), each block with the queue's step it was computed from. At 96 px that halves the
    image-encoder passes of a two-step history between plans and skips them at plans."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy  # a LeRobot diffusion policy
        self._blocks: list[tuple[torch.Tensor, torch.Tensor]] = []  # (a step's state in the queue, its features)
        watch_plans(policy, self._seen)

    def _seen(self, cond: torch.Tensor, _chunk: Any) -> None:
        """A plan's conditioning, kept for the steps of the queue it was computed from: only the policy's own
        (one row per robot, each step's block opening with that step's state; a score's draws of several
        chunks per row are not)."""
        states = list(observation_queues(self.policy)[OBS_STATE])
        if not states or cond.shape[0] != len(states[-1]):
            return
        blocks = cond.view(len(cond), len(states), -1).unbind(1)
        if all(torch.equal(f[:, :s.shape[-1]], s) for s, f in zip(states, blocks, strict=True)):
            self._blocks = list(zip(states, blocks, strict=True))

    @torch.no_grad()
    def __call__(self) -> np.ndarray:
        """(B, D) for the batch the policy acts for ((D,) for one robot): what it conditions on if it plans now."""
        queues = {k: list(q) for k, q in observation_queues(self.policy).items() if k != "action" and len(q)}
        states = queues[OBS_STATE]
        known = {id(s): f for s, f in self._blocks if any(s is q for q in states)}
        missing = [i for i, s in enumerate(states) if id(s) not in known]
        if missing:  # the steps not yet encoded, as one history of len(missing) steps
            new = global_conditioning(self.policy, {k: torch.stack([q[i] for i in missing], dim=1)
                                                    for k, q in queues.items()})
            known |= {id(states[i]): f for i, f in zip(missing, new.view(len(new), len(missing), -1).unbind(1),
                                                       strict=True)}
        self._blocks = [(s, known[id(s)]) for s in states]
        x = torch.cat([f for _, f in self._blocks], dim=-1).cpu().numpy()
        return x[0] if len(x) == 1 else x


def embed_dataset_under(embedders: Sequence[PolicyEmbedder], repo_id: str, root: str | Path | None,
                        batch_size: int = 64, episodes: list[int] | None = None, num_workers: int = 0,
                        from_memory: bool = True) -> tuple[list[np.ndarray], dict[str, np.ndarray]]:
    """Every frame's embedding under each of `embedders` (which must read alike), and which frame each is
    (`episode_index`, `frame_index`, `timestamp`): the frames read and their videos decoded once for all. A
    dataset without cameras is read from memory (`from_memory`; LeRobot's items, 7 ms a frame through Arrow).

    The conditioning is the per-step features (state, each camera's encoding) of every step of the history,
    concatenated: each frame is encoded once, as a history of one step, and a frame's embedding is put together
    from its history's steps, padded at the episode's start as LeRobot pads it. With two steps of history that
    encodes (and decodes) each image once instead of twice."""
    if len({e.reads for e in embedders}) != 1:
        raise ValueError("these policies read different inputs or histories: embed each on its own")
    ds = DatasetRef(repo_id, root).load(episodes=episodes)  # each frame alone
    frames = FrameTable(ds) if from_memory and FrameTable.fits(ds) else ds
    loader = torch.utils.data.DataLoader(frames, batch_size=batch_size, shuffle=False, num_workers=num_workers)
    steps, where = [[] for _ in embedders], {k: [] for k in WHERE}
    keys = embedders[0].config.input_features
    for batch in tqdm(loader, desc=f"embedding {repo_id}", unit="batch"):
        for k, v in where.items():
            v.append(batch[k].numpy())
        for xs, embedder in zip(steps, embedders, strict=True):
            step = embedder.pre({k: batch[k] for k in keys})
            xs.append(embedder.embed({k: step[k].unsqueeze(1) for k in keys}).cpu().numpy())
    where = {k: np.concatenate(v) for k, v in where.items()}
    rows = history_rows(where["episode_index"], embedders[0].config.observation_delta_indices)
    return [np.concatenate(xs)[rows].reshape(len(rows), -1) for xs in steps], where


def history_rows(episode_index: np.ndarray, deltas: Sequence[int]) -> np.ndarray:
    """(frames, steps): the rows of each frame's history, for frames in dataset order (an episode's contiguous),
    clamped to the frame's episode as LeRobot clamps a delta-timestamp window (its first frame repeated)."""
    starts = np.r_[0, np.flatnonzero(np.diff(episode_index)) + 1]
    ends = np.r_[starts[1:], len(episode_index)]
    first, last = (np.repeat(b, ends - starts)[:, None] for b in (starts, ends - 1))
    return np.clip(np.arange(len(episode_index))[:, None] + np.asarray(deltas)[None, :], first, last)
