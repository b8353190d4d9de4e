"""Takeover switching and loop cost, beside LeRobot's own `dagger` rollout strategy on the same robot and policy.

Both loops run the simulated robot with a small trained diffusion policy, the sim expert as the teleop, and
the same scripted trigger pattern (>= N press/release switches), each recording its corrections into its own
LeRobotDataset with streaming encoding. The RTOT loop reads the trigger itself; DAgger gets the same pattern as
its two key events (pause, then correct; correct, then resume), injected on the tick before, as if typed.
Reported: policy commands sent on a held tick (must be 0), ticks from release until the policy commands
again (must be 1), tick time median and p99 of each loop on its policy ticks and over all ticks (budget:
within 10 % of DAgger), and the worst tick that flushed the context buffer into the dataset beside the
median (budget 1.5x) and beside the worst of as many operator ticks that flush nothing (what the flush itself
adds). `--full-context` lets the policy drive long enough between takeovers to fill the buffer, so each press
flushes all of it. A tick is timed from reading the robot to the next read, less any pacing sleep. Last, the
writer's drain after the loop (budget 10 s): how far its saves fell behind the operator's hand-backs.

    MUJOCO_GL=egl python benchmarks/takeover_latency.py [--switches 200] [--full-context] [--image-size 64] [--fps 0]
"""

import argparse
import itertools
import logging
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from threading import Event

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

import lerobot.rollout.strategies.dagger as dagger_module
from lerobot.configs import PreTrainedConfig
from lerobot.configs.dataset import DatasetRecordConfig
from lerobot.rollout import DAggerStrategyConfig, RolloutConfig, build_rollout_context
from lerobot.rollout.strategies import DAggerStrategy
from lerobot.rollout.strategies.dagger import DAggerPhase
from lerobot.teleoperators.utils import TeleopEvents

from lerobot_rtot.datasets import DatasetRef
from lerobot_rtot.policy.runner import PolicyRunner
from lerobot_rtot.recording.demos import record_expert_demos
from lerobot_rtot.recording.record import dataset_writer
from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.schema import robot_dataset_features
from lerobot_rtot.takeover.loop import LoopOptions, run_loop
from lerobot_rtot.takeover.recorder import TakeoverRecorder
from lerobot_rtot.takeover.session import recording
from lerobot_rtot.teleoperators.sim_expert import SimExpert, SimExpertConfig
from lerobot_rtot.training.presets import train_policy

logger = logging.getLogger("takeover_latency")


@dataclass
class Ticks:
    """Per-tick start times, pacing sleeps and who was in control."""

    starts: list[float] = field(default_factory=list)
    sleeps: list[float] = field(default_factory=list)
    controller: list[str] = field(default_factory=list)
    drain_s: float = 0.0

    def ms(self) -> np.ndarray:
        """Each tick's cost: from one robot read to the next, less the sleep between them."""
        gaps = np.diff(self.starts)
        slept = np.array(self.sleeps[: len(gaps)] + [0.0] * (len(gaps) - len(self.sleeps)))
        return (gaps - slept) * 1000


def timed_reads(robot, ticks: Ticks, on_read=None) -> None:
    """Time every `get_observation` of `robot` (an instance patch: the benchmark's only instrument)."""
    read = robot.get_observation

    def get_observation():
        ticks.starts.append(time.perf_counter())
        if on_read is not None:
            on_read(len(ticks.starts) - 1)
        return read()

    robot.get_observation = get_observation


class ScriptedTrigger(SimExpert):
    """The sim expert's commands with the trigger held on a scripted pattern."""

    def __init__(self, config: SimExpertConfig, pattern: list[bool]):
        super().__init__(config)
        self.pattern, self.tick = pattern, -1

    def get_action(self):
        self.tick += 1
        return super().get_action()

    def get_teleop_events(self) -> dict[TeleopEvents, bool]:
        return {TeleopEvents.IS_INTERVENTION: self.pattern[self.tick]}


class CallLog:
    """Wraps the policy runner and notes the tick of every policy command."""

    def __init__(self, runner: PolicyRunner, clock):
        self.runner, self.clock, self.calls = runner, clock, []

    def act(self, frame):
        self.calls.append(self.clock())
        return self.runner.act(frame)

    def reset(self):
        self.runner.reset()


def switching_pattern(switches: int, rng: np.random.Generator, policy_ticks: int = 3) -> list[bool]:
    """Presses of 3-7 ticks (DAgger records one tick less; a one-frame episode breaks its metadata), the policy
    driving `policy_ticks` to `policy_ticks` + 5 ticks between them."""
    out: list[bool] = [False] * max(8, policy_ticks)
    while sum(a != b for a, b in itertools.pairwise(out)) < switches:
        out += [True] * int(rng.integers(3, 8)) + [False] * int(rng.integers(policy_ticks, policy_ticks + 6))
    return out


