"""LeRobot teleoperators of this package."""

from .sim_expert import SimExpert, SimExpertConfig

__all__ = ["SimExpert", "SimExpertConfig"]
