from ...lazy import exports
from .config_sim_operator import SimOperatorConfig

# the device: imported when first used
__getattr__ = exports(__name__, {"SimOperator": ".sim_operator"})
__all__ = ["SimOperator", "SimOperatorConfig"]
