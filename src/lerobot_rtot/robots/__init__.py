"""LeRobot robots of this package."""

from ..lazy import exports
from .rtot_sim import RtotSimConfig

__getattr__ = exports(__name__, {"RtotSim": ".rtot_sim"})
__all__ = ["RtotSim", "RtotSimConfig"]
