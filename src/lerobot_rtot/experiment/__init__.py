"""The paper's experiment in simulation: five policies per task on the same trials, cached stages, a report."""

from .config import ExperimentConfig
from .protocol import run_protocol, run_scale_check
from .report import Report
from .seeds_report import SeedsReport, seed_results

__all__ = ["ExperimentConfig", "Report", "SeedsReport", "run_protocol", "run_scale_check", "seed_results"]
