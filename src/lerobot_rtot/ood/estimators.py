"""Location and covariance of in-distribution embeddings, by name: the choice is saved with a fitted model.

- `mcd`: deterministic MCD (`mcd.py`), robust to the failures mixed into training data; needs n > d
- `sklearn_mcd`: scikit-learn's `MinCovDet` (the paper's), for small d only (it does not finish at d ≈ 1000)
- `empirical`: sample covariance + `ridge` on the diagonal
- `oas`, `ledoit_wolf`: scikit-learn's shrinkage estimators, for n ≲ d or when speed matters
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from sklearn.covariance import OAS, LedoitWolf, MinCovDet

from ..choices import check_choice
from .mcd import det_mcd

Fit = Callable[[np.ndarray, float], tuple[np.ndarray, np.ndarray]]


def _mcd(x: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    r = det_mcd(x, ridge=ridge or None)
    return r.location_, r.covariance_


def _sklearn_mcd(x: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    m = MinCovDet(random_state=0).fit(x)
    return m.location_, m.covariance_ + ridge * np.eye(x.shape[1])


def _empirical(x: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
    location = x.mean(axis=0)
    c = x - location
    return location, c.T @ c / len(x) + ridge * np.eye(x.shape[1])


def _shrunk(cls) -> Fit:
    def fit(x: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray]:
        m = cls().fit(x)
        return m.location_, m.covariance_ + ridge * np.eye(x.shape[1])
    return fit


ESTIMATORS: dict[str, Fit] = {"mcd": _mcd, "sklearn_mcd": _sklearn_mcd, "empirical": _empirical,
                              "oas": _shrunk(OAS), "ledoit_wolf": _shrunk(LedoitWolf)}


def fit_location_covariance(x: np.ndarray, estimator: str, ridge: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    check_choice("estimator", estimator, ESTIMATORS)
    x = np.asarray(x, np.float64)
    if x.ndim != 2 or len(x) < 2:
        raise ValueError(f"fit on a 2-D array of at least 2 embeddings, got shape {x.shape}")
    return ESTIMATORS[estimator](x, ridge)
