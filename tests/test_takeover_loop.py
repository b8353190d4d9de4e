"""Takeover loop with a mock robot, teleop and policy: exact frame accounting and safe failure."""

import contextlib
import shutil
import sys
import time
import wave
from collections.abc import Iterator
from dataclasses import replace
from functools import cached_property
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets import LeRobotDataset
from lerobot.processor import ObservationProcessorStep, RobotActionProcessorStep
from lerobot.robots.config import RobotConfig
from lerobot.robots.robot import Robot
from lerobot.teleoperators.utils import TeleopEvents
from torchcodec.decoders import VideoDecoder

from lerobot_rtot.datasets.commit import needs_repair, repair
from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.schema import (
    CONTEXT,
    INTERVENTION,
    OOD_DISTANCE,
    OOD_MEASURED,
    POLICY_ACTION,
    robot_dataset_features,
)
from lerobot_rtot.takeover.alert_sound import AlertSound
from lerobot_rtot.takeover.context_buffer import context_capacity
from lerobot_rtot.takeover.loop import LoopOptions, LoopStats, Processors, TeleopLost, intervening, run_loop
from lerobot_rtot.takeover.ood_alert import OodAlert
from lerobot_rtot.takeover.recorder import Ending, TakeoverRecorder
from lerobot_rtot.takeover.session import recording
from lerobot_rtot.takeover.trigger import Edge, Trigger
from lerobot_rtot.takeover.writer import DatasetWriter
from stand_ins import command_on_path
from synthetic import nan_free

FPS = 10
OPERATOR, POLICY = 1000.0, -1.0  # action values tell who commanded a frame, and at which tick


class MockRobot(Robot):
    """One position sensor counting ticks, one velocity actuator; keeps every command it receives."""

    config_class = RobotConfig
    name = "mock_rtot"

    def __init__(self, fail_at: int | None = None):
        self.sent: list[float] = []
        self.fail_at = fail_at

    @cached_property
    def observation_features(self):
        return {"tick.pos": float}

    @cached_property
    def action_features(self):
        return {"x.vel": float}

    is_connected = True
    is_calibrated = True

    def connect(self, calibrate=True): ...
    def calibrate(self): ...
    def configure(self): ...
    def disconnect(self): ...

    def get_observation(self):
        if self.fail_at is not None and len(self.sent) == self.fail_at:
            raise KeyboardInterrupt
        return {"tick.pos": float(len(self.sent))}

    def send_action(self, action):
        self.sent.append(action["x.vel"])
        return action


class ScriptedTeleop:
    """Trigger pattern given per tick; its action encodes the tick. Raises at `fail_at` if set."""

    feedback_features: dict = {}

    def __init__(self, pattern: list[bool], fail_at: int | None = None):
        self.pattern, self.tick, self.fail_at = pattern, -1, fail_at

    def get_action(self):
        self.tick += 1
        if self.tick == self.fail_at:
            raise ConnectionError("teleop unplugged")
        return {"x.vel": OPERATOR + self.tick}

    def get_teleop_events(self):
        return {TeleopEvents.IS_INTERVENTION: self.pattern[self.tick]}


class CountingPolicy:
    def __init__(self, robot: MockRobot):
        self.robot, self.resets, self.acts_since_reset = robot, 0, 0

    def act(self, frame):
        self.acts_since_reset += 1
        return {"x.vel": POLICY * (len(self.robot.sent) + 1)}  # -(tick + 1)

    def reset(self):
        self.resets += 1
        self.acts_since_reset = 0


def make_dataset(tmp_path, robot):
    features = robot_dataset_features(robot)
    return DatasetWriter(dict(repo_id="local/mock", fps=FPS, features=features, root=tmp_path / "ds",
                              robot_type=robot.name, use_videos=False)), features


def pattern(*runs: tuple[bool, int]) -> list[bool]:
    return [v for v, n in runs for _ in range(n)]


def drive(robot, rec, features, trig: list[bool], policy=None, teleop=None, **options) -> LoopStats:
    """One run of the loop, the trigger pressed on the ticks `trig` marks (by a scripted teleop by default)."""
    return run_loop(robot, teleop or ScriptedTeleop(trig), rec, features,
                    LoopOptions(fps=FPS, max_ticks=len(trig), **options), policy)


def frames(root) -> dict[str, np.ndarray]:
    ds = LeRobotDataset("local/mock", root=root)
    cols = ds.hf_dataset.with_format("numpy")
    out = {k: np.asarray(cols[k]).reshape(ds.num_frames, -1)
           for k in ("observation.state", "action", INTERVENTION, CONTEXT, POLICY_ACTION)}
    return {**out, "episode_index": np.asarray(cols["episode_index"])}


