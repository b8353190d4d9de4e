from .config_sim_expert import SimExpertConfig
from .sim_expert import SimExpert

__all__ = ["SimExpert", "SimExpertConfig"]
