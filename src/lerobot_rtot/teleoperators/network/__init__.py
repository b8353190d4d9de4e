from ...lazy import exports
from .config_network import NetworkBridgeConfig

# the device: imported when first used
__getattr__ = exports(__name__, {"NetworkBridge": ".network", "parse_message": ".network", "sign": ".network"})
__all__ = ["NetworkBridge", "NetworkBridgeConfig", "parse_message", "sign"]