def test_context_and_takeover_frames_are_exact(tmp_path):
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    policy = CountingPolicy(robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=2.0)
    trig = pattern((False, 30), (True, 7), (False, 5), (True, 4), (False, 3))
    with recording(rec):
        stats = drive(robot, rec, features, trig, policy)
    assert [e.context_frames for e in rec.stats.kept] == [20, 5]  # min(buffer of 2 s, policy ticks before)
    assert [e.operator_frames for e in rec.stats.kept] == [7, 4]  # every tick held
    f = frames(tmp_path / "ds")
    ticks = f["observation.state"][:, 0].astype(int)
    expected = [*range(10, 37), *range(37, 46)]  # ep 0: ticks 10..36, ep 1: ticks 37..45
    assert ticks.tolist() == expected  # nothing lost or duplicated at either edge
    ctx, op = f[CONTEXT][:, 0], f[INTERVENTION][:, 0]
    assert (ctx == ~op).all() and ctx.sum() == 25 and op.sum() == 11
    np.testing.assert_array_equal(f["action"][ctx, 0], f[POLICY_ACTION][ctx, 0])  # context: the policy's own actions
    assert (f["action"][ctx, 0] == -(ticks[ctx] + 1)).all() and (f["action"][op, 0] == OPERATOR + ticks[op]).all()
    assert (f[POLICY_ACTION][op] == 0).all()
    assert nan_free(tmp_path / "ds") == []  # no NaN sentinel in any file: stats.json is JSON
    # the robot got the operator's command on the press tick and the policy's on the release tick
    assert robot.sent[30] == OPERATOR + 30 and robot.sent[29] == -30
    assert robot.sent[37] == -38 and policy.resets == 2
    assert stats.presses == 2 and stats.operator_ticks == 11 and stats.policy_ticks == len(trig) - 11
    meta = read_episode_meta(tmp_path / "ds")
    assert meta[0]["takeover_start_s"] == pytest.approx(3.0) and meta[0]["takeover_stop_s"] == pytest.approx(3.7)


def test_a_takeover_keeps_its_rollouts_facts_and_none_of_the_rollout_before(tmp_path):
    """Each rollout starts with `new_rollout`: a press early in the second rollout opens with its own context only
    (not the first rollout's last seconds), and each takeover names the rollout (and trial) it corrected."""
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    policy = CountingPolicy(robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=2.0, meta={"round": "a"})
    with recording(rec):
        for rollout, trig in enumerate([pattern((False, 30), (True, 5), (False, 2)), pattern((False, 3), (True, 5))]):
            rec.new_rollout(rollout=rollout, trial={"seed": 100 + rollout})
            drive(robot, rec, features, trig, policy)
    assert [e.context_frames for e in rec.stats.kept] == [20, 3]  # 2 s, then only the second rollout's 3 ticks
    meta = read_episode_meta(tmp_path / "ds")
    assert [(m["round"], m["rollout"], m["trial"]["seed"]) for m in meta.values()] == [("a", 0, 100), ("a", 1, 101)]


class Scale(RobotActionProcessorStep):
    """A processor that changes the action: every value times `k`."""

    def __init__(self, k: float):
        self.k = k

    def action(self, action):
        return {n: v * self.k for n, v in action.items()}

    def transform_features(self, features):
        return features


class Shift(ObservationProcessorStep):
    def observation(self, observation):
        return {n: v + 1000.0 for n, v in observation.items()}

    def transform_features(self, features):
        return features


@pytest.mark.slow
@pytest.mark.parametrize("where", ["teleop action", "robot action", "observation"])
def test_actions_and_observations_go_through_lerobots_processors(tmp_path, where):
    """As lerobot-record: the teleop's action through the teleop action processor (recorded processed), every
    command through the robot action processor (the robot gets it processed; the dataset keeps the action in
    its own space), the observation through the observation processor before it is recorded."""
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0)
    d = Processors.default()
    proc = {"teleop action": replace(d, teleop_action=replace(d.teleop_action, steps=[Scale(10.0)])),
            "robot action": replace(d, robot_action=replace(d.robot_action, steps=[Scale(10.0)])),
            "observation": replace(d, robot_observation=replace(d.robot_observation, steps=[Shift()]))}[where]
    trig = pattern((False, 12), (True, 6), (False, 2))
    with recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot), processors=proc)
    f = frames(tmp_path / "ds")
    op = f[INTERVENTION][:, 0]
    ticks = np.arange(2, 18)  # the 10-frame context (1 s) and the 6 operator ticks
    np.testing.assert_array_equal(f["observation.state"][:, 0], ticks + (1000 if where == "observation" else 0))
    teleop_scale = 10.0 if where == "teleop action" else 1.0
    np.testing.assert_array_equal(f["action"][op, 0], teleop_scale * (OPERATOR + ticks[op]))
    np.testing.assert_array_equal(f["action"][~op, 0], -(ticks[~op] + 1.0))
    robot_scale = 10.0 if where == "robot action" else 1.0
    assert robot.sent[12:18] == [robot_scale * teleop_scale * (OPERATOR + t) for t in range(12, 18)]
    assert robot.sent[:2] == [robot_scale * -1.0, robot_scale * -2.0]


def test_a_teleop_without_lerobots_intervention_signal_is_refused_with_the_fix():
    class NoEvents:
        def get_action(self):
            return {}

    with pytest.raises(TypeError, match=r"IS_INTERVENTION.*--teleop\.type="):
        intervening(NoEvents())


def test_policy_queues_reset_before_it_acts_again(tmp_path):
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    policy = CountingPolicy(robot)
    seen = []
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0)
    trig = pattern((False, 4), (True, 3), (False, 4))
    with recording(rec):
        drive(robot, rec, features, trig, policy,
              on_tick=lambda info: seen.append((info["controller"], policy.acts_since_reset)))
    assert [c for c, _ in seen] == ["policy"] * 4 + ["operator"] * 3 + ["policy"] * 4
    assert seen[7] == ("policy", 1)  # first policy tick after release acts on fresh queues


