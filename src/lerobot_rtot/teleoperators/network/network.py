from __future__ import annotations

import hashlib
import hmac
import json
import logging
import math
import socket
import threading
import time
from collections import Counter, OrderedDict
from typing import Any

import numpy as np
from lerobot.teleoperators.utils import TeleopEvents

from ...sim.embodiments import MotionLimits
from ..twist_teleop import TwistTeleoperator
from .config_network import NetworkBridgeConfig

logger = logging.getLogger(__name__)


SEQ_MAX = 2**53  # sequence numbers are JSON integers a float64 sender holds exactly
MAC_HEX = 64  # HMAC-SHA256, hex
SESSION_MAX = 64  # characters of a sender's session id
CLOCK = "outside the clock window"
SESSIONS_KEPT = 64  # senders whose order is remembered; the least recently heard is forgotten first


def sign(payload: bytes, token: str) -> bytes:
    """The datagram that carries the JSON `payload` under `token`: HMAC-SHA256(token, payload) in hex, a
    space, the payload. The token itself never travels."""
    return hmac.new(token.encode(), payload, hashlib.sha256).hexdigest().encode() + b" " + payload


def _verified(data: bytes, token: str) -> bytes | None:
    """The payload of a datagram signed under `token`, or None."""
    mac, space, payload = data[:MAC_HEX], data[MAC_HEX:MAC_HEX + 1], data[MAC_HEX + 1:]
    good = hmac.new(token.encode(), payload, hashlib.sha256).hexdigest().encode()
    return payload if space == b" " and hmac.compare_digest(mac, good) else None


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _vector(x: Any) -> bool:
    return isinstance(x, list) and len(x) == 3 and all(_number(c) for c in x)


def _refuse_constant(name: str) -> None:
    raise ValueError(f"{name} is not JSON")


def parse_message(data: bytes, token: str | None) -> tuple[dict[str, Any] | None, str | None]:
    """(message, None) for a valid datagram, else (None, why it was rejected). Never raises. With a token the
    datagram must be `sign`ed (its MAC is checked before anything is parsed); every field is checked for type
    and range before use (finite numbers, lists of three, a bool trigger, an integer `seq` in [0, 2**53), a
    `session` string, the sender's time `t` in seconds, required when signed)."""
    if token is not None and (data := _verified(data, token)) is None:
        return None, "bad mac"
    try:
        msg = json.loads(data.decode(), parse_constant=_refuse_constant)  # NaN, Infinity: not JSON
    except (UnicodeDecodeError, ValueError):
        return None, "not json"
    except RecursionError:
        return None, "nested too deep"
    if not isinstance(msg, dict):
        return None, "not an object"
    if any(k not in msg for k in ("seq", "v", "w", "trigger")):
        return None, "missing field"
    if token is not None and "t" not in msg:
        return None, "signed without its time t"
    seq, v, w, trigger, gripper = msg["seq"], msg["v"], msg["w"], msg["trigger"], msg.get("gripper", 0.0)
    if not (isinstance(seq, int) and not isinstance(seq, bool) and 0 <= seq < SEQ_MAX):
        return None, "seq not an integer in [0, 2**53)"
    if not (_vector(v) and _vector(w)):
        return None, "v and w must be three finite numbers each"
    if not isinstance(trigger, bool):
        return None, "trigger not a bool"
    if not _number(gripper):
        return None, "gripper not a finite number"
    session = msg.get("session", "")
    if not (isinstance(session, str) and len(session) <= SESSION_MAX):
        return None, f"session not a string of up to {SESSION_MAX} characters"
    t = msg.get("t", 0.0)
    if not (_number(t) and t >= 0):
        return None, "t not a time in seconds"
    return {"v": [float(x) for x in v], "w": [float(x) for x in w], "trigger": trigger,
            "gripper": min(max(float(gripper), 0.0), 1.0), "seq": seq, "session": session, "t": float(t)}, None


