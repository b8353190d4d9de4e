"""Failure scores from the diffusion policy itself, beside the Mahalanobis distance.

Both read the denoiser's conditioning, the embedding every detector scores, so they sit behind the same seam
(`Detector.distance`) and are calibrated, saved and loaded like any other kind; they score with the policy's own
U-Net, which the runner or the analysis hands them (`bind`): a saved one holds no weights, only the path of the
policy it was calibrated for.

- `denoising_loss` (Diff-DAgger's signal): the policy samples `samples` action chunks for the frame, each is
  noised again at a few fixed noise levels, and the score is the U-Net's mean squared error in predicting what
  it must (the noise, or the chunk: the policy's `prediction_type`). No expert action exists at run time, so the
  targets are the policy's own chunks: where it knows the conditioning its denoiser agrees with what it samples.
- `chunk_spread`: the mean standard deviation across those chunks, in normalized action units: how much the
  policy's own choices for the frame disagree (a multi-modal frame spreads too; Diff-DAgger's case against it).
- `plan_loss`: the denoising loss of one chunk. Live, it is the chunk the policy has just planned for the same
  conditioning (`watch_plans`), so the score costs one U-Net call per plan instead of `samples` more plans;
  offline (calibration, analysis) one chunk is sampled, as the policy would.

A score costs `samples` plans of the policy (`plan_loss` live: none), so it is taken where the policy plans
(`stride`: every `n_action_steps` frames), not every frame. Every draw is seeded (`seed`): the same frames in
the same batches score the same (the sampler draws its step noise for a whole batch at once, so a frame's draw
depends on its batch; either is an estimate from `samples` chunks).
"""

from __future__ import annotations

import hashlib
import json
import weakref
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from ..lerobot_internals import denoiser, watch_plans
from .detector import META, PolicyBoundDetector, register
from .learned_risk import LearnedRiskDetector
from .policy_features import FEATURE_DETECTORS

OUTPUTS = ("denoising_loss", "chunk_spread")  # what a scorer computes from one set of chunks


