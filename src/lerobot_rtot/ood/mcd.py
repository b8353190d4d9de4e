"""Minimum Covariance Determinant that finishes at the paper's scale (d ≈ 1000, n ≈ 20 000).

scikit-learn's `MinCovDet` runs FastMCD: hundreds of random starts on subsets of ~300 samples, whose covariance
is singular above ~300 dimensions. This is DetMCD (Hubert, Rousseeuw & Verdonck 2012, "A deterministic
algorithm for robust location and scatter", JCGS 21(3)): a few deterministic robust starts computed from the
robustly standardized data, then concentration steps (C-steps) on all the data, keeping the h-subset of
smallest covariance determinant. The raw estimate gets scikit-learn's consistency correction and
reweighting, so the result reads like `MinCovDet`'s (`location_`, `covariance_`, `support_`, `dist_`, `raw_*`).

Costs are O(n d²) per C-step (BLAS), in float32 while searching and float64 for the final estimates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg
from scipy.stats import chi2, norm, rankdata


@dataclass
class MCDResult:
    location_: np.ndarray
    covariance_: np.ndarray
    support_: np.ndarray  # bool[n]: the reweighted support
    dist_: np.ndarray  # squared Mahalanobis distances of the fitted data
    raw_location_: np.ndarray
    raw_covariance_: np.ndarray
    raw_support_: np.ndarray
    n_csteps: int


def support_size(n: int, d: int, support_fraction: float | None) -> int:
    """scikit-learn's h: ceil((n + d + 1) / 2) by default."""
    if support_fraction is None:
        return int(np.ceil(0.5 * (n + d + 1)))
    return int(np.ceil(support_fraction * n))


def _robust_scale(z: np.ndarray) -> np.ndarray:
    """Per-column MAD (consistent at the normal); columns without spread get their std, or 1."""
    mad = 1.4826 * np.median(np.abs(z - np.median(z, axis=0)), axis=0)
    std = z.std(axis=0)
    return np.where(mad > 1e-12, mad, np.where(std > 1e-12, std, 1.0))


def _corr(y: np.ndarray) -> np.ndarray:
    y = y - y.mean(axis=0)
    c = y.T @ y
    s = np.sqrt(np.clip(np.diag(c), 1e-300, None))
    return c / np.outer(s, s)