def test_a_release_that_ends_the_rollout_saves_the_takeover_and_sends_no_policy_command(tmp_path):
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    policy = CountingPolicy(robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0)
    trig = pattern((False, 4), (True, 3), (False, 4))
    with recording(rec):
        stats = drive(robot, rec, features, trig, policy, release_ends_rollout=True)
    assert stats.controller == ["policy"] * 4 + ["operator"] * 3  # the release tick ends it
    assert robot.sent[-1] == 0.0 and len(robot.sent) == 8  # held still there, the policy not asked again
    f = frames(tmp_path / "ds")
    assert f[INTERVENTION].ravel().tolist() == [0.0] * 4 + [1.0] * 3



@pytest.mark.parametrize("keep_unfinished", [True, False])
def test_a_takeover_at_the_time_limit_runs_on_to_finish_and_one_the_clock_cuts_is_kept_or_discarded(
        tmp_path, keep_unfinished):
    """--takeover_overtime_s: the operator's correction under way at the limit goes on to the release; past the
    overtime the clock cuts it, and --keep_unfinished_takeovers decides whether that half correction is kept."""
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=0.5)
    finished = pattern((False, 6), (True, 8), (False, 6))  # released 4 ticks past the 10-tick limit
    unfinished = pattern((False, 7), (True, 13))  # held past the overtime
    options = dict(fps=FPS, max_ticks=10, overtime_s=0.5, keep_unfinished=keep_unfinished)
    with recording(rec):
        first = run_loop(robot, ScriptedTeleop(finished), rec, features, LoopOptions(**options), CountingPolicy(robot))
        second = run_loop(robot, ScriptedTeleop(unfinished), rec, features, LoopOptions(**options),
                          CountingPolicy(robot))
    assert first.controller == ["policy"] * 6 + ["operator"] * 8 + ["policy"]  # ran 5 ticks over, to the release
    assert second.ticks == 15 and second.controller[7:] == ["operator"] * 8  # the overtime, then the clock
    assert [e.operator_frames for e in rec.stats.kept] == ([8, 8] if keep_unfinished else [8])
    assert rec.stats.discarded == (0 if keep_unfinished else 1)
    meta = read_episode_meta(tmp_path / "ds")
    assert [m["reason"] for m in meta.values()] == (["release", "time_limit"] if keep_unfinished else ["release"])

def test_trigger_gated_demo_has_no_idle_ticks(tmp_path):
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1)
    trig = pattern((False, 3), (True, 5), (False, 4), (True, 6), (False, 2))
    with recording(rec):
        stats = drive(robot, rec, features, trig, takeover=False)
        rec.end(Ending.EPISODE_END)
    f = frames(tmp_path / "ds")
    assert f["observation.state"][:, 0].astype(int).tolist() == [*range(3, 8), *range(12, 18)]
    assert f[INTERVENTION].all() and not f[CONTEXT].any() and len(set(f["episode_index"])) == 1
    assert stats.idle_ticks == 9 and all(robot.sent[i] == 0.0 for i in range(3))  # idle: hold still, not recorded


def test_toggle_trigger_and_short_presses(tmp_path):
    t = Trigger("toggle")
    edges = [t.update(p) for p in [False, True, True, False, False, True, False]]
    assert edges == [None, Edge.PRESS, None, None, None, Edge.RELEASE, None]
    with pytest.raises(ValueError, match="choose one of"):
        Trigger("double_tap")
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0, min_operator_s=0.3)
    trig = pattern((False, 5), (True, 2), (False, 5), (True, 3), (False, 1))
    with recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot))
    assert rec.stats.discarded == 1 and [e.operator_frames for e in rec.stats.kept] == [3]
    assert LeRobotDataset("local/mock", root=tmp_path / "ds").num_episodes == 1


def test_one_frame_episodes_are_never_saved(tmp_path):
    """A one-tick press with no context would be a one-frame episode, which LeRobot's streaming video
    encoder cannot write statistics for; it is discarded like a too-short takeover."""
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1)
    trig = pattern((False, 2), (True, 1), (False, 3), (True, 2), (False, 1))
    with recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot))
    assert rec.stats.discarded == 1 and [e.operator_frames for e in rec.stats.kept] == [2]
    assert LeRobotDataset("local/mock", root=tmp_path / "ds").num_episodes == 1


def test_teleop_failure_mid_takeover_keeps_saved_episodes(tmp_path):
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0)
    trig = pattern((False, 10), (True, 4), (False, 10), (True, 10))
    with pytest.raises(TeleopLost), recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot), teleop=ScriptedTeleop(trig, fail_at=28))
    loaded = LeRobotDataset("local/mock", root=tmp_path / "ds")
    assert loaded.num_episodes == 1 and loaded.num_frames == 10 + 4 and rec.stats.dropped == 1


