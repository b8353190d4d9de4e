"""A minimal sender for the `rtot_network` teleoperator: what a VR-controller or phone bridge must send.

Holds the trigger for `--seconds` while commanding a slow horizontal circle, then releases it. With a token,
each datagram is the HMAC-SHA256 of the JSON message under the token (hex), a space, then the message; the
token itself is never sent. Each message carries the sender's clock `t` (seconds since the epoch): the bridge
orders a session's messages by it and, signed, refuses one more than a second away from its own clock, so a
recorded datagram replayed later is never heard.

    python examples/network_sender.py --host 127.0.0.1 --port 5555 [--token SECRET]
"""

import argparse
import hashlib
import hmac
import json
import math
import secrets
import socket
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=5555)
    ap.add_argument("--token", default=None)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--rate", type=float, default=50.0, help="messages per second")
    args = ap.parse_args()
    family = socket.AF_INET6 if ":" in args.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    session, start, seq = secrets.token_hex(8), time.monotonic(), 0
    while (t := time.monotonic() - start) < args.seconds + 0.5:
        held = t < args.seconds
        v = [0.05 * math.cos(t), 0.05 * math.sin(t), 0.0] if held else [0.0] * 3
        msg = {"seq": seq, "t": time.time(), "session": session, "v": v, "w": [0.0, 0.0, 0.0], "trigger": held,
               "gripper": 0.0}
        payload = json.dumps(msg).encode()
        if args.token:
            payload = hmac.new(args.token.encode(), payload, hashlib.sha256).hexdigest().encode() + b" " + payload
        sock.sendto(payload, (args.host, args.port))
        seq += 1
        time.sleep(1.0 / args.rate)


if __name__ == "__main__":
    main()
