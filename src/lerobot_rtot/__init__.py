"""lerobot-rtot: Real-Time Operator Takeover for LeRobot.

Importing the package registers its gymnasium ids (`gym.make("lerobot_rtot/PenInBox-v0")`); LeRobot's CLIs
import `lerobot_rtot.registration` through the discovery shim, which also registers the LeRobot types.
"""

from .envs.registration import register_envs

__version__ = "0.1.0"

register_envs()