@pytest.mark.slow
def test_ctrl_c_mid_takeover_keeps_saved_episodes(tmp_path):
    robot = MockRobot(fail_at=30)
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=0.5)
    trig = pattern((False, 10), (True, 4), (False, 10), (True, 10))
    with pytest.raises(KeyboardInterrupt), recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot))
    loaded = LeRobotDataset("local/mock", root=tmp_path / "ds")
    assert loaded.num_episodes == 1 and loaded.num_frames == 5 + 4
    assert loaded[0][INTERVENTION].item() is False  # the first frame is context


@pytest.mark.slow
def test_a_writer_that_dies_stops_the_recording_at_the_next_tick(tmp_path):
    import os
    import signal

    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=0.5)
    trig = pattern((False, 10), (True, 4), (False, 200))

    def kill_writer_once_saved(tick: dict) -> None:
        if tick["tick"] == 30:
            while not ds.on_disk:  # the takeover is on disk
                ds.poll()
                time.sleep(0.05)
            os.kill(ds._proc.pid, signal.SIGKILL)
            ds._proc.join()

    with pytest.raises(RuntimeError, match="the dataset writer process died"), recording(rec):
        drive(robot, rec, features, trig, CountingPolicy(robot), on_tick=kill_writer_once_saved)
    assert len(robot.sent) == 31  # the tick after the kill never reached the robot
    assert ds.on_disk == [0]


@pytest.mark.slow
def test_a_writer_killed_while_closing_ends_the_close_with_the_repair_line(tmp_path):
    import os
    import signal
    import threading

    ds, _ = make_dataset(tmp_path, MockRobot())
    os.kill(ds._proc.pid, signal.SIGSTOP)  # busy: it cannot answer the close before it is killed
    threading.Timer(1.0, os.kill, (ds._proc.pid, signal.SIGKILL)).start()
    with pytest.raises(RuntimeError, match=r"writer process died.*--operation\.type=repair"):
        ds.close()  # it waited on the writer's answer for ever


def test_a_save_acknowledged_during_a_queue_put_is_still_reported(tmp_path):
    """The writer's news is taken by whichever poll comes first: the tick's or the one in a queue put."""
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=0.5)
    trig = pattern((False, 3), (True, 3), (False, 1))
    drive(robot, rec, features, trig, CountingPolicy(robot))
    deadline = time.monotonic() + 60
    while not ds.on_disk:  # a put (not the recorder's poll) takes the acknowledgement
        ds.clear_episode()
        assert time.monotonic() < deadline, "the episode was never saved"
        time.sleep(0.05)
    rec.poll()
    assert rec.stats.saved == 1
    rec.close()
    assert rec.stats.saved == 1


def test_the_context_is_bounded_by_seconds_and_memory_over_long_rollouts(tmp_path):
    frame = {"img": np.zeros((32, 32, 3), np.uint8)}
    assert context_capacity(2.0, 10, frame) == 20 and context_capacity(0.0, 10, frame) == 0
    assert context_capacity(100.0, 10, frame, max_memory_mb=1) == 2**20 // frame["img"].nbytes
    with pytest.raises(ValueError, match="context_s"):
        TakeoverRecorder(None, "t", 1, context_s=-1.0)
    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=2.0)
    with recording(rec):  # LeRobot's RolloutRingBuffer miscounts bytes this long and ends up holding one frame
        drive(robot, rec, features, pattern((False, 2000), (True, 3)), CountingPolicy(robot))
    assert [e.context_frames for e in rec.stats.kept] == [20]
    assert frames(tmp_path / "ds")["observation.state"][:, 0].astype(int).tolist() == list(range(1980, 2003))


class LeaderArm(ScriptedTeleop):
    """An actuated position leader (like an SO-101 leader): feedback moves it, torque can be released."""

    feedback_features = {"x.vel": float}

    def __init__(self, pattern):
        super().__init__(pattern)
        self.pose, self.torque, self.log = 5.0, True, []

    def get_action(self):
        self.tick += 1
        return {"x.vel": self.pose}

    def send_feedback(self, feedback):
        self.pose = feedback["x.vel"]

    def enable_torque(self):
        self.torque = True
        self.log.append(("torque", True, self.tick))

    def disable_torque(self):
        self.torque = False
        self.log.append(("torque", False, self.tick))

    def get_teleop_events(self):
        return {TeleopEvents.IS_INTERVENTION: self.pattern[min(self.tick, len(self.pattern) - 1)]}


def test_a_position_leader_is_brought_to_the_follower_before_it_takes_over(tmp_path):
    class Follower(MockRobot):
        @cached_property
        def observation_features(self):
            return {"tick.pos": float, "x.vel": float}

        def get_observation(self):
            return {"tick.pos": float(len(self.sent)), "x.vel": 2.0}  # the follower sits at 2.0

    robot = Follower()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1)
    leader = LeaderArm(pattern((False, 3), (True, 3), (False, 2)))
    with recording(rec):
        run_loop(robot, leader, rec, features, LoopOptions(fps=100, max_ticks=8, handover_s=0.05),
                 CountingPolicy(robot))
    assert robot.sent[3] == pytest.approx(2.0)  # the first operator command is the follower's own pose: no jump
    assert [entry[:2] for entry in leader.log] == [("torque", True), ("torque", False), ("torque", True)]


