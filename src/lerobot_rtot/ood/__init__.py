"""Out-of-distribution detection on a policy's own observation embeddings (the paper's section V)."""

from .detector import MahalanobisDetector
from .estimators import ESTIMATORS, fit_location_covariance
from .mcd import det_mcd

__all__ = ["ESTIMATORS", "MahalanobisDetector", "det_mcd", "fit_location_covariance"]
