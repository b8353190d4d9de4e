"""LeRobot teleoperators of this package; each reports its trigger as LeRobot's intervention signal
(`get_teleop_events()[TeleopEvents.IS_INTERVENTION]`), which starts and ends takeovers. The configs register at
import; each device class loads when first used."""

from ..lazy import exports
from .gamepad import GamepadTwistConfig
from .keyboard import KeyboardTwistConfig
from .network import NetworkBridgeConfig
from .sim_expert import SimExpertConfig
from .sim_operator import SimOperatorConfig

_DEVICES = {"GamepadTwist": ".gamepad", "KeyboardTwist": ".keyboard", "NetworkBridge": ".network",
            "SimExpert": ".sim_expert", "SimOperator": ".sim_operator"}
__getattr__ = exports(__name__, _DEVICES)
__all__ = ["GamepadTwist", "GamepadTwistConfig", "KeyboardTwist", "KeyboardTwistConfig", "NetworkBridge",
           "NetworkBridgeConfig", "SimExpert", "SimExpertConfig", "SimOperator", "SimOperatorConfig"]
