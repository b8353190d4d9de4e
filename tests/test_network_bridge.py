"""The UDP bridge for VR controllers and phones: valid messages drive, anything else is refused or times out."""

import json
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_rtot.takeover.loop import intervening
from lerobot_rtot.teleoperators.network import NetworkBridge, NetworkBridgeConfig, parse_message, sign
from lerobot_rtot.teleoperators.network.network import CLOCK, SESSIONS_KEPT

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def bridge():
    b = NetworkBridge(NetworkBridgeConfig(port=0, token="s3cret", stale_ms=150))  # port 0: any free port
    b.connect()
    yield b
    b.disconnect()


def send(bridge, token: str | None = "s3cret", **msg):
    """One datagram, signed under `token` (the fixture bridge's secret) and then stamped with the sender's clock
    unless `msg` sets `t`."""
    payload = json.dumps({"t": time.time()} | msg if token else msg).encode()
    send_bytes(bridge, sign(payload, token) if token else payload)


def send_bytes(bridge, data: bytes):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.sendto(data, bridge.address)
    s.close()


def wait_for(cond, timeout=1.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return False


def test_a_valid_message_drives_until_it_goes_stale(bridge):
    send(bridge, seq=1, v=[0.1, 0.0, -0.05], w=[0.0, 0.0, 0.3], trigger=True, gripper=1.0)
    assert wait_for(lambda: intervening(bridge))
    a = bridge.get_action()
    assert (a["ee.vx.vel"], a["ee.vz.vel"], a["ee.wz.vel"], a["gripper.pos"]) == (0.1, -0.05, 0.3, 1.0)
    assert wait_for(lambda: not intervening(bridge))  # nothing more arrives: released, motion stops
    a = bridge.get_action()
    assert all(a[k] == 0.0 for k in a if k.endswith(".vel")) and a["gripper.pos"] == 1.0


def test_refused_messages_never_reach_the_robot(bridge):
    send(bridge, token="wrong", seq=1, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)
    send(bridge, token=None, seq=1, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)  # unsigned
    send(bridge, seq=2, v=[0.1, 0], w=[0, 0, 0], trigger=True)
    send(bridge, seq=3, v=[0.1, 0, 0], w=[0, 0, 0], trigger="yes")
    assert wait_for(lambda: sum(bridge.rejected.values()) == 4)
    t = time.time()
    send(bridge, seq=10, t=t, v=[5.0, 0, 0], w=[0, 0, 9.0], trigger=True)
    assert wait_for(lambda: intervening(bridge))
    a = bridge.get_action()
    assert a["ee.vx.vel"] == 0.25 and a["ee.wz.vel"] == pytest.approx(1.5)  # clamped to the limits
    send(bridge, seq=9, t=t, v=[0, 0, 0], w=[0, 0, 0], trigger=False)  # sent before the last one
    assert wait_for(lambda: bridge.rejected["out of order"] == 1) and intervening(bridge)
    assert bridge.rejected["bad mac"] == 2 and bridge.rejected[VECTORS] == bridge.rejected["trigger not a bool"] == 1


VECTORS = "v and w must be three finite numbers each"
SEQ = "seq not an integer in [0, 2**53)"


def message(**fields) -> bytes:
    return json.dumps({"seq": 1, "v": [0, 0, 0], "w": [0, 0, 0], "trigger": True} | fields).encode()


@pytest.mark.parametrize(("data", "why"), [
    (b"\xff", "not json"), (b"[1, 2]", "not an object"), (b"[" * 3000 + b"]" * 3000, "nested too deep"),
    (message(v=[0, 0, "fast"]), VECTORS), (b'{"seq": 1, "v": [0, 0, 1e999], "w": [0, 0, 0], "trigger": true}', VECTORS),
    (b'{"seq": 1, "v": [0, 0, Infinity], "w": [0, 0, 0], "trigger": true}', "not json"),
    (b'{"seq": Infinity, "v": [0, 0, 0], "w": [0, 0, 0], "trigger": true}', "not json"),
    (b'{"seq": 1e999, "v": [0, 0, 0], "w": [0, 0, 0], "trigger": true}', SEQ),
    (message(seq=10**18), SEQ), (message(seq=1e308), SEQ), (message(seq=-1), SEQ), (message(seq="7"), SEQ),
    (message(seq=True), SEQ), (message(seq=2.9), SEQ),
    (message(v="123"), VECTORS), (message(v={"1": 0, "2": 0, "3": 0}), VECTORS), (message(v=[0, 0]), VECTORS),
    (message(w=[0, 0, 0, 0]), VECTORS), (message(v=[True, 0, 0]), VECTORS), (message(v=[[0], 0, 0]), VECTORS),
    (message(trigger=1), "trigger not a bool"), (message(gripper="open"), "gripper not a finite number"),
    (message(t="now"), "t not a time in seconds"), (message(t=-1.0), "t not a time in seconds"),
    (json.dumps({"seq": 1, "v": [0, 0, 0], "trigger": True}).encode(), "missing field"),
])
def test_hostile_datagrams_are_named_and_dropped(data, why):
    assert parse_message(data, None) == (None, why)


def test_only_a_datagram_signed_under_the_secret_is_heard():
    """The token never travels: the MAC of the exact bytes does; any change to them, or another key, is refused."""
    good = sign(message(t=1.0), "s3cret")
    assert parse_message(good, "s3cret")[0] is not None and b"s3cret" not in good
    assert parse_message(sign(message(), "s3cret"), "s3cret") == (None, "signed without its time t")
    tampered = good.replace(b'"trigger": true', b'"trigger": false')
    for data in (sign(message(), "wrong"), sign(message(), "sécret"), message(), message(token="s3cret"), tampered,
                 good[:64] + good[65:], good[:63] + b" " + good[64:], b"", good[:64]):
        assert parse_message(data, "s3cret") == (None, "bad mac")


def test_no_datagram_stops_the_receiver(bridge):
    """A fuzz barrage (random bytes, deep nesting, huge numbers, wrong types) and then a valid message: it drives."""
    rng = random.Random(0)
    hostile = [bytes(rng.randrange(256) for _ in range(rng.randrange(1, 600))) for _ in range(200)]
    hostile += [b"[" * n + b"]" * n for n in (10, 1000, 2000)] + [b'{"a":' * 1000 + b"1" + b"}" * 1000]
    keys, values = ["seq", "v", "w", "trigger", "gripper", "session"], [None, True, -1, 1e308, 10**30, "x", "s3cret",
                                                                       [0, 0, 0], [1e999] * 3, {}, [], "é" * 50]
    for _ in range(300):
        fields = {k: rng.choice(values) for k in rng.sample(keys, rng.randrange(len(keys) + 1))}
        hostile.append(json.dumps(fields).encode())
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for data in (d for h in hostile for d in (h, sign(h, "s3cret"))):  # signed, they reach the parser
        n = sum(bridge.rejected.values())  # one at a time, so the kernel drops none: each is refused
        s.sendto(data, bridge.address)
        assert wait_for(lambda n=n: sum(bridge.rejected.values()) > n), (data[:80], bridge.rejected)
    s.close()
    assert bridge._thread.is_alive() and not intervening(bridge)
    send(bridge, seq=2**52, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)
    assert wait_for(lambda: intervening(bridge))


def test_a_replayed_datagram_is_refused_even_by_a_restarted_bridge():
    """Signed: a recording of the stream replayed later is refused by the bridge that heard it (out of order) and
    by a restarted one under the same token (outside the clock window), and a restarted sender is heard at once
    whether or not it keeps its session id."""
    recorded = [sign(message(seq=i, t=time.time(), session="a"), "s3cret") for i in range(3)]
    b = NetworkBridge(NetworkBridgeConfig(port=0, token="s3cret", stale_ms=100, max_age_ms=400))
    b.connect()
    try:
        for data in recorded:
            send_bytes(b, data)
        assert wait_for(lambda: intervening(b))
        assert wait_for(lambda: not intervening(b))  # stale
        send_bytes(b, recorded[1])  # replayed
        assert wait_for(lambda: b.rejected["out of order"] == 1) and not intervening(b)
        send(b, seq=0, session="a", v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)  # the sender restarted, same id
        assert wait_for(lambda: intervening(b)) and b.get_action()["ee.vx.vel"] == 0.1
    finally:
        b.disconnect()
    time.sleep(0.4)  # the recording is now older than the window
    b = NetworkBridge(NetworkBridgeConfig(port=0, token="s3cret", stale_ms=100, max_age_ms=400))  # restarted
    b.connect()
    try:
        for data in recorded:
            send_bytes(b, data)
        assert wait_for(lambda: b.rejected[CLOCK] == 3) and not intervening(b)
        send(b, seq=0, session="b", v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)
        assert wait_for(lambda: intervening(b))
    finally:
        b.disconnect()


def test_no_sender_grows_the_bridge():
    """An unsigned flood of session ids: only the most recently heard sessions are remembered."""
    b = NetworkBridge(NetworkBridgeConfig(port=0))
    b.connect()
    try:
        for i in range(4 * SESSIONS_KEPT):
            send(b, token=None, seq=0, session=f"s{i}", v=[0, 0, 0], w=[0, 0, 0], trigger=False)
            assert wait_for(lambda i=i: b._latest is not None and b._latest["session"] == f"s{i}")
        assert list(b._latest_of) == [f"s{i}" for i in range(3 * SESSIONS_KEPT, 4 * SESSIONS_KEPT)]
    finally:
        b.disconnect()


def test_an_unsigned_stream_may_restart_once_it_went_stale():
    b = NetworkBridge(NetworkBridgeConfig(port=0, stale_ms=150))  # loopback, no token
    b.connect()
    try:
        send(b, token=None, seq=10**15, v=[0, 0, 0], w=[0, 0, 0], trigger=True)
        assert wait_for(lambda: intervening(b))
        send(b, token=None, seq=0, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)  # while fresh: out of order
        assert wait_for(lambda: b.rejected["out of order"] == 1)
        assert wait_for(lambda: not intervening(b))
        send(b, token=None, seq=0, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)
        assert wait_for(lambda: intervening(b)) and b.get_action()["ee.vx.vel"] == 0.1
    finally:
        b.disconnect()


def test_ipv6_loopback_is_a_loopback_bridge():
    cfg = NetworkBridgeConfig(host="::1", port=0)  # loopback: no token needed
    with pytest.raises(ValueError, match=r"--teleop\.token"):
        NetworkBridgeConfig(host="::", port=0)
    try:
        socket.socket(socket.AF_INET6, socket.SOCK_DGRAM).bind(("::1", 0))
    except OSError as e:
        pytest.skip(f"this machine has no IPv6 loopback ({e})")
    b = NetworkBridge(cfg)
    b.connect()
    try:
        s = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        s.sendto(message(), b.address)
        s.close()
        assert wait_for(lambda: intervening(b))
    finally:
        b.disconnect()


def test_binding_beyond_loopback_needs_a_token_that_is_text():
    with pytest.raises(ValueError, match=r"--teleop\.token"):
        NetworkBridgeConfig(host="0.0.0.0")
    NetworkBridgeConfig(host="0.0.0.0", token="t")
    with pytest.raises(ValueError, match=r"--teleop\.token is not valid UTF-8"):
        NetworkBridgeConfig(host="0.0.0.0", token="s\udcffcret")  # how Python reads a non-UTF-8 argument


def test_the_example_sender_holds_then_releases_the_trigger(bridge):
    port = bridge.address[1]
    p = subprocess.Popen([sys.executable, str(ROOT / "examples/network_sender.py"), f"--port={port}",
                          "--token=s3cret", "--seconds=0.6"])
    try:
        assert wait_for(lambda: intervening(bridge), timeout=5.0)
        assert wait_for(lambda: bridge.get_action()["ee.vx.vel"] > 0.0)
        assert wait_for(lambda: not intervening(bridge), timeout=5.0)
    finally:
        p.wait(timeout=10)


# --- keyboard and gamepad: the same twist-and-trigger contract, hardware replaced by injected events -------------

class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_keyboard_keys_count_as_held_while_they_repeat():
    from lerobot_rtot.teleoperators.keyboard import KeyboardTwist, KeyboardTwistConfig

    clock = Clock()
    kb = KeyboardTwist(KeyboardTwistConfig(speed=0.1, repeat_timeout_s=0.6), clock=clock)
    kb.on_key("space")
    kb.on_key("w")
    kb.on_key("u")
    a = kb.get_action()
    assert intervening(kb) and a["ee.vx.vel"] == 0.1 and a["ee.wz.vel"] == 0.5 and a["ee.vy.vel"] == 0.0
    clock.t = 0.5
    kb.on_key("space")  # auto-repeat keeps the trigger down
    clock.t = 0.9
    assert intervening(kb) and kb.get_action()["ee.vx.vel"] == 0.0  # 'w' stopped repeating: released
    clock.t = 1.2
    assert not intervening(kb)
    kb.on_key("g")
    kb.on_key("g")  # a repeat, not a second press
    assert kb.get_action()["gripper.pos"] == 1.0
    clock.t = 2.0
    kb.on_key("g")
    assert kb.get_action()["gripper.pos"] == 0.0


class FakePad:
    def __init__(self):
        self.axes, self.buttons, self.fail = [0.0] * 6, [False] * 8, False

    def read(self):
        if self.fail:
            raise ConnectionError("gamepad disconnected")
        return list(self.axes), list(self.buttons)

    def close(self):
        pass


def test_gamepad_sticks_drive_and_the_shoulder_is_the_deadman():
    from lerobot_rtot.teleoperators.gamepad import GamepadTwist, GamepadTwistConfig

    pad = FakePad()
    gp = GamepadTwist(GamepadTwistConfig(v_max=0.2, deadzone=0.1), backend=pad)
    pad.axes[1] = -1.0  # left stick fully up: +x
    pad.axes[0] = 0.05  # inside the deadzone
    pad.buttons[4] = True
    a = gp.get_action()
    assert intervening(gp) and a["ee.vx.vel"] == pytest.approx(0.2) and a["ee.vy.vel"] == 0.0
    pad.buttons[4] = False
    pad.buttons[0] = True
    a = gp.get_action()
    assert not intervening(gp) and a["gripper.pos"] == 1.0
    assert gp.get_action()["gripper.pos"] == 1.0  # still held: no second toggle
    pad.fail = True
    with pytest.raises(ConnectionError):
        gp.get_action()  # the takeover loop turns this into a dropped episode and a clean stop
