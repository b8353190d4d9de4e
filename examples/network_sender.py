"""A minimal sender for the `rtot_network` teleoperator: what a VR-controller or phone bridge must send.

Holds the trigger for `--seconds` while commanding a slow horizontal circle, then releases it.

    python examples/network_sender.py --host 127.0.0.1 --port 5555 [--token SECRET]
"""

import argparse
import json
import math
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
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    start, seq = time.monotonic(), 0
    while (t := time.monotonic() - start) < args.seconds + 0.5:
        held = t < args.seconds
        msg = {"seq": seq, "v": [0.05 * math.cos(t), 0.05 * math.sin(t), 0.0] if held else [0.0] * 3,
               "w": [0.0, 0.0, 0.0], "trigger": held, "gripper": 0.0}
        if args.token:
            msg["token"] = args.token
        sock.sendto(json.dumps(msg).encode(), (args.host, args.port))
        seq += 1
        time.sleep(1.0 / args.rate)


if __name__ == "__main__":
    main()
