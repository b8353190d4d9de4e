from .config_network import NetworkBridgeConfig
from .network import NetworkBridge, parse_message, sign

__all__ = ["NetworkBridge", "NetworkBridgeConfig", "parse_message", "sign"]