def test_ood_distances_are_recorded_and_alert_on_crossing(tmp_path):
    class ScoredPolicy(CountingPolicy):
        """Its OOD distance rises with the tick: 0, 1, 2, ..."""

        def act(self, frame):
            self.ood_distance = float(len(self.robot.sent))
            return super().act(frame)

    robot = MockRobot()
    ds, features = make_dataset(tmp_path, robot)
    rec = TakeoverRecorder(ds, "t", 1, context_s=1.0)
    requests = []
    alert = OodAlert(threshold=3.5, request_takeover=requests.append)
    trig = pattern((False, 6), (True, 3), (False, 4))
    with recording(rec):
        drive(robot, rec, features, trig, ScoredPolicy(robot), ood_alert=alert)
    f = frames(tmp_path / "ds")
    ds_ood = LeRobotDataset("local/mock", root=tmp_path / "ds").hf_dataset.with_format("numpy")[OOD_DISTANCE]
    ood = np.asarray(ds_ood).reshape(-1)
    measured = np.asarray(LeRobotDataset("local/mock", root=tmp_path / "ds").hf_dataset.with_format("numpy")[
        OOD_MEASURED]).reshape(-1)
    assert ood[f[CONTEXT][:, 0]].tolist() == [0, 1, 2, 3, 4, 5] and measured[f[CONTEXT][:, 0]].all()
    assert not ood[f[INTERVENTION][:, 0]].any() and not measured[f[INTERVENTION][:, 0]].any()
    # over 3.5 from tick 4 on: an alert; the takeover answers it; the policy, back at tick 9 and still over,
    # alerts again
    assert alert.count == 2 and requests == ["ood score 4", "ood score 9"]


def test_ood_alert_plays_a_chime_through_the_audio_player_without_blocking(tmp_path, monkeypatch):
    """The speaker is the hardware not here: an `aplay` on PATH stands for it and records what it was given."""
    played = command_on_path(tmp_path, monkeypatch, "aplay", before=f"{shutil.which('sleep')} 0.5")
    alert = OodAlert(threshold=1.0, sound=AlertSound("tone"))
    assert alert.update(2.0, 0.1) and alert.sound.playing.is_alive()  # the tick does not wait for the audio
    alert.sound.playing.join(5)
    args = played.read_text().split()
    assert args[0] == "-q"
    with wave.open(args[1]) as w:
        assert (w.getnchannels(), w.getframerate()) == (1, 22_050) and w.getnframes() > 2_000
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    assert AlertSound("tone").mode == "bell"  # no player: the terminal bell, said once
    with pytest.raises(ValueError, match="choose one of"):
        AlertSound("siren")


KILLED_RECORDER = """
import itertools, sys, time
from pathlib import Path
import numpy as np
from lerobot_rtot.takeover.writer import DatasetWriter

# Flooding, frames carry an image (bigger than the pipe: a message is always half written). Queued, they are
# small: what a killed recorder had put but its queue's feeder had not yet written to the pipe dies with it.
flood = sys.argv[2] == "flood"
feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["a.pos", "b.pos"]},
         "action": {"dtype": "float32", "shape": (2,), "names": ["a.vel", "b.vel"]}}
cam = {"observation.images.cam": {"dtype": "image", "shape": (160, 160, 3), "names": ["height", "width", "channels"]}}
writer = DatasetWriter(dict(repo_id="local/killed", fps=10, features=feats | (cam if flood else {}),
                            root=Path(sys.argv[1]), robot_type="mock", use_videos=False))
rng = np.random.default_rng(0)
frame = lambda: {"observation.state": np.zeros(2, np.float32), "action": np.zeros(2, np.float32), "task": "t"} | (
    {"observation.images.cam": rng.integers(0, 255, (160, 160, 3), dtype=np.uint8)} if flood else {})
if not flood:  # the test stops the writer, then these saves wait in its queue
    print(writer._proc.pid, flush=True)
    sys.stdin.readline()
for e in range(int(sys.argv[3])):
    for _ in range(4):
        writer.add_frame(frame())
    writer.save_episode(episode_index=e)
if not flood:
    writer._jobs.close()
    writer._jobs.join_thread()  # the queue's feeder thread has written them all to the pipe
    print("queued", flush=True)
    time.sleep(600)  # until killed
while len(writer.on_disk) < int(sys.argv[3]):
    writer.poll()
    time.sleep(0.05)
print("saved", flush=True)
for n in itertools.count():  # faster than the writer can take them: the pipe fills, a message is always half written
    writer.add_frame(frame())
    if n == 50:  # megabytes queued for a pipe of 64 kB
        print("flooding", flush=True)
"""


def _killed_recorder(root, mode: str, episodes: int):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-c", KILLED_RECORDER, str(root), mode, str(episodes)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _wait_for_episodes(root, n: int, timeout_s: float = 120.0) -> LeRobotDataset:
    deadline = time.monotonic() + timeout_s
    while True:  # the writer finalizes once it has written what its dead recorder sent
        try:
            ds = LeRobotDataset("local/killed", root=root)
            if ds.num_episodes == n:
                return ds
        except Exception:
            pass
        assert time.monotonic() < deadline, f"the dataset did not hold {n} episodes after the recorder was killed"
        time.sleep(0.5)


