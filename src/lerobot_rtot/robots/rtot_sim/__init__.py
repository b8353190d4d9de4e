from .config_rtot_sim import RtotSimConfig
from .rtot_sim import LIVE_ROBOTS, RtotSim

__all__ = ["LIVE_ROBOTS", "RtotSim", "RtotSimConfig"]
