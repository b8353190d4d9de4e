"""lerobot-rtot: Real-Time Operator Takeover for LeRobot.

Importing the package registers its LeRobot robot and env configs and its gymnasium environments.
"""

__version__ = "0.1.0"