@pytest.mark.slow
def test_a_recorder_killed_mid_write_leaves_its_saved_episodes_loadable(tmp_path):
    import signal

    proc = _killed_recorder(tmp_path / "ds", "flood", 2)
    assert proc.stdout.readline().strip() == "saved"  # on disk: the writer said so
    assert proc.stdout.readline().strip() == "flooding"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    ds = _wait_for_episodes(tmp_path / "ds", 2)
    assert ds.num_frames == 8 and ds[7]["observation.images.cam"].shape == (3, 160, 160)


@pytest.mark.slow
def test_a_killed_recorders_queued_episodes_are_written_before_the_writer_finalizes(tmp_path):
    """The writer runs behind the recorder (niced, one core); what was handed to it is still written."""
    import os
    import signal

    proc = _killed_recorder(tmp_path / "ds", "queued", 3)
    writer_pid = int(proc.stdout.readline())
    os.kill(writer_pid, signal.SIGSTOP)
    try:
        proc.stdin.write("go\n")
        proc.stdin.flush()
        assert proc.stdout.readline().strip() == "queued"
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        os.kill(writer_pid, signal.SIGCONT)
    ds = _wait_for_episodes(tmp_path / "ds", 3)
    assert ds.num_frames == 12
    deadline = time.monotonic() + 30
    while needs_repair(tmp_path / "ds"):  # a dataset finalized normally keeps no commit to go back to
        assert time.monotonic() < deadline, "the writer left its commit record behind"
        time.sleep(0.2)
    with pytest.raises(FileNotFoundError, match="nothing to repair"):
        repair(tmp_path / "ds")


def video_writer(root: Path, repo_id: str) -> DatasetWriter:
    """A writer of one 64 px camera, encoding while it records (takeover mode)."""
    feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["a.pos", "b.pos"]},
             "action": {"dtype": "float32", "shape": (2,), "names": ["a.vel", "b.vel"]},
             "observation.images.cam": {"dtype": "video", "shape": (64, 64, 3),
                                        "names": ["height", "width", "channels"]}}
    return DatasetWriter(dict(repo_id=repo_id, fps=FPS, features=feats, root=root, robot_type="mock",
                              use_videos=True, streaming_encoding=True))


def video_frame(image: np.ndarray) -> dict:
    return {"observation.state": np.zeros(2, np.float32), "action": np.zeros(2, np.float32), "task": "t",
            "observation.images.cam": image}


def encoder_threads(writer: DatasetWriter, own: set[int]) -> set[int]:
    """The threads the writer started after `own` (its threads before the first frame), once the video encoder's
    pool is up (the first frames are encoding)."""
    deadline = time.monotonic() + 60
    while len(threads := writer_threads(writer) - own) < 4:
        assert time.monotonic() < deadline, "the video encoder never started"
        time.sleep(0.1)
    return threads


@contextlib.contextmanager
def starved(tids: set[int], niceness: int | None = 19) -> Iterator[None]:
    """These threads (and those they start) kept all but off the CPU: on one core beside a busy loop, at
    `niceness` (None: their own); at the lowest, what a niced thread gets on a busy machine, exaggerated."""
    import os
    import subprocess

    hog_core = min(os.sched_getaffinity(0))
    hog = subprocess.Popen([sys.executable, "-c", f"import os; os.sched_setaffinity(0, {{{hog_core}}})\n"
                                                  "while True: pass"])
    try:
        for tid in tids:
            with contextlib.suppress(OSError):  # a thread may have ended
                os.sched_setaffinity(tid, {hog_core})
                if niceness is not None:
                    os.setpriority(os.PRIO_PROCESS, tid, niceness)
        yield
    finally:
        hog.kill()
        hog.wait()


def writer_threads(writer: DatasetWriter) -> set[int]:
    """The writer process's thread ids."""
    return {int(t.name) for t in Path(f"/proc/{writer._proc.pid}/task").iterdir()}


@pytest.mark.slow
def test_no_thread_of_the_dataset_writer_runs_real_time(tmp_path):
    """Run as root, libsvtav1 starts its encoder threads SCHED_FIFO 99; beside the niced writer on its one core
    they starved it (minutes per episode, deaf to kill -9). The writer gives them no capability to."""
    import os

    writer = video_writer(tmp_path / "ds", "local/rt")
    own = writer_threads(writer)
    for _ in range(3):
        writer.add_frame(video_frame(np.zeros((64, 64, 3), np.uint8)))
    policies = {os.sched_getscheduler(tid) for tid in own | encoder_threads(writer, own)}
    writer.save_episode(episode_index=0)
    writer.close()
    assert policies <= {os.SCHED_OTHER, os.SCHED_BATCH, os.SCHED_IDLE}, policies
    assert LeRobotDataset("local/rt", root=tmp_path / "ds").num_frames == 3