def edges(pattern: list[bool]) -> tuple[list[int], list[int]]:
    """Press ticks (first held) and release ticks (first not held)."""
    presses = [t for t in range(1, len(pattern)) if pattern[t] and not pattern[t - 1]]
    releases = [t for t in range(1, len(pattern)) if pattern[t - 1] and not pattern[t]]
    return presses, releases


def run_rtot(robot_cfg: RtotSimConfig, ckpt: Path, pattern: list[bool], dcfg: DatasetRecordConfig,
             context_s: float, fps: int) -> tuple[Ticks, list[int], int]:
    robot = RtotSim(robot_cfg)
    robot.connect()
    features = robot_dataset_features(robot)
    teleop = ScriptedTrigger(SimExpertConfig(robot_id=robot_cfg.id), pattern)
    teleop.connect()
    policy = CallLog(PolicyRunner(ckpt, features, task=dcfg.single_task, robot_type=robot.name), lambda: teleop.tick)
    ticks = Ticks()
    timed_reads(robot, ticks)
    recorder = TakeoverRecorder(dataset_writer(dcfg, robot, features, takeover=True), dcfg.single_task,
                                len(features["action"]["names"]), context_s=context_s)
    with recording(recorder):
        stats = run_loop(robot, teleop, recorder, features,
                         LoopOptions(fps=fps or dcfg.fps, max_ticks=len(pattern), realtime=fps > 0), policy)
        loop_end = time.perf_counter()
    ticks.drain_s = time.perf_counter() - loop_end  # the writer's backlog: saves still queued when the loop ended
    ticks.controller = stats.controller
    ticks.sleeps = [max(0.0, 1.0 / fps - s) for s in stats.tick_s] if fps else []
    robot.disconnect()
    return ticks, policy.calls, recorder.stats.saved


def run_dagger(robot_cfg: RtotSimConfig, ckpt: Path, pattern: list[bool], dcfg: DatasetRecordConfig,
               fps: int) -> tuple[Ticks, int]:
    """LeRobot's DAgger strategy (corrections only, no smooth handover: a velocity teleop needs none)."""
    policy = PreTrainedConfig.from_pretrained(ckpt)
    policy.pretrained_path = ckpt
    cfg = RolloutConfig(robot=robot_cfg, teleop=SimExpertConfig(robot_id=robot_cfg.id), policy=policy,
                        strategy=DAggerStrategyConfig(num_episodes=len(pattern), smooth_handover=False,
                                                      input_device="pedal"),  # no evdev here: no listener
                        dataset=dcfg, fps=fps or 1000, duration=0, device="cpu", play_sounds=False,
                        return_to_initial_position=False)
    presses, releases = edges(pattern)
    # the same trigger as key events: the tick of each edge and the next one
    keys = {t: "pause_resume" for t in presses} | {t + 1: "correction" for t in presses}
    keys |= {t: "correction" for t in releases} | {t + 1: "pause_resume" for t in releases}
    strategy = DAggerStrategy(cfg.strategy)
    ticks = Ticks()
    ctx = build_rollout_context(cfg, Event())

    def on_read(tick: int) -> None:
        ticks.controller.append(strategy._events.phase.value)
        if tick + 1 in keys:
            strategy._events.request_transition(keys[tick + 1])
        if tick + 1 >= len(pattern):
            strategy._events.stop_recording.set()

    timed_reads(ctx.hardware.robot_wrapper, ticks, on_read)
    sleep = dagger_module.precise_sleep

    def timed_sleep(seconds: float) -> None:
        ticks.sleeps.append(seconds if fps else 0.0)  # unpaced: its 1 ms interval is the only sleep
        sleep(seconds)

    dagger_module.precise_sleep = timed_sleep
    logging.getLogger(dagger_module.__name__).setLevel(logging.ERROR)  # "slower than target FPS", each tick
    try:
        strategy.setup(ctx)
        strategy.run(ctx)
    finally:
        strategy.teardown(ctx)
        dagger_module.precise_sleep = sleep
    return ticks, ctx.data.dataset.meta.total_episodes


