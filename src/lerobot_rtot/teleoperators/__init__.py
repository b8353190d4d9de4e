"""LeRobot teleoperators of this package; each reports its trigger as LeRobot's intervention signal
(`get_teleop_events()[TeleopEvents.IS_INTERVENTION]`), which starts and ends takeovers."""

from .gamepad import GamepadTwist, GamepadTwistConfig
from .keyboard import KeyboardTwist, KeyboardTwistConfig
from .network import NetworkBridge, NetworkBridgeConfig
from .sim_expert import SimExpert, SimExpertConfig
from .sim_operator import SimOperator, SimOperatorConfig

__all__ = ["GamepadTwist", "GamepadTwistConfig", "KeyboardTwist", "KeyboardTwistConfig", "NetworkBridge",
           "NetworkBridgeConfig", "SimExpert", "SimExpertConfig", "SimOperator", "SimOperatorConfig"]