@pytest.mark.slow
def test_a_starved_video_encoder_delays_the_save_and_loses_no_frame(tmp_path):
    """A takeover's context reaches the writer as a burst. LeRobot's streaming encoder drops a frame its queue has
    had no room for within 0.1 s; with its thread starved (a busy core, as beside a training run) a takeover was
    saved with a row more than its video has frames, and the dataset failed to load at that index."""
    root = tmp_path / "ds"
    writer = video_writer(root, "local/starved")
    rng = np.random.default_rng(0)

    def frame():
        return video_frame(rng.integers(0, 255, (64, 64, 3), np.uint8))

    own = writer_threads(writer)  # those that take the frames in
    writer.add_frame(frame())  # starts the episode's encoder thread
    with starved(encoder_threads(writer, own)):
        for _ in range(99):
            writer.add_frame(frame())
        time.sleep(3.0)  # the writer takes them all in while its encoder waits
    writer.save_episode(episode_index=0)
    writer.close()
    ds = LeRobotDataset("local/starved", root=root)
    video = next(root.glob("videos/*/*/*.mp4"))
    assert ds.num_frames == 100 and VideoDecoder(str(video)).metadata.num_frames == 100
    assert ds[99]["observation.images.cam"].shape == (3, 64, 64)  # the last row decodes


# What both child recorders below start from: a writer of one 64 px camera encoding while it records (as
# rtot-record --takeover writes videos), and frame i of episode e, whose state and image say which it is.
CHILD_WRITER = """
import sys, time
from pathlib import Path
import numpy as np
from lerobot_rtot.takeover.writer import DatasetWriter

def child_writer(root, repo_id):
    feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["ep.pos", "i.pos"]},
             "action": {"dtype": "float32", "shape": (1,), "names": ["x.vel"]},
             "observation.images.cam": {"dtype": "video", "shape": (64, 64, 3),
                                        "names": ["height", "width", "channels"]}}
    return DatasetWriter(dict(repo_id=repo_id, fps=10, features=feats, root=root, robot_type="mock",
                              use_videos=True, streaming_encoding=True))

def frame(e, i):
    return {"observation.state": np.array([e, i], np.float32), "task": "t", "action": np.zeros(1, np.float32),
            "observation.images.cam": np.full((64, 64, 3), 20 * e % 256, np.uint8)}
"""

KILLED_WRITER = CHILD_WRITER + """
root, k, mode = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
writer = child_writer(root, "local/kw")
episode = lambda e: [writer.add_frame(frame(e, i)) for i in range(6)]
for e in range(k):
    episode(e)
    writer.save_episode(episode_index=e)
while len(writer.on_disk) < k:
    writer.poll()
    time.sleep(0.05)
print(writer._proc.pid, flush=True)
episode(k)  # in flight when the writer is killed: mid-episode, or (saving) while it is being saved
if mode == "saving":
    writer.save_episode(episode_index=k)
print("kill", flush=True)
try:
    while True:  # the recorder's ticks
        writer.poll()
        time.sleep(0.05)
except RuntimeError as e:
    print(e, file=sys.stderr)
    sys.exit(1)
"""


PACED_TAKEOVERS = CHILD_WRITER + """
root = Path(sys.argv[1])
writer = child_writer(root, "local/paced")
print(writer._proc.pid, flush=True)
try:
    for e in range(1000):  # takeovers of 0.5 s, 0.5 s of policy between: faster than a person presses
        for i in range(5):
            writer.add_frame(frame(e, i))
            time.sleep(0.1)
        writer.save_episode(episode_index=e)
        print("handback", e, flush=True)
        for _ in range(5):
            writer.poll()
            time.sleep(0.1)
except RuntimeError as e:
    print(e, file=sys.stderr)
    sys.exit(1)
"""


