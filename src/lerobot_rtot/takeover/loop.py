"""The record / takeover control loop, one tick at a time.

Each tick reads the robot and the teleop (its action and trigger), then either the operator's command goes to
the robot (trigger engaged: recorded) or the policy's (its frame goes to the context buffer), or, with no
policy and no trigger, the robot holds still (an idle tick: not recorded). The trigger is read before anything
is sent, so a press takes over in the same tick and a release hands back in the same tick, the policy's
queues reset first so no chunk planned before the takeover is replayed; the finished episode is handed to the
writer only after that first policy command. With `release_ends_rollout` a release ends the rollout instead
(RaC's protocol: the operator finishes the task, then the scene is reset).

Actions and observations pass through LeRobot's three record-loop processors as `lerobot-record` applies them
(`Processors`, identity by default): the teleop's action through the teleop action processor, every command
through the robot action processor, the observation through the robot observation processor before it is
recorded or given to the policy.

Velocity teleops need no handover. An absolute-position leader arm (an SO-101 leader: feedback features plus
torque control) is first driven to the follower's pose at a press, as LeRobot's DAgger does, so taking over
does not jump; its torque is released for the operator and re-enabled at the release.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from lerobot.common.control_utils import teleop_smooth_move_to, teleop_supports_feedback
from lerobot.processor import IdentityProcessorStep, RobotProcessorPipeline, make_default_processors
from lerobot.robots.robot import Robot
from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.teleoperators.utils import TeleopEvents
from lerobot.utils.feature_utils import build_dataset_frame
from lerobot.utils.robot_utils import precise_sleep

from ..policy.runner import PolicyRunner
from .ood_alert import OodAlert
from .recorder import Ending, TakeoverRecorder
from .trigger import Edge, Trigger


class TeleopLost(RuntimeError):
    """The teleoperator failed or disconnected; the unfinished episode was dropped, saved ones are intact."""


def intervening(teleop: Teleoperator) -> bool:
    """The operator's trigger as LeRobot's teleops report it: `TeleopEvents.IS_INTERVENTION` in
    `get_teleop_events()` (LeRobot's gamepad and keyboard_ee teleops, and every teleop of this package)."""
    events = teleop.get_teleop_events() if hasattr(teleop, "get_teleop_events") else {}
    if TeleopEvents.IS_INTERVENTION not in events:
        raise TypeError(f"teleoperator {type(teleop).__name__} reports no intervention (TeleopEvents."
                        "IS_INTERVENTION from get_teleop_events()), so it cannot take over; use one that does, e.g. "
                        "--teleop.type=gamepad, rtot_gamepad, rtot_keyboard, or rtot_sim_operator in simulation")
    return bool(events[TeleopEvents.IS_INTERVENTION])


def hold_action(action: dict[str, Any]) -> dict[str, Any]:
    """Stand still: zero every velocity, keep every position (the gripper stays as it is)."""
    return {k: (0.0 if k.endswith(".vel") else v) for k, v in action.items()}


@dataclass(frozen=True)
class Processors:
    """`lerobot-record`'s pipelines (`make_default_processors()`: identity). The dataset keeps what the robot
    reports it applied (a LeRobot robot returns the clipped action), unless the robot action processor maps
    actions into another space (an end-effector teleop on a joint-space arm): then it keeps the processed
    teleop action, as `lerobot-record` does."""

    teleop_action: RobotProcessorPipeline
    robot_action: RobotProcessorPipeline
    robot_observation: RobotProcessorPipeline

    @classmethod
    def default(cls) -> Processors:
        return cls(*make_default_processors())

    @cached_property  # asked every tick; the pipelines do not change
    def maps_actions(self) -> bool:
        return not all(isinstance(step, IdentityProcessorStep) for step in self.robot_action.steps)

    def send(self, robot: Robot, action: dict[str, Any], obs: dict[str, Any]) -> dict[str, Any]:
        """Send `action` (in the dataset's action space); return the action to record."""
        applied = robot.send_action(self.robot_action((action, obs)))
        return action if self.maps_actions else applied


@dataclass
class LoopOptions:
    """How one run of the loop goes; the pieces it drives (robot, teleop, recorder, policy) are its arguments."""

    fps: int
    max_ticks: int
    # each release ends an episode (context + takeover); else the ticks held across the whole run form one
    # trigger-gated demonstration, ended by the caller with `recorder.end(Ending.EPISODE_END)`
    takeover: bool = True
    trigger_mode: str = "hold"  # hold | toggle (a fresh trigger each run: a run starts released)
    # a release ends the run (RaC: the operator recovers, finishes the task, and the scene is reset) instead of
    # handing back to the policy; the robot holds still on the release tick
    release_ends_rollout: bool = False
    realtime: bool = False  # sleep out each tick's period (a real robot); a simulation runs as fast as it steps
    handover_s: float = 2.0  # an absolute-position leader arm's move to the follower at a press (0: off)
    # a takeover under way at `max_ticks` goes on this long, for the operator to finish the correction
    overtime_s: float = 0.0
    keep_unfinished: bool = True  # keep a takeover the clock cut while the operator drove (else discard it)
    stop: Callable[[], bool] | None = None  # asked after every tick: True ends the run early
    on_tick: Callable[[dict[str, Any]], None] | None = None  # each tick's facts, e.g. to a live view
    ood_alert: OodAlert | None = None  # the live OOD alert on the policy's distance
    processors: Processors = field(default_factory=Processors.default)


@dataclass
class LoopStats:
    ticks: int = 0
    policy_ticks: int = 0
    operator_ticks: int = 0
    idle_ticks: int = 0
    presses: int = 0
    tick_s: list[float] = field(default_factory=list)
    controller: list[str] = field(default_factory=list)  # per tick: "policy" | "operator" | "idle"


def run_loop(robot: Robot, teleop: Teleoperator, recorder: TakeoverRecorder, features: dict[str, dict],
             options: LoopOptions, policy: PolicyRunner | None = None) -> LoopStats:
    """Run one rollout (or one demo episode) for at most `options.max_ticks`, with or without a policy."""
    o, stats, trigger = options, LoopStats(), Trigger(options.trigger_mode)
    fps, proc, ood_alert, takeover = o.fps, o.processors, o.ood_alert, o.takeover
    action_names = features["action"]["names"]
    last_sent: dict[str, Any] | None = None
    limit = o.max_ticks + (round(o.overtime_s * fps) if takeover else 0)
    tick, stopped = 0, False
    while tick < o.max_ticks or (tick < limit and trigger.engaged):
        start = time.perf_counter()
        t = tick / fps
        recorder.poll()  # a writer that died stops the recording now, not at the end
        obs = robot.get_observation()
        frame = build_dataset_frame(features, proc.robot_observation(obs), "observation")
        ood = math.nan
        try:
            operator_action = proc.teleop_action((teleop.get_action(), obs))
            edge = trigger.update(intervening(teleop))
        except Exception as e:
            trigger.force_release()
            recorder.drop(f"the teleoperator failed mid-episode ({e!r})")
            raise TeleopLost(f"teleoperator {type(teleop).__name__} failed: {e!r}") from e
        actuated = edge is not None and teleop_supports_feedback(teleop)
        if edge is Edge.RELEASE:
            if policy is not None:
                policy.reset()
            if actuated:
                teleop.enable_torque()  # the leader holds still until the next takeover
            if takeover and o.release_ends_rollout:
                proc.send(robot, hold_action(last_sent or operator_action), obs)
                recorder.end(Ending.RELEASE)
                break
        elif edge is Edge.PRESS:
            stats.presses += 1
            if ood_alert is not None:
                ood_alert.reset()
            if actuated and o.handover_s > 0:
                follower = {k: obs[k] for k in teleop.feedback_features if k in obs}
                teleop_smooth_move_to(teleop, follower, duration_s=o.handover_s, fps=fps)
                teleop.disable_torque()
                operator_action = proc.teleop_action((teleop.get_action(), obs))  # the leader now at the follower
        if trigger.engaged:
            sent = proc.send(robot, operator_action, obs)
            recorder.operator_frame({**frame, **build_dataset_frame(features, sent, "action")}, t)
            stats.operator_ticks += 1
            who = "operator"
        elif policy is not None:
            sent = proc.send(robot, policy.act(frame), obs)
            ood = getattr(policy, "ood_distance", math.nan)
            if ood_alert is not None:
                ood_alert.update(ood, t)
            action_frame = build_dataset_frame(features, sent, "action")
            recorder.policy_frame({**frame, **action_frame}, action_frame["action"], ood_distance=ood)
            stats.policy_ticks += 1
            who = "policy"
        else:
            sent = proc.send(robot, hold_action(last_sent or operator_action), obs)
            stats.idle_ticks += 1
            who = "idle"
        if edge is Edge.RELEASE and takeover:
            recorder.end(Ending.RELEASE)  # after the policy's first command: the save must not delay it
        last_sent = sent
        stats.ticks += 1
        stats.controller.append(who)
        if o.on_tick is not None:
            o.on_tick({"tick": tick, "t": t, "controller": who, "observation": obs,
                     "action": np.array([sent[k] for k in action_names], np.float32),
                     "buffer_fill": recorder.context_fill,
                     "ood_distance": ood, "ood_alert": ood_alert is not None and ood_alert.active,
                     "ood_threshold": ood_alert.threshold if ood_alert is not None else math.nan})
        stats.tick_s.append(time.perf_counter() - start)
        if o.stop is not None and o.stop():
            stopped = True
            break
        if o.realtime:
            precise_sleep(max(0.0, 1.0 / fps - (time.perf_counter() - start)))
        tick += 1
    if takeover and trigger.engaged:  # the rollout ended under the operator's hand
        if stopped or o.keep_unfinished:
            recorder.end(Ending.ROLLOUT_END if stopped else Ending.TIME_LIMIT)
        else:
            recorder.discard("cut by the time limit while the operator drove (--keep_unfinished_takeovers=false)")
        trigger.force_release()
        if policy is not None:
            policy.reset()
    return stats
