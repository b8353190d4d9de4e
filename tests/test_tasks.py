"""Each task's criteria: the expert succeeds, deliberate failures are scored as failures, experts resume mid-task."""

from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

from lerobot_rtot.envs import gym_id, register_envs
from lerobot_rtot.sim.catalog import TASK_FACTS
from lerobot_rtot.sim.rollout import run_episode
from lerobot_rtot.sim.tasks import TASKS, Task
from lerobot_rtot.sim.tasks.pen_in_box.pen_in_box import BOX_CENTER
from lerobot_rtot.sim.tasks.rice_scoop.rice_scoop import GRAIN_G, GRAINS


def run_expert_for(world, ticks: int, expert=None):
    expert = expert or world.expert()
    for _ in range(ticks):
        world.step(expert.act())
    return expert


def servo(world, target, grip: float, ticks: int) -> None:
    """Drive the tool towards `target` as a policy might, the gripper commanded to `grip`."""
    for _ in range(ticks):
        world.step(np.r_[np.clip(5 * (target - world.robot.tcp_pos()), -0.25, 0.25), np.zeros(3), grip])


def take_over(world) -> list[float]:
    """A fresh expert drives from this state, as the simulated operator's takeover starts one, until it is done or
    the trial ends: its gripper commands."""
    operator, grips = world.expert(), []
    while world.tick < world.max_ticks and not operator.finished:
        grips.append(world.step(operator.act())[6])
    return grips


def test_every_task_folder_is_a_task_with_its_scene_and_a_gym_env():
    register_envs()
    assert set(TASK_FACTS) == {"pen_in_box", "rice_scoop", "trousers_fold"}
    for task in TASKS:
        assert issubclass(TASKS[task], Task) and TASKS[task].name == task
        assert gym.spec(gym_id(task)).kwargs == {"task": task}


def test_facts_that_name_another_tasks_class_are_refused():
    facts = replace(TASK_FACTS["pen_in_box"], name="pen_on_shelf")
    with pytest.raises(ValueError, match="is the task 'pen_in_box', but its facts name it 'pen_on_shelf'"):
        facts.task_class()


@pytest.mark.parametrize("task", sorted(TASKS))
def test_an_experts_own_demonstration_never_looks_like_trouble(worlds, paper_trial, task):
    """The simulated operator takes over where the task's progress falls by more than its tolerance, or stands still
    for the task's patience: the expert's own motions must do neither (the pen lowered into the box read as a fall
    once, rice carried in the scoop as spilled, and a scoop outlasted the 6 s patience before its pour). A policy a
    second slower than the expert through its longest motion must not read stuck either."""
    world = worlds(task)
    world.reset(paper_trial(task, 1))
    expert, best, best_at, falls, still_s = world.expert(), -np.inf, 0.0, [], 0.0
    while world.tick < world.max_ticks and not expert.finished:
        world.step(expert.act())
        progress = world.task.progress(world)
        if progress < best - world.task.setback_tolerance:
            falls.append((world.time_s, best, progress))
        if progress > best:
            best, best_at = progress, world.time_s
        still_s = max(still_s, world.time_s - best_at)
    assert expert.finished and falls == []
    assert still_s <= world.task.patience_s - 1.0, f"the expert goes {still_s:.1f} s without progress"


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_pen_expert_succeeds(worlds, paper_trial, embodiment):
    r = run_episode(worlds("pen_in_box", embodiment), paper_trial("pen_in_box"))
    assert r.score.success and r.score.score == 1.0, r.score.details


def test_pen_dropped_outside_the_box_fails(worlds, paper_trial):
    w = worlds("pen_in_box")
    w.reset(paper_trial("pen_in_box", 1))
    expert = w.expert()
    while not (w.task.in_hand(w) and w.task.pen_pos(w)[2] > 0.05):  # carry it up, then let go over the table
        w.step(expert.act())
        assert w.tick < 150, "the expert never lifted the pen"
    for _ in range(30):
        w.step(np.zeros(7))
    result = w.evaluate()
    assert not result.success and result.details["dropped"] and not result.details["in_box"]
    # picking it up again and delivering it does not undo the drop
    run_expert_for(w, 120)
    assert w.task.in_box(w) and not w.evaluate().success


def test_pen_in_a_moved_box_fails(worlds, paper_trial):
    w = worlds("pen_in_box")
    r = run_episode(w, paper_trial("pen_in_box", 2))
    assert r.score.success
    box_q = w.model.jnt_qposadr[w.model.joint("box_free").id]
    w.data.qpos[box_q:box_q + 2] = BOX_CENTER + [0.05, 0.0]  # someone shoved the box, pen and all
    w.data.qpos[w.task.pen_q:w.task.pen_q + 2] += [0.05, 0.0]
    w.step(np.zeros(7))
    result = w.evaluate()
    assert result.details["in_box"] and result.details["box_moved_m"] > 0.04 and not result.success


