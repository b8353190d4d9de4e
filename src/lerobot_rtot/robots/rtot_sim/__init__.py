from ...lazy import exports
from .config_rtot_sim import RtotSimConfig

# the robot loads MuJoCo: imported when first asked for (LeRobot looks it up here by name)
__getattr__ = exports(__name__, {"LIVE_ROBOTS": ".rtot_sim", "RtotSim": ".rtot_sim"})
__all__ = ["LIVE_ROBOTS", "RtotSim", "RtotSimConfig"]
