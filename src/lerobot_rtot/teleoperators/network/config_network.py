from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("rtot_network")
@dataclass
class NetworkBridgeConfig(TeleoperatorConfig):
    """6-D velocity + trigger + gripper over UDP, from a VR controller or a phone (as Quest2ROS relays them)."""

    host: str = "127.0.0.1"  # loopback by default (IPv4 or IPv6, e.g. ::1); any other address needs a token
    port: int = 5555  # UDP port (0: any free one)
    token: str | None = None  # shared secret: every datagram carries its HMAC-SHA256 under it (network.sign)
    stale_ms: float = 200.0  # no valid message for this long: zero velocity, trigger released
    # signed: a datagram whose t is further than this from the bridge's clock is refused (a replay, even to a
    # restarted bridge); sender and bridge clocks must agree within it (NTP keeps them within milliseconds)
    max_age_ms: float = 1000.0
    v_max: float = 0.25  # m/s per axis; larger commands are clamped
    w_max: float = 1.5  # rad/s

    @property
    def family(self) -> socket.AddressFamily:
        """IPv6 for an IPv6 address, else IPv4 (a host name resolves to its IPv4 address)."""
        try:
            return socket.AF_INET6 if ipaddress.ip_address(self.host).version == 6 else socket.AF_INET
        except ValueError:
            return socket.AF_INET

    def __post_init__(self) -> None:
        try:
            loopback = ipaddress.ip_address(self.host).is_loopback
        except ValueError:
            loopback = self.host == "localhost"
        if not loopback and not self.token:
            raise ValueError(f"--teleop.host={self.host} accepts messages from the network: also pass "
                             "--teleop.token=<shared secret> (or bind to 127.0.0.1)")
        if not 0 <= self.port < 65536:  # 0: any free port
            raise ValueError(f"--teleop.port={self.port} is not a port number")
        if self.stale_ms <= 0 or self.max_age_ms <= 0:
            raise ValueError("--teleop.stale_ms and --teleop.max_age_ms must be > 0")
        if self.token is not None:
            try:
                self.token.encode()
            except UnicodeEncodeError:
                raise ValueError("--teleop.token is not valid UTF-8 text: pass the secret as text (e.g. its hex "
                                 "digits), as the sender signs with it") from None