def row(name: str, ours: np.ndarray, theirs: np.ndarray, stat, budget: str) -> tuple[str, str, str]:
    a, b = stat(ours), stat(theirs)
    return name, f"{a:.2f} | {b:.2f}", f"ratio {a / b:.3f} {budget}"


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s", force=True)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--switches", type=int, default=200)
    ap.add_argument("--context-s", type=float, default=2.0)
    ap.add_argument("--fps", type=int, default=0, help="pace both loops at this rate like a real robot (0: unpaced)")
    ap.add_argument("--image-size", type=int, default=64, help="both cameras' images, pixels square")
    ap.add_argument("--full-context", action="store_true",
                    help="the policy drives long enough between takeovers to fill the context buffer")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rtot_latency_"))
    robot_cfg = RtotSimConfig(id="bench", task="pen_in_box", image_size=args.image_size)
    record_expert_demos(robot_cfg, "local/bench_demos", work / "demos", episodes=2)
    ckpt = train_policy(DatasetRef("local/bench_demos", work / "demos"), work / "train", "tiny", "--steps=2",
                        "--save_freq=2", tool="lerobot-train")
    fill = round(args.context_s * robot_cfg.fps) + 1 if args.full_context else 3
    pattern = switching_pattern(args.switches, np.random.default_rng(0), fill)
    presses, releases = edges(pattern)

    def dataset(name: str) -> DatasetRecordConfig:
        return DatasetRecordConfig(repo_id=f"local/rollout_{name}", root=str(work / name), fps=robot_cfg.fps,
                                   single_task="bench", streaming_encoding=True, encoder_threads=1,
                                   push_to_hub=False)

    t0 = time.perf_counter()
    ours, calls, saved = run_rtot(robot_cfg, ckpt, pattern, dataset("rtot"), args.context_s, args.fps)
    t1 = time.perf_counter()
    theirs, dagger_saved = run_dagger(robot_cfg, ckpt, pattern, dataset("dagger"), args.fps)
    t2 = time.perf_counter()

    held = np.array(pattern)
    calls = np.array(calls)
    resume = [int(calls[calls >= r].min()) - (r - 1) for r in releases]
    ours_ms, theirs_ms = ours.ms(), theirs.ms()
    n = min(len(ours_ms), len(theirs_ms))
    ours_ms, theirs_ms = ours_ms[:n], theirs_ms[:n]
    ours_policy = ours_ms[np.array(ours.controller[:n]) == "policy"]
    theirs_policy = theirs_ms[np.array(theirs.controller[:n]) == DAggerPhase.AUTONOMOUS.value]
    flush = ours_ms[[p for p in presses if p < n]]
    pressed = set(presses)
    others = ours_ms[[t for t in range(n) if ours.controller[t] == "operator" and t not in pressed]]
    draw = np.random.default_rng(0)  # the worst of as many operator ticks that flush nothing, typically
    worst_of = np.median([draw.choice(others, len(flush), replace=False).max() for _ in range(200)])
    median = np.median(ours_ms)
    dagger_saves = theirs_ms[[r for r in releases if r < n]]  # DAgger saves the correction on this tick
    p99 = lambda x: np.percentile(x, 99)  # noqa: E731
    rows = [
        ("switches (press + release)", f"{len(presses) + len(releases)}", f">= {args.switches}"),
        ("policy commands on held ticks", f"{int(held[calls].sum())}", "0"),
        ("ticks from release to policy command", f"{min(resume)}..{max(resume)}", "1 (DAgger: 2, two key events)"),
        ("episodes saved: rtot | dagger", f"{saved} | {dagger_saved}", f"{len(releases)} takeovers"),
        ("rtot: the writer's drain after the loop, s", f"{ours.drain_s:.1f}",
         f"<= 10 (DAgger saves in the loop: {t2 - t1:.0f} s in all against our {t1 - t0:.0f} s)"),
        row("policy tick median, ms: rtot | dagger", ours_policy, theirs_policy, np.median, "<= 1.10"),
        row("policy tick p99, ms: rtot | dagger", ours_policy, theirs_policy, p99, "<= 1.10"),
        row("any tick median, ms: rtot | dagger", ours_ms, theirs_ms, np.median, "<= 1.10"),
        row("any tick p99, ms: rtot | dagger", ours_ms, theirs_ms, p99, "<= 1.10"),
        row("worst tick, ms: rtot | dagger", ours_ms, theirs_ms, np.max, "(no budget)"),
        ("worst flush (press) tick vs median, ms", f"{flush.max():.2f} vs {median:.2f}",
         f"ratio {flush.max() / median:.2f} <= 1.5"),
        ("  flush ticks median | p90, ms", f"{np.median(flush):.2f} | {np.percentile(flush, 90):.2f}",
         f"{len(flush)} presses"),
        ("  other operator ticks median | p90, ms", f"{np.median(others):.2f} | {np.percentile(others, 90):.2f}",
         f"{len(others)} held ticks"),
        ("  worst flush vs worst of as many other operator ticks", f"{flush.max():.2f} vs {worst_of:.2f}",
         f"ratio {flush.max() / worst_of:.2f} (median of 200 draws)"),
        ("dagger: worst save tick vs its median, ms", f"{dagger_saves.max():.2f} vs {np.median(theirs_ms):.2f}",
         f"ratio {dagger_saves.max() / np.median(theirs_ms):.2f} (reference)"),
    ]
    logging.getLogger().setLevel(logging.INFO)  # libraries above may have raised it
    logger.info("\n%d ticks each, %s; rtot %.0f s, dagger %.0f s; context buffer %.1f s\n%s",
                n, f"paced at {args.fps} Hz" if args.fps else "unpaced", t1 - t0, t2 - t1, args.context_s,
                "\n".join(f"{name:<46} {value:>20}   {ref}" for name, value, ref in rows))


if __name__ == "__main__":
    main()
