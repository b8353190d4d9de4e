"""The simulated operator's hand-back and press budget, beside a policy that stands still (stuck every time)."""

import pytest
from lerobot.teleoperators.utils import TeleopEvents

from lerobot_rtot.robots.rtot_sim import RtotSim, RtotSimConfig
from lerobot_rtot.teleoperators.sim_operator import SimOperator, SimOperatorConfig


def takeovers(grip: float = 0.0, **settings) -> tuple[list[tuple[float, float]], bool]:
    """Spans (press, release) of the operator's control over one pen trial, and whether the task got done; the
    "policy" stands still with its gripper at `grip`."""
    robot = RtotSim(RtotSimConfig(id="op_test", task="pen_in_box", camera_names=[], state="tcp",
                                  trial_split="paper", first_trial=0))
    robot.connect()
    op = SimOperator(SimOperatorConfig(robot_id="op_test", **settings))
    op.connect()
    try:
        spans, world = [], robot.world
        for _ in range(world.max_ticks):
            action = op.get_action()
            engaged = op.get_teleop_events()[TeleopEvents.IS_INTERVENTION]
            if engaged and (not spans or spans[-1][1] is not None):
                spans.append((world.time_s, None))
            elif not engaged and spans and spans[-1][1] is None:
                spans[-1] = (spans[-1][0], world.time_s)
            robot.send_action(action if engaged else {k: grip if k == "gripper.pos" else 0.0 for k in action})
            if world.is_done():
                break
        return spans, world.evaluate().success
    finally:
        op.disconnect()
        robot.disconnect()


@pytest.fixture(scope="module")
def default():
    return takeovers(handback="progress", max_takeover_s=12.0)


def test_the_operator_hands_back_after_progress_and_takes_over_again(default):
    spans, _ = default
    assert len(spans) >= 2 and all(end is not None for _, end in spans[:-1])
    assert spans[1][0] - spans[0][1] >= 2.0  # the cooldown, then stuck again


def test_takeovers_per_trial_caps_the_presses(default):
    spans, _ = takeovers(handback="progress", takeovers_per_trial=1)
    assert len(spans) == 1 and spans[0] == default[0][0]


def test_an_operator_that_finishes_keeps_control_until_the_task_is_done(default):
    spans, success = takeovers()  # the default: finish, no cap
    assert len(spans) == 1 and spans[0][0] == default[0][0][0] and success
    assert spans[0][1] is None or spans[0][1] - spans[0][0] > default[0][0][1] - default[0][0][0]


def test_max_takeover_s_lets_go_whatever_the_task():
    spans, success = takeovers(handback="finish", max_takeover_s=1.0)
    assert len(spans) >= 2 and not success
    assert all(abs(end - start - 1.0) < 0.11 for start, end in spans[:-1])


def test_bad_operator_settings_name_the_fix():
    with pytest.raises(ValueError, match="choose one of"):
        SimOperatorConfig(handback="never")
    with pytest.raises(ValueError, match="no limit"):
        SimOperatorConfig(takeovers_per_trial=-1)


def test_an_empty_grasp_is_taken_over_once_seen_when_watched():
    """A policy that closes on nothing at the start: stuck (6 s) is what the operator notices unless it watches
    grasps; then it presses once the gripper has been closed on nothing for empty_grasp_s, plus its reaction."""
    unwatched, _ = takeovers(grip=1.0, handback="progress", max_takeover_s=12.0)
    watched, _ = takeovers(grip=1.0, handback="progress", max_takeover_s=12.0, empty_grasp_s=0.5)
    assert unwatched[0][0] > 6.0
    assert 0.8 <= watched[0][0] <= 1.0
