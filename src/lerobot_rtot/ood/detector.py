"""What every out-of-distribution detector is to the rest of the package: a score per embedding (higher: farther
from the policy's training data), a threshold calibrated on held-out training frames, and a folder it saves to and
loads from by its `kind`. The runner's live score, the recorder's alert, the evaluations and Algorithm 1 use this
alone; a new score is a `Detector` subclass in `ood/`, registered with `@register`.
"""

from __future__ import annotations

import json
import logging
import math
from abc import ABC, abstractmethod
from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

logger = logging.getLogger(__name__)
META = "detector.json"


class Detector(ABC):
    kind: ClassVar[str]  # what its saved folder says it is (`load_detector` picks the class by it)
    threshold: float  # score above which a frame counts as out of distribution
    info: dict[str, Any]  # provenance: policy, dataset, n, calibration
    stride: int = 1  # frames between scores: a score that runs the policy is taken only where the policy plans
    alarm: ClassVar[str] = "the policy is off its training data"  # what a score over its threshold says

    @property
    @abstractmethod
    def dim(self) -> int:
        """The embedding size it scores."""

    @abstractmethod
    def distance(self, x: np.ndarray) -> np.ndarray | float:
        """The score of each row of `x`, or of one vector (a float: the live loop's case)."""

    @abstractmethod
    def save(self, path: Path) -> Path:
        """Write the folder `load_detector` reads; its `detector.json` names the `kind`."""

    @classmethod
    @abstractmethod
    def load(cls, path: Path) -> Detector: ...

    def bind(self, policy: Any) -> None:
        """Take the policy whose frames it scores: the kinds that score with the policy itself need it (the
        runner and the analysis call this); an embedding-only kind ignores it."""

    def calibrate(self, held_out: np.ndarray, alpha: float = 0.05) -> float:
        """Split-conformal threshold: a fresh in-distribution frame exceeds it with probability ≤ alpha."""
        return self.calibrate_on_scores(self.distance(held_out), alpha)

    def calibrate_on_scores(self, scores: np.ndarray, alpha: float = 0.05) -> float:
        """`calibrate` on scores already taken (e.g. out of fold, by detectors fitted without those frames)."""
        d = np.sort(np.asarray(scores))
        k = int(np.ceil((len(d) + 1) * (1 - alpha))) - 1
        if k >= len(d):
            logger.warning("%d held-out frames cannot bound a %.0f%% false-alarm rate (needs >= %d): threshold is "
                           "infinite, no alerts", len(d), 100 * alpha, math.ceil(1 / alpha) - 1)
        self.threshold = float(d[k]) if k < len(d) else float("inf")
        self.info["calibration"] = {"alpha": alpha, "n": len(d)}
        return self.threshold

    def check_dim(self, x: np.ndarray) -> None:
        if x.shape[-1] != self.dim:
            raise ValueError(f"embeddings of {x.shape[-1]} values for a detector fitted on {self.dim}: was it fitted "
                             "for this policy?")


class ArrayDetector(Detector):
    """A dataclass detector saved as its array fields (`arrays`, in detector.npz) and its other fields (in
    detector.json, beside its `kind`)."""

    arrays: ClassVar[tuple[str, ...]]

    def save(self, path: Path) -> Path:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        np.savez(path / "detector.npz", **{k: getattr(self, k) for k in self.arrays})
        meta = {k: v for k, v in asdict(self).items() if k not in self.arrays}
        (path / META).write_text(json.dumps({"kind": self.kind, **meta}, indent=2, default=str))
        return path

    @classmethod
    def load(cls, path: Path) -> ArrayDetector:
        arrays = np.load(Path(path) / "detector.npz")
        meta = json.loads((Path(path) / META).read_text())
        meta.pop("kind", None)
        return cls(**{k: arrays[k] for k in cls.arrays}, **meta)


class PolicyBoundDetector(Detector):
    """A detector that scores with the policy itself (its U-Net), which `bind` hands it: a saved one names the
    policy it was fitted for (`policy_path`), holds no weights, and scores once bound again."""

    policy_path: str
    embedding_dim: int

    @property
    def dim(self) -> int:
        return self.embedding_dim

    @property
    @abstractmethod
    def bound(self) -> bool:
        """Whether `bind` has given it its policy."""

    @abstractmethod
    def score_rows(self, x: np.ndarray) -> np.ndarray:
        """The score of each row of `x` (2-D, float32), with its policy."""

    def distance(self, x: np.ndarray) -> np.ndarray | float:
        if not self.bound:
            raise RuntimeError(f"a {self.kind} detector scores with its policy ({self.policy_path}): bind it first "
                               "(PolicyRunner.attach_detector does)")
        x = np.asarray(x, np.float32)
        self.check_dim(x)
        d = self.score_rows(np.atleast_2d(x))
        return float(d[0]) if x.ndim == 1 else d


DETECTORS: dict[str, type[Detector]] = {}


def register[D: type[Detector]](cls: D) -> D:
    DETECTORS[cls.kind] = cls
    return cls


def load_detector(path: Path) -> Detector:
    """The detector saved in `path`, of whatever kind it is (folders written before kinds: Mahalanobis)."""
    from . import learned_risk, mahalanobis, policy_features, policy_scores  # noqa: F401  the kinds register

    path = Path(path)
    if not (path / META).exists():
        raise FileNotFoundError(f"{path} holds no detector ({META} is missing): pass the folder rtot-ood wrote "
                                "under <output_dir>/detectors/")
    kind = json.loads((path / META).read_text()).get("kind", "mahalanobis")
    if kind not in DETECTORS:
        raise ValueError(f"{path} holds a {kind!r} detector; known kinds: {sorted(DETECTORS)}")
    return DETECTORS[kind].load(path)