def test_pen_expert_recovers_from_a_mid_task_state(worlds, paper_trial):
    w = worlds("pen_in_box")
    w.reset(paper_trial("pen_in_box", 3))
    run_expert_for(w, 18)  # part way through the pick
    run_expert_for(w, 150)  # a fresh expert, as the simulated operator would start one
    assert w.evaluate().success


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_trousers_expert_folds_both_legs(worlds, paper_trial, embodiment):
    r = run_episode(worlds("trousers_fold", embodiment), paper_trial("trousers_fold"))
    assert r.score.score == 1.0, r.score.details
    assert r.score.details["picked"] == [True, True] and r.score.details["placed"] == [True, True]


def test_trousers_leg_released_mid_carry_is_not_folded(worlds, paper_trial):
    w = worlds("trousers_fold")
    w.reset(paper_trial("trousers_fold", 1))
    expert = w.expert()
    while not (expert.phase == "carry" and expert.k >= 10):
        w.step(expert.act())
        assert w.tick < 100
    for _ in range(20):  # open the gripper half way through the arc
        w.step(np.zeros(7))
    result = w.evaluate()
    assert result.details["picked"] == [False, False] and result.details["placed"] == [False, False]
    assert result.score == 0.0 and not result.success


def test_trousers_expert_resumes_after_the_first_leg(worlds, paper_trial):
    w = worlds("trousers_fold")
    w.reset(paper_trial("trousers_fold", 2))
    first = w.expert()
    while not w.task.placed(w, 0) or w.task.held_leg() is not None:
        w.step(first.act())
        assert w.tick < 200
    second = w.expert()
    for _ in range(w.max_ticks - w.tick):
        w.step(second.act())
        if second.finished:
            break
    assert w.evaluate().score == 1.0


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_a_gripper_holding_cloth_reads_less_closed_than_an_empty_one(worlds, paper_trial, embodiment):
    w = worlds("trousers_fold", embodiment)
    w.reset(paper_trial("trousers_fold"))
    for _ in range(10):  # closed in the air, over nothing
        w.step(np.r_[np.zeros(6), 1.0])
    empty = w.robot.gripper_closure()
    w.reset(paper_trial("trousers_fold"))
    expert = w.expert()
    while not (expert.phase == "carry" and expert.k >= 10):
        w.step(expert.act())
        assert w.tick < 100
    assert w.task.held_leg() == 0
    full = w.robot.gripper_closure()
    assert empty > 0.98 and 0.85 < full < 0.95, (empty, full)
    for _ in range(5):  # let go: the fingers close fully again when next closed on nothing
        w.step(np.zeros(7))
    assert w.task.held_leg() is None and w.robot.finger_stop == 0.0


def test_trousers_expert_carries_a_leg_held_above_its_hem_over_instead_of_letting_it_go(worlds, paper_trial):
    """A policy's grasp 5 cm above the hem lifts the leg without holding its hem row (no pick, as scored). The expert
    a takeover starts from there keeps the grasp and folds the leg over, as a person would; letting go of it to
    grasp the hem taught the policy to open its gripper mid-carry."""
    w = worlds("trousers_fold")
    w.reset(paper_trial("trousers_fold"))
    above = w.task.vpos(w, w.task.hems[0]).mean(0) + [0, 0.05, 0]
    servo(w, above + [0, 0, 0.06], 0.0, 40)
    servo(w, above + [0, 0, 0.004], 0.0, 25)
    servo(w, w.robot.tcp_pos(), 1.0, 4)
    servo(w, w.robot.tcp_pos() + [0, 0, 0.05], 1.0, 10)
    assert w.task.held_leg() is None and w.task.held_leg(hem_only=False) == 0
    grips = take_over(w)
    assert min(grips[:20]) > 0.5  # no letting go at once
    d = w.evaluate().details
    assert d["placed"] == [True, True] and d["picked"] == [False, True], d