def _starts(z: np.ndarray) -> list[np.ndarray]:
    """DetMCD's robust scatter estimates of standardized data (tanh, Spearman, normal scores, spatial sign,
    the half of the points nearest the median)."""
    n = len(z)
    ranks = rankdata(z, axis=0)
    out = [_corr(np.tanh(z)), _corr(ranks), _corr(norm.ppf((ranks - 1 / 3) / (n + 1 / 3)))]
    norms = np.linalg.norm(z, axis=1, keepdims=True)
    k = z / np.where(norms > 0, norms, 1.0)
    out.append(k.T @ k / n)
    nearest = np.argsort(norms[:, 0])[: (n + 1) // 2]
    out.append(np.cov(z[nearest], rowvar=False))
    return out


def _subset_from_scatter(z: np.ndarray, s: np.ndarray, h: int) -> np.ndarray:
    """DetMCD step 2: eigenvectors of the start, robust scales along them, the h points nearest the robust
    center under that scatter."""
    _, vecs = np.linalg.eigh(s.astype(np.float64))
    b = z @ vecs
    scale = _robust_scale(b)
    center = np.median(b, axis=0)
    d2 = (((b - center) / scale) ** 2).sum(axis=1)
    return np.argpartition(d2, h - 1)[:h]


def _mahalanobis2(x: np.ndarray, location: np.ndarray, chol: np.ndarray) -> np.ndarray:
    y = linalg.solve_triangular(chol, (x - location).T, lower=True, check_finite=False)
    return np.einsum("ij,ij->j", y, y)


def _fit_subset(x: np.ndarray, idx: np.ndarray, ridge: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Mean, (biased, as scikit-learn's) covariance, its Cholesky factor and log-determinant on x[idx]."""
    xs = x[idx]
    location = xs.mean(axis=0)
    centered = xs - location
    cov = centered.T @ centered / len(idx)
    if ridge:
        cov[np.diag_indices_from(cov)] += ridge
    try:
        chol = linalg.cholesky(cov, lower=True, check_finite=False)
    except linalg.LinAlgError:
        if cov.dtype == np.float64:
            raise
        # float32 rounding (~eps × the largest variance) can exceed a small ridge on heavy-tailed,
        # rank-deficient data: this subset in float64
        return _fit_subset(x[idx].astype(np.float64), np.arange(len(idx)), ridge)
    return location, cov, chol, 2.0 * float(np.log(np.diag(chol)).sum())


def _csteps(x: np.ndarray, idx: np.ndarray, h: int, steps: int, ridge: float) -> tuple[np.ndarray, float, int]:
    """Concentrate: refit on the h points nearest the current fit until the determinant stops falling."""
    best_logdet, done = np.inf, 0
    for done in range(1, steps + 1):
        location, _, chol, logdet = _fit_subset(x, idx, ridge)
        new = np.sort(np.argpartition(_mahalanobis2(x, location, chol), h - 1)[:h])
        if logdet >= best_logdet - 1e-9 * abs(best_logdet) or np.array_equal(new, idx):
            return idx, min(logdet, best_logdet), done
        best_logdet, idx = logdet, new
    return idx, best_logdet, done


def det_mcd(x: np.ndarray, support_fraction: float | None = None, max_csteps: int = 100, keep: int = 5,
            ridge: float | None = None) -> MCDResult:
    """Robust location and covariance of `x` (n samples × d features) by deterministic MCD.

    `keep` starts (of the five, by determinant after two C-steps) are concentrated to convergence. n must
    exceed d (the h-subset covariance is otherwise singular); `ridge` adds that much to the subset
    covariance's diagonal for data of deficient rank (a documented regularized path, MRCD-like).
    """
    x = np.asarray(x, dtype=np.float64)
    n, d = x.shape
    if n <= d and not ridge:
        raise ValueError(f"MCD needs more samples than dimensions (n={n}, d={d}); fit on more frames, reduce the "
                         "embedding (PCA), choose a shrinkage estimator ('oas', 'ledoit_wolf'), or pass ridge > 0")
    h = support_size(n, d, support_fraction)
    if h > n:  # n <= d on the regularized path: MRCD's default support, three quarters of the data
        h = int(np.ceil(0.75 * n))
    med = np.median(x, axis=0)
    scale = _robust_scale(x - med)
    z = (x - med) / scale
    x32 = z.astype(np.float32)  # the search runs on standardized float32 data: same subsets, half the time
    r32 = float(ridge / np.mean(scale) ** 2) if ridge else 0.0
    candidates = []
    total = 0
    for s in _starts(z):
        idx = np.sort(_subset_from_scatter(z, s, h))
        idx, logdet, k = _csteps(x32, idx, h, 2, r32)
        candidates.append((logdet, idx))
        total += k
    candidates.sort(key=lambda c: c[0])
    finals = []
    for _, idx in candidates[:keep]:
        idx, logdet, k = _csteps(x32, idx, h, max_csteps, r32)
        finals.append((logdet, idx))
        total += k
    _, support_idx = min(finals, key=lambda c: c[0])
    # final estimates in the original units, float64
    raw_location, raw_cov, chol, _ = _fit_subset(x, support_idx, ridge or 0.0)
    raw_dist = _mahalanobis2(x, raw_location, chol)
    raw_support = np.zeros(n, bool)
    raw_support[support_idx] = True
    # scikit-learn's MinCovDet.correct_covariance and reweight_covariance
    correction = np.median(raw_dist) / chi2(d).isf(0.5)
    raw_cov = raw_cov * correction
    raw_dist = raw_dist / correction
    mask = raw_dist < chi2(d).isf(0.025)
    location = x[mask].mean(axis=0)
    centered = x[mask] - location
    cov = centered.T @ centered / mask.sum()
    if ridge:
        cov[np.diag_indices_from(cov)] += ridge
    dist = _mahalanobis2(x, location, linalg.cholesky(cov, lower=True, check_finite=False))
    return MCDResult(location, cov, mask, dist, raw_location, raw_cov, raw_support, total)
