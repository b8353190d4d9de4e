from __future__ import annotations

import hmac
import json
import logging
import math
import socket
import threading
import time
from collections import Counter
from typing import Any

import numpy as np

from ..twist_teleop import TwistTeleoperator
from .config_network import NetworkBridgeConfig

logger = logging.getLogger(__name__)


def parse_message(data: bytes, token: str | None) -> tuple[dict[str, Any] | None, str | None]:
    """(message, None) for a valid datagram, else (None, why it was rejected)."""
    try:
        msg = json.loads(data.decode())
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None, "not json"
    if not isinstance(msg, dict):
        return None, "not an object"
    if token is not None and not hmac.compare_digest(str(msg.get("token", "")), token):
        return None, "bad token"
    try:
        v = [float(x) for x in msg["v"]]
        w = [float(x) for x in msg["w"]]
        trigger = msg["trigger"]
        gripper = float(msg.get("gripper", 0.0))
        seq = int(msg["seq"])
    except (KeyError, TypeError, ValueError):
        return None, "missing or mistyped field"
    if len(v) != 3 or len(w) != 3:
        return None, "wrong shape"
    if not isinstance(trigger, bool):
        return None, "trigger not a bool"
    if not all(math.isfinite(x) for x in (*v, *w, gripper)):
        return None, "non-finite"
    return {"v": v, "w": w, "trigger": trigger, "gripper": min(max(gripper, 0.0), 1.0), "seq": seq}, None


class NetworkBridge(TwistTeleoperator):
    """Receives `{"seq", "v": [3], "w": [3], "trigger": bool, "gripper": 0..1, "token"?}` JSON datagrams.

    A receiver thread keeps the newest valid message (older sequence numbers are ignored); malformed,
    unauthenticated or out-of-order messages are counted and dropped. If none arrived within `stale_ms`, the
    command is zero velocity with the trigger released: a dropped connection can never leave the robot
    moving or the operator in control.
    """

    config_class = NetworkBridgeConfig
    name = "rtot_network"

    def __init__(self, config: NetworkBridgeConfig) -> None:
        super().__init__(config)
        self.config = config
        self.rejected: Counter[str] = Counter()
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._latest: dict[str, Any] | None = None
        self._received_at = -math.inf
        self._gripper = 0.0

    @property
    def is_connected(self) -> bool:
        return self._sock is not None

    @property
    def address(self) -> tuple[str, int]:
        return self._sock.getsockname()

    def connect(self, calibrate: bool = True) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((self.config.host, self.config.port))
        self._sock.settimeout(0.05)
        self._thread = threading.Thread(target=self._receive, name="rtot-network-bridge", daemon=True)
        self._thread.start()
        logger.info("network bridge listening on udp://%s:%d", *self.address)

    def _receive(self) -> None:
        while self._sock is not None:
            try:
                data, _ = self._sock.recvfrom(4096)
            except TimeoutError:
                continue
            except OSError:
                return
            msg, why = parse_message(data, self.config.token)
            with self._lock:
                if msg is None:
                    self.rejected[why] += 1
                elif self._latest is not None and msg["seq"] <= self._latest["seq"]:
                    self.rejected["out of order"] += 1
                else:
                    self._latest, self._received_at = msg, time.monotonic()

    def _fresh(self) -> dict[str, Any] | None:
        with self._lock:
            fresh = time.monotonic() - self._received_at <= self.config.stale_ms / 1000
            return self._latest if fresh else None

    def get_action(self) -> dict[str, Any]:
        msg = self._fresh()
        if msg is None:
            v = w = np.zeros(3)
        else:
            v = np.clip(msg["v"], -self.config.v_max, self.config.v_max)
            w = np.asarray(msg["w"], float)
            if (n := np.linalg.norm(w)) > self.config.w_max:
                w = w * (self.config.w_max / n)
            self._gripper = msg["gripper"]
        return self.twist_action(v, w, self._gripper)

    def get_trigger(self) -> bool:
        msg = self._fresh()
        return bool(msg and msg["trigger"])

    def disconnect(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