def test_trousers_expert_lets_go_of_a_folded_leg_it_did_not_grasp(worlds, paper_trial):
    """Late in a trial the policies grasp a leg they already laid over, at its knee, where the garment lies beneath
    and is bound with it. The expert a takeover starts from there opens and leaves the fold as it lies; carrying
    that leg over again dragged the garment and undid the fold."""
    w = worlds("trousers_fold")
    w.reset(paper_trial("trousers_fold"))
    run_expert_for(w, w.max_ticks // 2)
    assert w.evaluate().details["placed"] == [True, True]
    lying = [w.task.hem_to_waist(w, leg) for leg in range(2)]
    knee = w.task.vpos(w, w.task.knees[1]).mean(0)
    servo(w, knee + [0, 0, 0.06], 0.0, 30)
    servo(w, knee + [0, 0, 0.004], 0.0, 25)
    servo(w, w.robot.tcp_pos(), 1.0, 4)
    assert w.task.held_leg() is None and w.task.held_leg(hem_only=False) == 1
    grips = take_over(w)
    assert max(grips) < 0.5 and len(grips) <= 15  # let go at once, then up and done
    assert w.evaluate().score == 1.0, w.evaluate().details
    assert all(abs(w.task.hem_to_waist(w, leg) - lying[leg]) < 0.005 for leg in range(2))


def test_trousers_expert_refolds_a_dropped_leg_without_dragging_the_garment(worlds, paper_trial):
    """A leg let go half way over lies bunched; the hem picked up again from there pulls the whole garment, and an
    expert that chased the waist it drags ran the tool into the workspace's edge for the rest of the trial."""
    w = worlds("trousers_fold")
    w.reset(paper_trial("trousers_fold", 0))
    expert = w.expert()
    while not (expert.phase == "carry" and expert.k >= 15):
        w.step(expert.act())
    for _ in range(10):  # the policy lets go
        w.step(np.zeros(7))
    operator, reach = w.expert(), []  # as the simulated operator takes over: a fresh expert from this state
    while w.tick < w.max_ticks and not operator.finished:
        w.step(operator.act())
        reach.append(w.robot.tcp_pos()[1])
    edge = w.task.limits().workspace[1][1]
    assert max(reach) < edge - 0.05, f"the tool reached y={max(reach):.3f}, the workspace ends at {edge}"
    assert w.evaluate().score == 1.0, w.evaluate().details


@pytest.mark.slow
def test_rice_expert_scoops_tens_of_grams(worlds, paper_trial):
    r = run_episode(worlds("rice_scoop"), paper_trial("rice_scoop"))
    d = r.score.details
    assert r.ticks == 450  # the full 45 s
    assert r.score.score >= 40.0, d  # the paper's best policy: 49 g
    assert d["grams_in_target"] + d["grams_in_source"] + d["grams_spilled"] == pytest.approx(GRAINS * GRAIN_G)


def test_rice_poured_beside_the_bowl_is_spilled(worlds, paper_trial):
    w = worlds("rice_scoop")
    w.reset(paper_trial("rice_scoop", 1))
    expert = w.expert()
    elsewhere = [0.02, -0.2]  # on the table, away from both bowls
    for k, (name, p, phi, ticks) in enumerate(expert.cycle):
        if name in ("carry", "pour"):
            expert.cycle[k] = (name, [*elsewhere, p[2]], phi, ticks)
    while expert.cycles < 1:
        w.step(expert.act())
    for _ in range(10):
        w.step(np.zeros(7))
    d = w.evaluate().details
    assert d["grams_spilled"] >= 5.0 and d["grams_in_target"] == 0.0


def test_rice_scoop_carries_rice_tipped_either_way(worlds, paper_trial):
    """The scoop's lip and walls hold rice off the expert's carry angle, as a real scoop's bowl does."""
    w = worlds("rice_scoop")

    def one_scoop(carry_tilt: float | None = None) -> float:
        w.reset(paper_trial("rice_scoop"))
        expert = w.expert()
        if carry_tilt is not None:
            expert.cycle = [(name, p, carry_tilt if name in ("tiltback", "lift", "carry") else phi, ticks)
                            for name, p, phi, ticks in expert.cycle]
        while expert.cycles < 1:
            w.step(expert.act())
        return w.evaluate().score

    own = one_scoop()
    assert own >= 10.0
    for tilt in (0.15, -0.9):  # open side down; tipped far back (the flat scoop kept nothing at +0.15)
        assert one_scoop(tilt) >= 0.5 * own, tilt


@pytest.mark.parametrize("embodiment", ["floating", "panda"])
def test_rice_expert_resumes_with_rice_on_board(worlds, paper_trial, embodiment):
    w = worlds("rice_scoop", embodiment)
    w.reset(paper_trial("rice_scoop", 2))
    first = w.expert()
    while first.cycle[first.i][0] != "lift":
        w.step(first.act())
    assert w.task.in_spoon(w) >= 5
    second = w.expert()  # starts from the lift: carries and pours what is in the spoon
    assert second.cycle[second.i][0] == "lift"
    while second.cycles < 1:
        w.step(second.act())
    assert w.evaluate().score >= 3.0
    assert np.linalg.norm(w.robot.tcp_pos() - w.task.start_pose()[0]) < 0.03  # cyclic: back at the start pose


def test_rice_expert_begun_mid_task_with_an_empty_scoop_scoops_before_it_is_finished(worlds, paper_trial):
    """The simulated operator lets go when the expert is finished: a return to the start pose is not a scoop."""
    w = worlds("rice_scoop")
    w.reset(paper_trial("rice_scoop", 2))
    first = w.expert()
    while first.cycles < 1:
        w.step(first.act())
    for _ in range(5):  # a policy wanders off with the empty scoop
        w.step(np.array([-0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    delivered = w.evaluate().score
    second = w.expert()  # as the operator starts one
    assert second.cycle[second.i][0] == "return" and w.task.in_spoon(w) < 5
    while not second.finished:
        w.step(second.act())
        assert w.tick < w.max_ticks
    assert w.evaluate().score >= delivered + 5.0  # it scooped and poured again
