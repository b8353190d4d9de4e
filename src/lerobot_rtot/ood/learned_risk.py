"""A learned risk: how likely the policy's trial is to fail, read off the conditioning it acts on, learned from its
own rollouts with known outcomes (ThriftyDAgger's learned risk, here a logistic regression, not a Q-function).

The distances ask "is this frame unlike the training data?", which on our tasks does not precede failure; this
asks "do frames like this one belong to trials that failed?". Every frame of a rollout is labelled with its
trial's outcome, each trial weighs the same in the fit (a failed trial runs to the time limit and would outweigh
the successes by its length otherwise), and the classifier sees the conditioning only, not the time. It is
judged and calibrated out of fold (`cross_fitted`: each trial scored by a model fitted without it, folds by trial),
and the detector kept for live use is fitted on every rollout. The score is the predicted probability of failure;
the threshold lets `alpha` of the frames of successful trials over it, out of fold.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from scipy.special import expit
from sklearn.linear_model import LogisticRegression
from sklearn.model_selection import GroupKFold

from .detector import ArrayDetector, register

PENALTY = 10.0  # the L2 penalty on standardized inputs (scikit-learn's alpha = 1/C): a few dozen trials per fit
FOLDS = 5


def _trial_weights(trials: np.ndarray) -> np.ndarray:
    """1 / the trial's frame count per frame: every trial weighs one."""
    _, inverse, counts = np.unique(trials, return_inverse=True, return_counts=True)
    return 1.0 / counts[inverse]


@register
@dataclass
class LearnedRiskDetector(ArrayDetector):
    kind: ClassVar[str] = "learned_risk"
    alarm: ClassVar[str] = "the trial looks like those the policy failed"
    arrays: ClassVar[tuple[str, ...]] = ("location", "scale", "coef")
    location: np.ndarray  # the standardization of the conditioning
    scale: np.ndarray
    coef: np.ndarray
    intercept: float
    threshold: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def fit(cls, x: np.ndarray, failed: np.ndarray, trials: np.ndarray, **info: Any) -> LearnedRiskDetector:
        """On conditionings `x` (frames, D), each frame's trial outcome `failed` and its trial id `trials`."""
        failed = np.asarray(failed, bool)
        if failed.all() or not failed.any():
            raise ValueError(f"a learned risk needs failed and successful trials, got {len(np.unique(trials))} "
                             f"trials that all {'failed' if failed.all() else 'succeeded'}")
        location, scale = x.mean(0), x.std(0) + 1e-6
        m = LogisticRegression(alpha=PENALTY, max_iter=5000).fit((x - location) / scale, failed,
                                                                 sample_weight=_trial_weights(trials))
        return cls(location, scale, m.coef_[0], float(m.intercept_[0]),
                   info={"n": len(x), "d": int(x.shape[1]), "trials": len(np.unique(trials)),
                         "failed_trials": len(np.unique(trials[failed])), **info})

    @property
    def dim(self) -> int:
        return len(self.location)

    def distance(self, x: np.ndarray) -> np.ndarray | float:
        """The predicted probability that the trial fails, per row of `x` (or of one vector)."""
        x = np.asarray(x, np.float64)
        self.check_dim(x)
        p = expit(((x - self.location) / self.scale) @ self.coef + self.intercept)
        return float(p) if x.ndim == 1 else p


def cross_fitted(x: np.ndarray, failed: np.ndarray, trials: np.ndarray, alpha: float = 0.05,
                 **info: Any) -> tuple[LearnedRiskDetector, np.ndarray]:
    """The detector fitted on every frame, its threshold calibrated out of fold, and every frame's out-of-fold
    score (each trial scored by a detector fitted without it): the scores to judge it by."""
    failed = np.asarray(failed, bool)
    folds = min(FOLDS, len(np.unique(trials[failed])), len(np.unique(trials[~failed])))
    if folds < 2:
        raise ValueError("a learned risk is judged out of fold: it needs at least 2 failed and 2 successful "
                         "trials")
    scores = np.empty(len(x))
    for train, test in GroupKFold(folds).split(x, failed, trials):
        scores[test] = LearnedRiskDetector.fit(x[train], failed[train], trials[train]).distance(x[test])
    det = LearnedRiskDetector.fit(x, failed, trials, **info)
    det.calibrate_on_scores(scores[~failed], alpha)
    det.info["calibration"]["frames"] = "successful trials, out of fold"
    return det, scores
