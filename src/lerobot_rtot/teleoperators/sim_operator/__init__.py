from .config_sim_operator import SimOperatorConfig
from .sim_operator import SimOperator

__all__ = ["SimOperator", "SimOperatorConfig"]
