"""The paper's experiment in simulation: five policies per task on the same trials, cached stages, a report."""

from .config import ExperimentConfig
from .protocol import run_protocol
from .report import Report

__all__ = ["ExperimentConfig", "Report", "run_protocol"]