@dataclass
class PolicyScorer:
    """Both scores of a batch of conditionings from one set of sampled chunks (`policy`: a LeRobot diffusion
    policy; `noise_levels`: fractions of its training timesteps). With one sample the chunk is the policy's own
    plan where it has just planned for the same conditionings (the spread of one chunk is undefined: NaN)."""

    policy: Any
    samples: int = 4
    noise_levels: tuple[float, ...] = (0.1, 0.3, 0.6)
    seed: int = 0
    _last: tuple[bytes, dict[str, np.ndarray]] | None = field(default=None, init=False, repr=False)
    _plan: tuple[torch.Tensor, torch.Tensor] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if self.samples < 1:
            raise ValueError(f"samples={self.samples}: score at least one chunk")
        if not self.noise_levels or not all(0 <= level <= 1 for level in self.noise_levels):
            raise ValueError(f"noise_levels={self.noise_levels}: give fractions of the training timesteps in [0, 1]")
        if self.samples == 1:
            watch_plans(self.policy, self._planned)

    def _planned(self, cond: torch.Tensor, chunk: torch.Tensor) -> None:
        self._plan = cond, chunk

    def _chunks(self, cond_k: torch.Tensor, prior_shape: tuple[int, int, int], g: torch.Generator) -> torch.Tensor:
        """(B * samples, horizon, action_dim) for `cond_k` (each conditioning repeated `samples` times): the
        policy's last plan where it was for these conditionings, else sampled from a seeded prior."""
        plan = self._plan
        if self.samples == 1 and plan is not None and plan[0].shape == cond_k.shape and torch.equal(plan[0], cond_k):
            return plan[1]
        prior = torch.randn(prior_shape, generator=g, device=cond_k.device, dtype=cond_k.dtype)
        return denoiser(self.policy).conditional_sample(len(cond_k), global_cond=cond_k,
                                                        noise=prior.repeat(len(cond_k) // self.samples, 1, 1),
                                                        generator=g)

    @torch.no_grad()
    def scores(self, cond: torch.Tensor) -> dict[str, torch.Tensor]:
        """(B,) per score of `cond` (B, D)."""
        model = denoiser(self.policy)
        b, k, n_levels = len(cond), self.samples, len(self.noise_levels)
        horizon, action_dim = model.config.horizon, model.config.action_feature.shape[0]
        g = torch.Generator(device=cond.device).manual_seed(self.seed)
        cond_k = cond.repeat_interleave(k, 0)
        chunks = self._chunks(cond_k, (k, horizon, action_dim), g)
        steps = model.noise_scheduler.config.num_train_timesteps
        t = torch.tensor([round(level * (steps - 1)) for level in self.noise_levels], device=cond.device)
        eps = torch.randn((n_levels, horizon, action_dim), generator=g, device=cond.device, dtype=cond.dtype)
        clean = chunks.repeat_interleave(n_levels, 0)
        noise, t = eps.repeat(b * k, 1, 1), t.repeat(b * k)
        pred = model.unet(model.noise_scheduler.add_noise(clean, noise, t), t,
                          global_cond=cond_k.repeat_interleave(n_levels, 0))
        target = noise if model.config.prediction_type == "epsilon" else clean
        loss = (pred - target).pow(2).mean(dim=(1, 2)).view(b, k * n_levels).mean(1)
        spread = (chunks.view(b, k, horizon, action_dim).std(dim=1).mean(dim=(1, 2)) if k > 1
                  else torch.full((b,), float("nan"), device=cond.device))
        return {"denoising_loss": loss, "chunk_spread": spread}

    def score_array(self, x: np.ndarray, batch_size: int = 256) -> dict[str, np.ndarray]:
        """Both scores of each row of `x`, `batch_size` rows per policy call. The last array's scores are kept:
        the two detectors of one policy score the same frames from one sampling."""
        x = np.ascontiguousarray(x, np.float32)
        key = hashlib.blake2b(x.tobytes() + str(x.shape).encode(), digest_size=16).digest()
        if self._last is None or self._last[0] != key:
            device = next(self.policy.parameters()).device
            parts = [self.scores(torch.as_tensor(x[i:i + batch_size], device=device))
                     for i in range(0, len(x), batch_size)]
            self._last = key, {s: np.concatenate([p[s].double().cpu().numpy() for p in parts]) for s in OUTPUTS}
        return self._last[1]


_SHARED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # policy -> {settings: its scorer}


def shared_scorer(policy: Any, samples: int, noise_levels: tuple[float, ...], seed: int) -> PolicyScorer:
    """One scorer per (policy, settings), so that every score of a policy reuses one sampling."""
    return _SHARED.setdefault(policy, {}).setdefault((samples, noise_levels, seed),
                                                     PolicyScorer(policy, samples, noise_levels, seed))


@dataclass
class PolicyScoreDetector(PolicyBoundDetector):
    """One of the policy's own scores as a detector (`kind`: which; `reads`: the scorer's output it is);
    `bind` it to its policy before scoring."""

    kind: ClassVar[str]
    reads: ClassVar[str]
    policy_path: str  # the policy it was calibrated for (a saved detector holds no weights)
    embedding_dim: int
    stride: int = 1  # frames between scores: the policy's n_action_steps, where it plans
    samples: int = 4
    noise_levels: tuple[float, ...] = (0.1, 0.3, 0.6)
    seed: int = 0
    threshold: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    _scorer: PolicyScorer | None = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def for_policy(cls, policy: Any, policy_path: str, embedding_dim: int, **kw: Any) -> PolicyScoreDetector:
        """A detector bound to `policy`, scoring where it plans."""
        det = cls(str(policy_path), embedding_dim, stride=policy.config.n_action_steps, **kw)
        det.bind(policy)
        return det

    def bind(self, policy: Any) -> None:
        self._scorer = shared_scorer(policy, self.samples, tuple(self.noise_levels), self.seed)

    @property
    def bound(self) -> bool:
        return self._scorer is not None

    def score_rows(self, x: np.ndarray) -> np.ndarray:
        return self._scorer.score_array(x)[self.reads]

    def save(self, path: Path) -> Path:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        meta = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        (path / META).write_text(json.dumps({"kind": self.kind, **meta}, indent=2, default=str))
        return path

    @classmethod
    def load(cls, path: Path) -> PolicyScoreDetector:
        meta = json.loads((Path(path) / META).read_text())
        meta.pop("kind", None)
        return cls(**{**meta, "noise_levels": tuple(meta["noise_levels"])})


@register
@dataclass
class DenoisingLossDetector(PolicyScoreDetector):
    kind: ClassVar[str] = "denoising_loss"
    reads: ClassVar[str] = "denoising_loss"


@register
@dataclass
class ChunkSpreadDetector(PolicyScoreDetector):
    kind: ClassVar[str] = "chunk_spread"
    reads: ClassVar[str] = "chunk_spread"

    def __post_init__(self) -> None:
        if self.samples < 2:
            raise ValueError(f"samples={self.samples}: the spread of the sampled chunks needs at least 2")


@register
@dataclass
class PlanLossDetector(PolicyScoreDetector):
    kind: ClassVar[str] = "plan_loss"
    reads: ClassVar[str] = "denoising_loss"
    samples: int = 1  # the chunk the policy plans (live), or one sampled as it would (offline)


POLICY_DETECTORS: dict[str, type[PolicyScoreDetector]] = {
    c.kind: c for c in (DenoisingLossDetector, ChunkSpreadDetector, PlanLossDetector)}
# every score that reads the policy: its own failure scores, the distance in its U-Net's features, and the risk
# learned from its own rollouts
SCORES = (*POLICY_DETECTORS, *FEATURE_DETECTORS, LearnedRiskDetector.kind)
# the frames a score is calibrated on (`ood.analysis.fit_detectors`): the held-out training episodes', or the
# frames where the policy plans in every training episode
CALIBRATIONS = ("held_out", "plans")
