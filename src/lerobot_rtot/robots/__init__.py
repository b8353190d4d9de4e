"""LeRobot robots of this package."""

from .rtot_sim import RtotSim, RtotSimConfig

__all__ = ["RtotSim", "RtotSimConfig"]