@pytest.mark.slow
@pytest.mark.parametrize("killed", ["writer", "recorder"])
def test_fast_takeovers_lose_at_most_the_one_handed_back_last_when_either_process_is_killed(tmp_path, killed):
    """Twelve takeovers a second apart while the writer's saves fall behind (its saving thread, at its own
    niceness, shares one core with a busy loop, as a niced writer does on a busy machine: a backlog of finished
    takeovers), then kill -9 of the writer or of the recorder right after a hand-back: every takeover handed back
    before that one is in the dataset (repaired, if the writer died). Both lost most of the backlog before the
    writer read and spooled what it was sent. (At the lowest niceness the saver, holding the GIL between its rare
    turns on the CPU, delayed the reader past a second.)"""
    import os
    import signal
    import subprocess

    root = tmp_path / "ds"
    proc = subprocess.Popen([sys.executable, "-c", PACED_TAKEOVERS, str(root)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        writer_pid = int(proc.stdout.readline())
        with starved({writer_pid}, niceness=15):  # its main thread saves, and starts the encoders
            for e in range(12):
                assert proc.stdout.readline().split() == ["handback", str(e)]
            assert len(read_episode_meta(root)) < 11  # the saves are behind
            os.kill(writer_pid if killed == "writer" else proc.pid, signal.SIGKILL)
            proc.communicate(timeout=120)
    finally:
        proc.kill()  # a failed assertion above leaves no recorder of 1 000 takeovers running
    if killed == "writer":
        repaired = subprocess.run([str(Path(sys.executable).parent / "rtot-dataset"), "--repo_id=local/paced",
                                   f"--root={root}", "--operation.type=repair"], capture_output=True, text=True,
                                  timeout=300, env={**os.environ, "HF_HUB_OFFLINE": "1"})
        assert repaired.returncode == 0, repaired.stderr[-3000:]
    deadline = time.monotonic() + 120
    while needs_repair(root):  # a killed recorder's writer writes what reached it, then finalizes
        assert time.monotonic() < deadline, "the writer of the killed recorder never finalized"
        time.sleep(0.2)
    ds = LeRobotDataset("local/paced", root=root)
    assert ds.num_episodes in (11, 12)
    state = np.asarray(ds.hf_dataset.with_format("numpy")["observation.state"]).astype(int)
    assert [tuple(s) for s in state] == [(e, i) for e in range(ds.num_episodes) for i in range(5)]


@pytest.mark.slow
@pytest.mark.parametrize(("k", "mode"), [(2, "saving"), (1, "mid"), (12, "mid")],
                         ids=["at a save", "mid-episode", "after many saves"])
def test_a_writer_killed_at_any_moment_loses_at_most_the_episode_in_flight(tmp_path, k, mode):
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    root = tmp_path / "ds"
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(root), str(k), mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    writer_pid = int(proc.stdout.readline())
    assert proc.stdout.readline().strip() == "kill"
    os.kill(writer_pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and "--operation.type=repair" in err  # the recorder noticed and said what to do
    repair = subprocess.run([str(Path(sys.executable).parent / "rtot-dataset"), "--repo_id=local/kw",
                             f"--root={root}", "--operation.type=repair"], capture_output=True, text=True,
                            timeout=300, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert repair.returncode == 0, repair.stderr[-3000:]
    ds = LeRobotDataset("local/kw", root=root)
    assert ds.num_episodes in ((k, k + 1) if mode == "saving" else (k,))
    state = np.asarray(ds.hf_dataset.with_format("numpy")["observation.state"]).astype(int)
    assert [tuple(s) for s in state] == [(e, i) for e in range(ds.num_episodes) for i in range(6)]
    last = ds[ds.num_frames - 1]["observation.images.cam"]
    assert abs(float(last.mean()) * 255 - 20 * (ds.num_episodes - 1) % 256) < 6  # the last video frame decodes
    assert read_episode_meta(root).keys() == set(range(ds.num_episodes))


def test_saves_queued_behind_one_another_share_a_durable_step_and_are_all_acknowledged(tmp_path):
    """A backlog (the writer held back while the loop ends 20 episodes) is written with fewer finalize-commit-resume
    steps than episodes, each resumed into new files, and every episode is acknowledged only once it is durable."""
    import os
    import signal

    feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["ep.pos", "i.pos"]},
             "action": {"dtype": "float32", "shape": (1,), "names": ["x.vel"]}}
    root = tmp_path / "ds"
    writer = DatasetWriter(dict(repo_id="local/backlog", fps=FPS, features=feats, root=root, robot_type="mock",
                                use_videos=False))
    os.kill(writer._proc.pid, signal.SIGSTOP)
    try:
        for e in range(20):
            for i in range(4):
                writer.add_frame({"observation.state": np.array([e, i], np.float32), "task": "t",
                                  "action": np.zeros(1, np.float32)})
            writer.save_episode(episode_index=e)
        time.sleep(0.5)  # the queue's feeder thread hands everything to the pipe
    finally:
        os.kill(writer._proc.pid, signal.SIGCONT)
    deadline = time.monotonic() + 120
    while len(writer.on_disk) < 20:
        assert time.monotonic() < deadline, f"acknowledged {writer.on_disk} of 20"
        writer.poll()
        time.sleep(0.05)
    assert writer.on_disk == list(range(20))
    durable_steps = len(list((root / "data").rglob("*.parquet")))  # each resumes into a new file
    assert 1 <= durable_steps < 20
    assert needs_repair(root)  # committed while recording: a kill now would keep all twenty
    writer.close()
    ds = LeRobotDataset("local/backlog", root=root)
    state = np.asarray(ds.hf_dataset.with_format("numpy")["observation.state"]).astype(int)
    assert [tuple(s) for s in state] == [(e, i) for e in range(20) for i in range(4)]


SAVES_ONE_BY_ONE = CHILD_WRITER + """
writer = child_writer(Path(sys.argv[1]), "local/cache")
for e in range(4):
    for i in range(6):
        writer.add_frame(frame(e, i))
    writer.save_episode(episode_index=e)
    while len(writer.on_disk) <= e:  # durable before the next: each save resumes the dataset
        writer.poll()
        time.sleep(0.05)
writer.close()
"""


def test_the_writers_saves_leave_no_copies_in_the_datasets_cache(tmp_path):
    """Each save resumes the dataset; LeRobot's resume caches an Arrow copy of every episode's metadata, which grew
    in the user's cache as the square of the episodes: the writer's resume leaves none. A recorder of its own,
    started with the cache set as a user sets it (the writer's `datasets` reads it when it is first imported)."""
    import os
    import subprocess

    home_cache, root = tmp_path / "hf_datasets_cache", tmp_path / "ds"
    done = subprocess.run([sys.executable, "-c", SAVES_ONE_BY_ONE, str(root)], capture_output=True, text=True,
                          timeout=300, env={**os.environ, "HF_DATASETS_CACHE": str(home_cache)})
    assert done.returncode == 0, done.stderr[-3000:]
    assert LeRobotDataset("local/cache", root=root).num_episodes == 4
    assert not list(home_cache.glob("**/*.arrow"))
