"""Takeover switching and loop overhead, on the simulated robot with a small trained diffusion policy.

Over >= N scripted trigger switches: policy commands sent on a tick the trigger was held (must be 0), ticks
from release until the policy commands again (must be 1), the loop's tick time beside a plain autonomous
LeRobot-style tick measured in the same run (observation -> predict_action -> send_action: what DAgger's
AUTONOMOUS phase does; budget: within 10 %), and the worst tick while the context buffer is flushed into the
dataset at a press, beside the median tick (budget 1.5x). Unpaced by default (the sim runs flat out, so the
dataset writer has no idle time to use); `--fps` paces both loops like a real robot.

    MUJOCO_GL=egl python benchmarks/takeover_latency.py [--switches 1000] [--fps 30]
"""

import argparse
import itertools
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.utils.feature_utils import build_dataset_frame

from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.schema import robot_dataset_features
from lerobot_rtot.scripts.demo import train_smoke_policy
from lerobot_rtot.scripts.record import dataset_writer
from lerobot_rtot.sim.demos import record_expert_demos
from lerobot_rtot.takeover.loop import hold_action, run_loop
from lerobot_rtot.takeover.policy_runner import PolicyRunner
from lerobot_rtot.takeover.recorder import TakeoverRecorder
from lerobot_rtot.takeover.session import recording
from lerobot_rtot.takeover.trigger import Trigger

logger = logging.getLogger("takeover_latency")


class SwitchingTeleop:
    """Holds the trigger on a scripted pattern; its command is "stand still"."""

    feedback_features: dict = {}

    def __init__(self, pattern: list[bool], action: dict[str, float]):
        self.pattern, self.action, self.tick = pattern, action, -1

    def get_action(self):
        self.tick += 1
        return dict(self.action)

    def get_trigger(self):
        return self.pattern[self.tick]


class CallLog:
    """Wraps the policy runner and notes the tick of every policy command."""

    def __init__(self, runner: PolicyRunner, clock):
        self.runner, self.clock, self.calls, self.durations = runner, clock, [], []

    def act(self, frame):
        self.calls.append(self.clock())
        start = time.perf_counter()
        action = self.runner.act(frame)
        self.durations.append(time.perf_counter() - start)
        return action

    def reset(self):
        self.runner.reset()


def switching_pattern(switches: int, rng: np.random.Generator) -> list[bool]:
    out: list[bool] = []
    while sum(a != b for a, b in itertools.pairwise(out)) < switches:
        out += [False] * int(rng.integers(3, 9)) + [True] * int(rng.integers(2, 7))
    return [*out, False, False]


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--switches", type=int, default=1000)
    ap.add_argument("--context-s", type=float, default=2.0)
    ap.add_argument("--encoder-threads", type=int, default=1, help="video encoder threads (None: all cores)")
    ap.add_argument("--fps", type=int, default=0, help="pace the loop at this rate like a real robot (0: unpaced)")
    ap.add_argument("--torch-threads", type=int, default=None, help="intra-op threads for inference")
    args = ap.parse_args()
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    work = Path(tempfile.mkdtemp(prefix="rtot_latency_"))
    robot_cfg = RtotSimConfig(id="bench", task="pen_in_box", image_size=64)
    record_expert_demos(robot_cfg, "local/bench_demos", work / "demos", episodes=2)
    ckpt = train_smoke_policy(work / "demos", "local/bench_demos", work / "train", steps=2)

    robot = RtotSim(robot_cfg)
    robot.connect()
    features = robot_dataset_features(robot)
    runner = PolicyRunner(ckpt, features, task="bench", robot_type=robot.name)
    pattern = switching_pattern(args.switches, np.random.default_rng(0))
    teleop = SwitchingTeleop(pattern, hold_action({k: 0.0 for k in robot.action_features}))
    policy = CallLog(runner, lambda: teleop.tick)
    writer = dataset_writer(DatasetRecordConfig(repo_id="local/bench", root=str(work / "takeovers"), fps=10,
                                                 encoder_threads=args.encoder_threads),
                             robot, features, takeover=True)
    recorder = TakeoverRecorder(writer, "bench", len(features["action"]["names"]), context_s=args.context_s)
    t0 = time.perf_counter()
    with recording(recorder):
        stats = run_loop(robot, teleop, recorder, features, fps=args.fps or 10, max_ticks=len(pattern),
                         trigger=Trigger(), policy=policy, realtime=args.fps > 0)
    loop_s = time.perf_counter() - t0

    # switching: no policy command on a held tick; after a release the policy commands on the very next tick
    held = np.array(pattern)
    calls = np.array(policy.calls)
    after_press = int(held[calls].sum())
    releases = [t for t in range(1, len(pattern)) if held[t - 1] and not held[t]]
    resume = [int(calls[calls >= r].min()) - (r - 1) for r in releases]
    presses = [t for t in range(1, len(pattern)) if held[t] and not held[t - 1]]
    switches = len(presses) + len(releases)

    # the plain autonomous tick, same robot and policy, same number of ticks, measured right after
    runner.reset()
    plain = []
    for _ in range(stats.policy_ticks):
        start = time.perf_counter()
        frame = build_dataset_frame(features, robot.get_observation(), "observation")
        robot.send_action(runner.act(frame))
        plain.append(time.perf_counter() - start)
        if args.fps:
            time.sleep(max(0.0, 1.0 / args.fps - plain[-1]))
    robot.disconnect()

    tick = np.array(stats.tick_s) * 1000
    ctrl = np.array(stats.controller)
    loop_policy = tick[ctrl == "policy"]
    plain = np.array(plain) * 1000
    flush = tick[presses]
    release = tick[releases]
    act_ms = dict(zip(policy.calls, np.array(policy.durations) * 1000, strict=True))
    release_act = np.array([act_ms[r] for r in releases])  # fresh inference after the queues were reset
    median = np.median(tick)
    rows = [
        ("switches (press + release)", f"{switches}", f">= {args.switches}"),
        ("policy commands on held ticks", f"{after_press}", "0"),
        ("ticks from release to policy command", f"{min(resume)}..{max(resume)}", "1"),
        ("policy tick median, ms: loop | plain", f"{np.median(loop_policy):.2f} | {np.median(plain):.2f}",
         f"ratio {np.median(loop_policy) / np.median(plain):.3f} <= 1.10"),
        ("policy tick p99, ms: loop | plain",
         f"{np.percentile(loop_policy, 99):.2f} | {np.percentile(plain, 99):.2f}",
         f"ratio {np.percentile(loop_policy, 99) / np.percentile(plain, 99):.3f} <= 1.10"),
        ("worst flush (press) tick vs median, ms", f"{flush.max():.2f} vs {median:.2f}",
         f"ratio {flush.max() / median:.2f} <= 1.5"),
        ("worst release tick (episode saved) vs median, ms", f"{release.max():.2f} vs {median:.2f}",
         f"ratio {release.max() / median:.2f} (no budget)"),
        ("  of which policy inference: median | max, ms", f"{np.median(release_act):.2f} | {release_act.max():.2f}",
         "a new chunk after the reset"),
    ]
    logging.getLogger().setLevel(logging.INFO)  # libraries above may have raised it
    logger.info("\n%d ticks (%d policy, %d operator) in %.0f s; %d episodes, %d context frames each at most\n%s",
                stats.ticks, stats.policy_ticks, stats.operator_ticks, loop_s, len(recorder.stats.saved),
                recorder.buffer.capacity,
                "\n".join(f"{name:<50} {value:>22}   {ref}" for name, value, ref in rows))


if __name__ == "__main__":
    main()
