"""LeRobot teleoperators of this package."""

from .network import NetworkBridge, NetworkBridgeConfig
from .sim_expert import SimExpert, SimExpertConfig
from .sim_operator import SimOperator, SimOperatorConfig

__all__ = ["NetworkBridge", "NetworkBridgeConfig", "SimExpert", "SimExpertConfig", "SimOperator", "SimOperatorConfig"]
