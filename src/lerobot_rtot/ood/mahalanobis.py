"""A fitted Mahalanobis model of a policy's in-distribution embeddings: distances, a calibrated threshold,
and a file that says how it was made.

Scoring whitens once: with Σ = L Lᵀ, d(x) = ‖L⁻¹(x − μ)‖, one matrix-vector product per frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from scipy import linalg

from .detector import ArrayDetector, register
from .estimators import fit_location_covariance


@register
@dataclass
class MahalanobisDetector(ArrayDetector):
    kind: ClassVar[str] = "mahalanobis"
    arrays: ClassVar[tuple[str, ...]] = ("location", "whitener")
    location: np.ndarray
    whitener: np.ndarray  # L⁻¹, lower triangular
    estimator: str
    ridge: float = 0.0
    threshold: float = float("nan")  # distance above which a frame counts as out of distribution
    info: dict[str, Any] = field(default_factory=dict)  # provenance: policy, dataset, n, calibration

    def __post_init__(self) -> None:
        # scoring runs in float32: half the memory traffic of the d × d product, distances to ~1e-6
        self._location32 = np.asarray(self.location, np.float32)
        self._whitener32 = np.ascontiguousarray(self.whitener, np.float32)

    @classmethod
    def fit(cls, x: np.ndarray, estimator: str = "mcd", ridge: float = 0.0, **info: Any) -> MahalanobisDetector:
        location, cov = fit_location_covariance(x, estimator, ridge)
        try:
            chol = linalg.cholesky(cov, lower=True)
        except linalg.LinAlgError as e:
            raise ValueError(f"the {estimator} covariance of these {x.shape[0]} × {x.shape[1]} embeddings is singular; "
                             "pass ridge > 0 or use a shrinkage estimator ('oas', 'ledoit_wolf')") from e
        whitener = linalg.solve_triangular(chol, np.eye(len(chol)), lower=True)
        return cls(location, whitener, estimator, ridge, info={"n": int(x.shape[0]), "d": int(x.shape[1]), **info})

    @property
    def dim(self) -> int:
        return len(self.location)

    def distance(self, x: np.ndarray) -> np.ndarray | float:
        """Mahalanobis distance of each row of `x`, or of one vector (a float: the live loop's case)."""
        x = np.asarray(x, np.float32)
        self.check_dim(x)
        if x.ndim == 1:  # a row-major matrix-vector product: the fastest form of the per-tick case
            y = self._whitener32 @ (x - self._location32)
            return float(np.sqrt(np.dot(y, y)))
        y = (x - self._location32) @ self._whitener32.T
        return np.sqrt(np.einsum("ij,ij->i", y, y).astype(np.float64))
