"""MCD at the paper's scale: fit time of the deterministic MCD at d = 1056, n = 20 000 (budget <= 60 s on
2 cores) beside OAS and the empirical covariance on the same data, and beside scikit-learn's MinCovDet at the
largest size it finishes in a few minutes (with ours at that size too); scoring time per frame (<= 0.2 ms).

Data: embedding-like (rank-64 signal + noise, correlated), with 5 % of frames from a shifted cloud.

    python benchmarks/mcd.py [--d 1056 --n 20000] [--sklearn-d 64 --sklearn-n 4000]
"""

import argparse
import logging
import time

import numpy as np
from sklearn.covariance import MinCovDet

from lerobot_rtot.ood import MahalanobisDetector, det_mcd

logger = logging.getLogger("mcd")


def embeddings(n: int, d: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    basis = rng.normal(size=(64, d))
    x = rng.normal(size=(n, 64)) @ basis + 0.3 * rng.normal(size=(n, d))
    bad = rng.random(n) < 0.05
    x[bad] += 3.0 * rng.normal(size=d)
    return x, bad


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--d", type=int, default=1056)
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--sklearn-d", type=int, default=64)
    ap.add_argument("--sklearn-n", type=int, default=4000)
    args = ap.parse_args()
    rows = []
    x, bad = embeddings(args.n, args.d)
    fit, t_mcd = timed(det_mcd, x)
    caught = float((~fit.support_[bad]).mean())
    rows.append((f"det_mcd d={args.d} n={args.n}", f"{t_mcd:.1f} s", f"budget 60 s, ratio {t_mcd / 60:.2f}; "
                 f"{fit.n_csteps} C-steps; {caught:.0%} of planted outliers outside the support"))
    for name in ("oas", "empirical"):
        _, t = timed(MahalanobisDetector.fit, x, name, ridge=1e-6 if name == "empirical" else 0.0)
        rows.append((f"{name} d={args.d} n={args.n}", f"{t:.1f} s", f"det_mcd / {name}: {t_mcd / t:.1f}x"))
    small, _ = embeddings(args.sklearn_n, args.sklearn_d, seed=1)
    _, t_sk = timed(MinCovDet(random_state=0).fit, small)
    _, t_ours = timed(det_mcd, small)
    rows.append((f"sklearn MinCovDet d={args.sklearn_d} n={args.sklearn_n}", f"{t_sk:.1f} s",
                 f"det_mcd there: {t_ours:.2f} s ({t_sk / t_ours:.0f}x faster)"))
    det = MahalanobisDetector.fit(x, "oas")
    frames = x[:2000]
    _, t_batch = timed(det.distance, frames)
    for f in frames[:200]:  # warm up (first calls page the matrix in)
        det.distance(f)
    t0 = time.perf_counter()
    for f in frames:
        det.distance(f)
    t_one = (time.perf_counter() - t0) / len(frames)
    rows.append((f"scoring d={args.d}, one frame at a time", f"{t_one * 1e3:.3f} ms", "budget 0.2 ms"))
    rows.append((f"scoring d={args.d}, batched", f"{t_batch / len(frames) * 1e3:.4f} ms/frame", ""))
    logger.info("\n%s", "\n".join(f"{a:<44} {b:>18}   {c}" for a, b, c in rows))


if __name__ == "__main__":
    main()
