"""Out-of-distribution detection on a policy's own observation embeddings (the paper's section V)."""

from .detector import DETECTORS, Detector, load_detector, register
from .estimators import ESTIMATORS, fit_location_covariance
from .mahalanobis import MahalanobisDetector
from .mcd import det_mcd

__all__ = ["DETECTORS", "ESTIMATORS", "Detector", "MahalanobisDetector", "det_mcd", "fit_location_covariance",
           "load_detector", "register"]
