"""The paper's experiment in simulation: five policies per task on the same trials, cached stages, a report."""

from .config import ExperimentConfig
from .protocol import run_protocol
from .report import Report

__all__ = ["ExperimentConfig", "Report", "run_experiment", "run_protocol"]


def run_experiment(cfg: ExperimentConfig):
    """Every stage (finished ones skipped), then the report; returns the report's path."""
    return Report(*run_protocol(cfg)).write()
