"""What a typed writer message costs beside the plain tuple it replaced: one frame's message pickled and unpickled
(what crossing to the writer process costs on the two sides), for a state-lane frame and a 96 px two-camera frame,
against the 100 ms of a 10 fps tick.

One process, one thread, `timeit`'s best of five; the two kinds are timed one after the other in the same run.

    python benchmarks/writer_messages.py [--number 20000]
"""

import argparse
import logging
import pickle
import timeit

import numpy as np

from lerobot_rtot.takeover.writer import AddFrame

logger = logging.getLogger("writer_messages")
TICK_US = 1e5  # 10 fps


def frame(cameras: int) -> dict:
    """The columns a simulated robot's frame carries (takeover columns included), with `cameras` 96 px images."""
    f = {"observation.state": np.zeros(6, np.float32), "observation.environment_state": np.zeros(10, np.float32),
         "action": np.zeros(7, np.float32), "takeover.policy_action": np.zeros(7, np.float32),
         "intervention": np.array([False]), "takeover.context": np.array([True]),
         "takeover.ood_distance": np.zeros(1, np.float32), "takeover.ood_measured": np.array([False]),
         "task": "Put the pen into the box."}
    return f | {f"observation.images.cam{k}": np.zeros((96, 96, 3), np.uint8) for k in range(cameras)}


def round_trip_us(message: object, number: int) -> float:
    best = min(timeit.repeat(lambda: pickle.loads(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)),
                             number=number, repeat=5))
    return best / number * 1e6


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000, help="round trips per timing")
    args = ap.parse_args()
    for name, f in (("state lane", frame(0)), ("96 px, two cameras", frame(2))):
        plain, typed = round_trip_us(("frame", f), args.number), round_trip_us(AddFrame(f), args.number)
        logger.info("%s: tuple %.1f us, AddFrame %.1f us (ratio %.2f): %+.1f us, %.3f %% of a 10 fps tick", name,
                    plain, typed, typed / plain, typed - plain, 100 * (typed - plain) / TICK_US)


if __name__ == "__main__":
    main()
