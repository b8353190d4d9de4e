"""The UDP bridge for VR controllers and phones: valid messages drive, anything else is refused or times out."""

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_rtot.teleoperators.network import NetworkBridge, NetworkBridgeConfig, parse_message

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def bridge():
    b = NetworkBridge(NetworkBridgeConfig(port=0, token="s3cret", stale_ms=150))  # port 0: any free port
    b.connect()
    yield b
    b.disconnect()


def send(bridge, **msg):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.sendto(json.dumps(msg).encode() if isinstance(msg, dict) else msg, bridge.address)
    s.close()


def wait_for(cond, timeout=1.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.005)
    return False


def test_a_valid_message_drives_until_it_goes_stale(bridge):
    send(bridge, token="s3cret", seq=1, v=[0.1, 0.0, -0.05], w=[0.0, 0.0, 0.3], trigger=True, gripper=1.0)
    assert wait_for(bridge.get_trigger)
    a = bridge.get_action()
    assert (a["ee.vx.vel"], a["ee.vz.vel"], a["ee.wz.vel"], a["gripper.pos"]) == (0.1, -0.05, 0.3, 1.0)
    assert wait_for(lambda: not bridge.get_trigger())  # nothing more arrives: released, motion stops
    a = bridge.get_action()
    assert all(a[k] == 0.0 for k in a if k.endswith(".vel")) and a["gripper.pos"] == 1.0


def test_refused_messages_never_reach_the_robot(bridge):
    send(bridge, token="wrong", seq=1, v=[0.1, 0, 0], w=[0, 0, 0], trigger=True)
    send(bridge, token="s3cret", seq=2, v=[0.1, 0], w=[0, 0, 0], trigger=True)
    send(bridge, token="s3cret", seq=3, v=[0.1, 0, 0], w=[0, 0, 0], trigger="yes")
    assert wait_for(lambda: sum(bridge.rejected.values()) == 3)
    send(bridge, token="s3cret", seq=10, v=[5.0, 0, 0], w=[0, 0, 9.0], trigger=True)
    assert wait_for(bridge.get_trigger)
    a = bridge.get_action()
    assert a["ee.vx.vel"] == 0.25 and a["ee.wz.vel"] == pytest.approx(1.5)  # clamped to the limits
    send(bridge, token="s3cret", seq=9, v=[0, 0, 0], w=[0, 0, 0], trigger=False)  # older than the last one
    assert wait_for(lambda: bridge.rejected["out of order"] == 1) and bridge.get_trigger()
    assert bridge.rejected["bad token"] == bridge.rejected["wrong shape"] == bridge.rejected["trigger not a bool"] == 1


@pytest.mark.parametrize(("data", "why"), [(b"\xff", "not json"), (b"[1, 2]", "not an object"),
                                           (b'{"seq": 1, "v": [0, 0, "fast"], "w": [0, 0, 0], "trigger": true}',
                                            "missing or mistyped field"),
                                           (b'{"seq": 1, "v": [0, 0, 1e999], "w": [0, 0, 0], "trigger": true}',
                                            "non-finite")])
def test_malformed_datagrams_are_named(data, why):
    assert parse_message(data, None) == (None, why)


def test_binding_beyond_loopback_needs_a_token():
    with pytest.raises(ValueError, match=r"--teleop\.token"):
        NetworkBridgeConfig(host="0.0.0.0")
    NetworkBridgeConfig(host="0.0.0.0", token="t")


def test_the_example_sender_holds_then_releases_the_trigger(bridge):
    port = bridge.address[1]
    p = subprocess.Popen([sys.executable, str(ROOT / "examples/network_sender.py"), f"--port={port}",
                          "--token=s3cret", "--seconds=0.6"])
    try:
        assert wait_for(bridge.get_trigger, timeout=5.0)
        assert wait_for(lambda: bridge.get_action()["ee.vx.vel"] > 0.0)
        assert wait_for(lambda: not bridge.get_trigger(), timeout=5.0)
    finally:
        p.wait(timeout=10)