class NetworkBridge(TwistTeleoperator):
    """Receives `{"seq", "t", "v": [3], "w": [3], "trigger": bool, "gripper": 0..1, "session"?}` JSON datagrams,
    each `sign`ed when a token is set.

    A receiver thread keeps the newest valid message; malformed, unauthenticated, stale or out-of-order messages
    are counted and dropped, and no datagram can stop the thread. Order is per sender session, by the sender's
    (t, seq): a message counts only if it is later than every one heard in its session, so a restarted sender
    is heard whether or not it keeps its session id. Signed, a message must also be within `max_age_ms` of the
    bridge's clock, so a recorded datagram replayed later is refused, by this bridge or a restarted one;
    unsigned (loopback), `t` may be left out and a stream that went stale may count from 0 again. Only the
    `SESSIONS_KEPT` most recently heard sessions are remembered, so no sender can grow the bridge. If no message
    arrived within `stale_ms`, the command is zero velocity with the trigger released: a dropped connection can
    never leave the robot moving or the operator in control.
    """

    config_class = NetworkBridgeConfig
    name = "rtot_network"

    def __init__(self, config: NetworkBridgeConfig) -> None:
        super().__init__(config)
        self.config = config
        self.rejected: Counter[str] = Counter()
        self.limits = MotionLimits(v_max=config.v_max, w_max=config.w_max)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._latest: dict[str, Any] | None = None
        self._latest_of: OrderedDict[str, tuple[float, int]] = OrderedDict()  # per session, the last (t, seq) heard
        self._received_at = -math.inf
        self._gripper = 0.0

    @property
    def is_connected(self) -> bool:
        return self._sock is not None

    @property
    def address(self) -> tuple[str, int]:
        return self._sock.getsockname()[:2]

    def connect(self, calibrate: bool = True) -> None:
        self._sock = socket.socket(self.config.family, socket.SOCK_DGRAM)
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
            try:
                msg, why = parse_message(data, self.config.token)
            except Exception as e:  # parse_message should never raise; if it does, the datagram goes, not us
                msg, why = None, f"unparsable ({type(e).__name__})"
            with self._lock:
                if msg is not None and (why := self._refusal(msg)) is None:
                    self._accept(msg)
                    continue
                self.rejected[why] += 1
            if why == CLOCK and self.rejected[why] == 1:
                logger.warning("a signed datagram's t is %.1f s from this machine's clock: sync the sender's clock "
                               "(NTP) or raise --teleop.max_age_ms", msg["t"] - time.time())

    def _refusal(self, msg: dict[str, Any]) -> str | None:
        """Why a well-formed message is not heard, or None."""
        if self.config.token is not None and abs(time.time() - msg["t"]) > self.config.max_age_ms / 1000:
            return CLOCK
        restart = self.config.token is None and not self._is_fresh()  # unauthenticated: a stale stream may restart
        if not restart and (msg["t"], msg["seq"]) <= self._latest_of.get(msg["session"], (-math.inf, -1)):
            return "out of order"
        return None

    def _accept(self, msg: dict[str, Any]) -> None:
        self._latest, self._received_at = msg, time.monotonic()
        self._latest_of[msg["session"]] = (msg["t"], msg["seq"])
        self._latest_of.move_to_end(msg["session"])
        if len(self._latest_of) > SESSIONS_KEPT:
            self._latest_of.popitem(last=False)

    def _is_fresh(self) -> bool:
        return self._latest is not None and time.monotonic() - self._received_at <= self.config.stale_ms / 1000

    def _fresh(self) -> dict[str, Any] | None:
        with self._lock:
            return self._latest if self._is_fresh() else None

    def get_action(self) -> dict[str, Any]:
        msg = self._fresh()
        if msg is None:
            v = w = np.zeros(3)
        else:
            v, w = self.limits.clamp(msg["v"], msg["w"])
            self._gripper = msg["gripper"]
        return self.twist_action(v, w, self._gripper)

    def get_teleop_events(self) -> dict[TeleopEvents, bool]:
        msg = self._fresh()
        return {TeleopEvents.IS_INTERVENTION: bool(msg and msg["trigger"])}

    def disconnect(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
