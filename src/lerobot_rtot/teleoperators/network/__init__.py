from .config_network import NetworkBridgeConfig
from .network import NetworkBridge, parse_message

__all__ = ["NetworkBridge", "NetworkBridgeConfig", "parse_message"]
