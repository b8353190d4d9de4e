from ...lazy import exports
from .config_sim_expert import SimExpertConfig

# the device: imported when first used
__getattr__ = exports(__name__, {"SimExpert": ".sim_expert"})
__all__ = ["SimExpert", "SimExpertConfig"]
