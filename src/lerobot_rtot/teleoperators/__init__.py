"""LeRobot teleoperators of this package."""

from .sim_expert import SimExpert, SimExpertConfig
from .sim_operator import SimOperator, SimOperatorConfig

__all__ = ["SimExpert", "SimExpertConfig", "SimOperator", "SimOperatorConfig"]
