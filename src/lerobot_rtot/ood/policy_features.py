"""The Mahalanobis distance in the diffusion policy's own feature space, beside the one on its conditioning.

In the state lane the conditioning is the normalized state history (no learned encoder), so a distance on it is
a distance in raw state. `unet_mid` measures instead what the policy's U-Net makes of the conditioning: the
activation after its mid modules (its narrowest layer, every down block's FiLM modulation by the conditioning
behind it), averaged over the chunk's steps, for one fixed noise chunk at the last training timestep (pure noise,
where the policy's sampler starts every plan; drawn once from `seed`, so that the features are a function of the
conditioning alone). A location and covariance is fitted on the training frames' features and the threshold
calibrated on held-out ones, as for the conditioning; the covariance is shrunk (`oas`): the features lie close to
a surface of the conditioning's dimension, fewer than the channels, whose thin directions a sample or robust
covariance blows up (a 2-dim conditioning's 32 channels: in-distribution distances of 10^4 and more). What the
U-Net does not tell apart, neither do its features: it reads the conditioning through a Mish, which takes inputs
far below zero to near zero, so a state far below its normalized range looks to it like one mid-range. The
features need the policy (`bind`); a saved detector holds the fitted model and the path of the policy it was
fitted for, no weights.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from ..lerobot_internals import denoiser, mid_block_features
from .detector import META, PolicyBoundDetector, register
from .mahalanobis import MahalanobisDetector

FEATURES = "features"  # the subfolder the fitted model of the features is saved in


@torch.no_grad()
def unet_mid_features(policy: Any, cond: np.ndarray, seed: int = 0, batch_size: int = 256) -> np.ndarray:
    """(B, channels) of the conditionings `cond` (B, D): the U-Net's mid-block activation, mean over steps."""
    model = denoiser(policy)
    device = next(model.parameters()).device
    g = torch.Generator(device=device).manual_seed(seed)
    noise = torch.randn((1, model.config.horizon, model.config.action_feature.shape[0]), generator=g, device=device)
    first = model.noise_scheduler.config.num_train_timesteps - 1
    out = []
    for i in range(0, len(cond), batch_size):
        c = torch.as_tensor(np.ascontiguousarray(cond[i:i + batch_size], np.float32), device=device)
        t = torch.full((len(c),), first, device=device, dtype=torch.long)
        out.append(mid_block_features(policy, noise.expand(len(c), -1, -1), t, c).mean(-1).cpu().numpy())
    return np.concatenate(out).astype(np.float64)


@register
@dataclass
class UnetMidDetector(PolicyBoundDetector):
    kind: ClassVar[str] = "unet_mid"
    policy_path: str  # the policy it was fitted for
    embedding_dim: int
    model: MahalanobisDetector  # on the features
    seed: int = 0
    threshold: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)
    _policy: Any = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def fit(cls, policy: Any, policy_path: str, x: np.ndarray, estimator: str = "oas", ridge: float = 0.0,
            seed: int = 0, info: dict[str, Any] | None = None) -> UnetMidDetector:
        """Fitted on the features of the training conditionings `x`, bound to `policy`; `info`: provenance."""
        model = MahalanobisDetector.fit(unet_mid_features(policy, x, seed), estimator, ridge, **(info or {}))
        det = cls(str(policy_path), x.shape[1], model, seed, info={**model.info, "estimator": estimator})
        det.bind(policy)
        return det

    def bind(self, policy: Any) -> None:
        self._policy = policy

    @property
    def bound(self) -> bool:
        return self._policy is not None

    def score_rows(self, x: np.ndarray) -> np.ndarray:
        return self.model.distance(unet_mid_features(self._policy, x, self.seed))

    def save(self, path: Path) -> Path:
        path = Path(path)
        self.model.save(path / FEATURES)
        meta = {"kind": self.kind, "policy_path": self.policy_path, "embedding_dim": self.embedding_dim,
                "seed": self.seed, "threshold": self.threshold, "info": self.info}
        (path / META).write_text(json.dumps(meta, indent=2, default=str))
        return path

    @classmethod
    def load(cls, path: Path) -> UnetMidDetector:
        meta = json.loads((Path(path) / META).read_text())
        meta.pop("kind", None)
        return cls(model=MahalanobisDetector.load(Path(path) / FEATURES), **meta)


FEATURE_DETECTORS: dict[str, type[UnetMidDetector]] = {UnetMidDetector.kind: UnetMidDetector}
