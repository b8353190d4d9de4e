"""The paper's experiment: cached stages, and the smoke preset end to end with its report."""

import json
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import draccus
import numpy as np
import pandas as pd
import pytest
from lerobot.datasets import LeRobotDataset, LeRobotDatasetMetadata

from commands import readme_command
from lerobot_rtot.datasets import DatasetRef, subset
from lerobot_rtot.episode_meta import append_episode_meta, read_episode_meta
from lerobot_rtot.experiment import (
    ExperimentConfig,
    Report,
    SeedsReport,
    diagnosis,
    run_protocol,
    run_scale_check,
    seed_results,
)
from lerobot_rtot.experiment import config as experiment_config
from lerobot_rtot.experiment.diagnosis import Diagnosis, DiagnosisConfig, Variant
from lerobot_rtot.experiment.grasps import grasp_outcomes, missing_parts, takeover_folds, undone_grasps
from lerobot_rtot.experiment.label_consistency import reopened_grasps
from lerobot_rtot.experiment.pen_grasps import takeover_openings
from lerobot_rtot.experiment.protocol import Protocol, TrainedPolicy
from lerobot_rtot.experiment.report import bootstrap_ci, standard_pairs
from lerobot_rtot.experiment.stages import Stages, fingerprint
from lerobot_rtot.ood import load_detector
from lerobot_rtot.scripts.train import RtotTrainConfig
from lerobot_rtot.shipped import with_shipped_config
from lerobot_rtot.sim.catalog import task_facts
from lerobot_rtot.sim.features import TCP_NAMES
from lerobot_rtot.sim.tasks import TASKS
from lerobot_rtot.teleoperators.sim_operator import SimOperatorConfig
from lerobot_rtot.training import CONTEXT_MODES
from lerobot_rtot.training.presets import train_policy
from synthetic import make

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ["pi_I_2", "pi_I_3", "pi_IT_a", "pi_I_4", "pi_IT_b"]  # the paper's table order at smoke size


def test_a_second_live_run_of_one_folder_is_refused_and_a_killed_ones_folder_resumes(tmp_path):
    """Two runs of one output folder broke each other's round (a dataset created twice); kill -9 frees it."""
    out = tmp_path / "run"
    code = ("import sys, time; from lerobot_rtot.experiment.stages import Stages; "
            "Stages(sys.argv[1]).run('a', {}, lambda resume: {}); print('ready', flush=True); time.sleep(600)")
    holder = subprocess.Popen([sys.executable, "-c", code, str(out)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(RuntimeError, match=f"another run \\(pid {holder.pid}\\) is writing .*--output_dir"):
            Stages(out).run("b", {}, lambda resume: {})
    finally:
        holder.kill()
        holder.wait()
    s = Stages(out)  # the dead run's folder: taken, and this process may open it again
    s.run("a", {"x": 1}, lambda resume: {"v": 1})
    assert Stages(out).run("a", {"x": 1}, lambda resume: {"v": 2})["v"] == 1


def test_stages_skip_done_work_redo_changed_inputs_and_resume_interrupted_ones(tmp_path):
    calls = []

    def work(tag):
        def fn(resume):
            calls.append((tag, resume))
            if tag == "crash":
                raise RuntimeError("interrupted")
            return {"value": tag}
        return fn

    s = Stages(tmp_path)
    a = s.run("a", {"x": 1}, work("first"))
    assert Stages(tmp_path).run("a", {"x": 1}, work("again"))["value"] == "first"  # read back, not rerun
    with pytest.raises(RuntimeError):
        Stages(tmp_path).run("b", {"a": a["key"]}, work("crash"))
    assert Stages(tmp_path).run("b", {"a": a["key"]}, work("resumed"))["value"] == "resumed"
    assert Stages(tmp_path).run("a", {"x": 2}, work("changed"))["value"] == "changed"
    assert calls == [("first", False), ("crash", False), ("resumed", True), ("changed", False)]
    assert set(Stages(tmp_path).seconds()) == {"a", "b"}
    # another run reusing this one takes its finished stages with the same inputs, redoes the rest, writes only
    # its own ledger, and finds them as its own next time
    before = (tmp_path / "stages.json").read_bytes()
    other = tmp_path / "ablation"
    s = Stages(other, reuse=tmp_path)
    assert s.run("a", {"x": 2}, work("never"))["value"] == "changed" and s.log["a"]["reused"]
    assert s.run("b", {"a": "another key"}, work("own"))["value"] == "own" and s.ran == ["b"]
    assert (tmp_path / "stages.json").read_bytes() == before
    assert Stages(other).run("a", {"x": 2}, work("never"))["value"] == "changed"
    assert Stages(other, reuse=tmp_path / "missing").run("c", {}, work("alone"))["value"] == "alone"
    assert ("never", False) not in calls and calls[-2:] == [("own", False), ("alone", False)]
    # a stage the reused run finishes after this one started is taken too (a variant started beside its default)
    late = Stages(tmp_path / "beside", reuse=tmp_path)
    Stages(tmp_path).run("d", {}, work("by the default"))
    assert late.run("d", {}, work("never"))["value"] == "by the default"


def _side_job(k: int, folder: Path, peers: tuple[int, ...] = (), fail: bool = False) -> dict:
    """A stage's work in a worker: it waits (60 s at most) until its `peers` have started, so it only finishes
    if they run at the same time as it does."""
    (folder / str(k)).touch()
    for _ in range(600):
        if all((folder / str(p)).exists() for p in peers):
            break
        time.sleep(0.1)
    else:
        raise TimeoutError(f"stage {k}: peers {peers} never ran beside it")
    if fail:
        raise ZeroDivisionError(f"stage {k} fails")
    return {"k": k, "pid": os.getpid()}


@pytest.mark.slow
def test_independent_stages_run_side_by_side_in_their_own_processes(tmp_path):
    jobs = [(f"e{k}", {"k": k}, partial(_side_job, k, tmp_path, peers)) for k, peers in ((0, (1,)), (1, (0,)), (2, ()))]
    out = Stages(tmp_path).run_all(jobs, workers=2)
    assert [r["k"] for r in out] == [0, 1, 2]  # in the jobs' order, stages 0 and 1 at the same time
    assert len({r["pid"] for r in out[:2]}) == 2 and os.getpid() not in {r["pid"] for r in out}
    more = [*jobs, ("e3", {"k": 3}, partial(_side_job, 3, tmp_path))]
    again = Stages(tmp_path).run_all(more, workers=2)
    assert again[:3] == out and again[3]["k"] == 3  # the done ones are read back, not run again
    bad = [("bad", {}, partial(_side_job, 4, tmp_path, fail=True)), ("e5", {}, partial(_side_job, 5, tmp_path))]
    with pytest.raises(ZeroDivisionError, match="stage 4 fails"):
        Stages(tmp_path).run_all(bad, workers=2)
    log = Stages(tmp_path).log
    assert "seconds" not in log["bad"] and all("seconds" in log[f"e{k}"] for k in (0, 1, 2, 3, 5))


@pytest.mark.slow
def test_a_training_beside_others_that_fails_names_its_log(tmp_path):
    log = tmp_path / "train" / "pi_I_2.log"  # where the protocol writes it when trainings run side by side
    with pytest.raises(RuntimeError, match=f"training pi_I_2 failed; its log: {re.escape(str(log))}"):
        train_policy(DatasetRef("local/gone", tmp_path / "gone"), tmp_path / "train" / "pi_I_2", "tiny", threads=1,
                     log=log)
    assert str(tmp_path / "gone") in log.read_text()  # LeRobot's own words are in the log, not lost


def test_a_new_task_revision_collects_the_demonstrations_again(monkeypatch):
    proto = Protocol(ExperimentConfig(name="state", state_only=True, state="tcp", env_state=True))
    before = fingerprint(proto.collect_inputs())
    monkeypatch.setattr(TASKS["pen_in_box"], "revision", 1)
    assert fingerprint(proto.collect_inputs()) != before


def test_a_new_recovery_revision_redoes_the_rounds_and_keeps_the_demonstrations(monkeypatch):
    proto = Protocol(ExperimentConfig(name="state", state_only=True, state="tcp", env_state=True))
    collect, round_a = fingerprint(proto.collect_inputs()), fingerprint(proto.round_inputs("d", "b", 100))
    monkeypatch.setattr(TASKS["pen_in_box"], "recovery_revision", TASKS["pen_in_box"].recovery_revision + 1)
    assert fingerprint(proto.collect_inputs()) == collect
    assert fingerprint(proto.round_inputs("d", "b", 100)) != round_a


def test_a_variant_of_the_rounds_training_keeps_their_takeovers_and_pi_I():
    """--round_train_args change π_IT's training alone; --operator changes the rounds' takeovers too."""
    lane = {"name": "state", "state_only": True, "state": "tcp", "env_state": True}
    base = Protocol(ExperimentConfig(**lane))
    variant = Protocol(ExperimentConfig(**lane, round_train_args=["--normalization_stats=initial"]))
    operator = Protocol(ExperimentConfig(**lane, operator={"settle_s": 2.0}))
    assert variant.train_inputs("pi_I_20", "k", 0) == base.train_inputs("pi_I_20", "k", 0)
    assert variant.round_inputs("d", "b", 100) == base.round_inputs("d", "b", 100)
    assert variant.train_args("pi_IT_a")[-1] == "--normalization_stats=initial"
    assert variant.train_inputs("pi_IT_a", "k") != base.train_inputs("pi_IT_a", "k")
    assert operator.round_inputs("d", "b", 100) != base.round_inputs("d", "b", 100)
    assert operator.train_inputs("pi_IT_a", "k") == base.train_inputs("pi_IT_a", "k")
    given = Protocol(ExperimentConfig(**lane, operator={"settle_s": SimOperatorConfig().settle_s}))
    assert given.round_inputs("d", "b", 100) == base.round_inputs("d", "b", 100)  # a default given is the default
    # an option added later, at the value that leaves the operator as it was, keeps the rounds run before it
    neutral = Protocol(ExperimentConfig(**lane, operator={"setback_grace_s": 0.0, "leave_done": False}))
    assert neutral.round_inputs("d", "b", 100) == base.round_inputs("d", "b", 100)
    assert "leave_done" not in base.round_inputs("d", "b", 100)["operator"]
    # a patience left to the task keys as the task's seconds: the same rounds as the same patience given
    for task, seconds in (("pen_in_box", 6.0), ("rice_scoop", 10.0)):
        own = Protocol(ExperimentConfig(**lane, task=task)).round_inputs("d", "b", 100)
        stated = Protocol(ExperimentConfig(**lane, task=task, operator={"patience_s": seconds}))
        assert own["operator"]["patience_s"] == seconds and stated.round_inputs("d", "b", 100) == own
    graced = Protocol(ExperimentConfig(**lane, operator={"setback_grace_s": 2.0}))
    assert graced.round_inputs("d", "b", 100)["operator"]["setback_grace_s"] == 2.0
    for finished in ({"takeover_overtime_s": 10.0}, {"keep_unfinished_takeovers": False}):
        rounds = Protocol(ExperimentConfig(**lane, **finished))
        assert rounds.round_inputs("d", "b", 100) != base.round_inputs("d", "b", 100)
        assert rounds.train_inputs("pi_IT_a", "k") == base.train_inputs("pi_IT_a", "k")


def test_a_changed_operator_default_collects_the_rounds_again(monkeypatch):
    """Rounds are keyed on every setting their operator acts on, so no round an older default ran is reused."""
    proto = Protocol(ExperimentConfig(name="state", state_only=True, state="tcp", env_state=True))
    before = fingerprint(proto.round_inputs("d", "b", 100))

    @dataclass
    class Newer(SimOperatorConfig):  # the same operator, one default changed
        settle_s: float = 9.0

    monkeypatch.setattr(experiment_config, "SimOperatorConfig", Newer)
    assert fingerprint(proto.round_inputs("d", "b", 100)) != before
    with pytest.raises(ValueError, match="settle_s"):
        ExperimentConfig(operator={"settle": 2.0})
    with pytest.raises(ValueError, match=">= 0"):
        ExperimentConfig(operator={"settle_s": -1.0})


def test_config_names_the_fix_for_bad_input():
    with pytest.raises(ValueError, match="increasing and below"):
        ExperimentConfig(demos=30, subsets=[20, 40])
    with pytest.raises(ValueError, match="state_only"):
        ExperimentConfig(camera="wrist")
    with pytest.raises(ValueError, match="choose from"):
        ExperimentConfig(estimators=["mincovdet"])
    with pytest.raises(ValueError, match=r"--round_from=30: .*name one of them"):
        ExperimentConfig(subsets=[10, 20], round_from=30)
    with pytest.raises(ValueError, match=r"--takeover_share=1.0: a share in \(0, 1\), or null"):
        ExperimentConfig(takeover_share=1.0)
    with pytest.raises(ValueError, match=r"--takeover_overtime_s=-1.0 must be >= 0 seconds"):
        ExperimentConfig(takeover_overtime_s=-1.0)


def test_the_papers_numbers_stand_beside_the_policies_it_names_when_more_pi_I_join():
    report = object.__new__(Report)  # paper_value reads the run's config, policies and task facts alone
    report.cfg = ExperimentConfig(name="state", state_only=True)
    report.facts = task_facts("pen_in_box")
    report.unit = report.facts.score
    labels = ["π_I^10", "π_I^20", "π_I^30", "π_I^40", "π_IT^a", "π_I^60", "π_IT^b"]
    report.policies = [TrainedPolicy(f"p{i}", label, 0, None, Path("."), "") for i, label in enumerate(labels)]
    assert [report.paper_value(p) for p in report.policies] == ["—", "30 %", "—", "60 %", "100 %", "60 %", "90 %"]



def test_a_score_reads_in_its_tasks_unit_and_the_papers_numbers_as_printed():
    success, grams = task_facts("trousers_fold").score, task_facts("rice_scoop").score
    assert success.fmt(0.856) == "86 %" and success.fmt(0.856, 0.1) == "86 %"  # a rate is written without spread
    assert grams.fmt(16.23, 4.06) == "16.2 ± 4.1 g" and grams.fmt(-0.04) == "-0.0 g"
    assert success.number(-0.183, signed=True) == "-18" and grams.number(6.94, signed=True) == "+6.9"
    assert success.fmt(*task_facts("trousers_fold").paper["ee_cam"]["π_I^40"], exact=True) == "57.5 %"
    assert grams.fmt(*task_facts("rice_scoop").paper["ee_cam"]["π_IT^a"], exact=True) == "35.4 ± 11 g"

def test_round_a_deploys_the_pi_I_that_round_from_names_on_its_own_data(monkeypatch):
    """--subsets='[10, 20, 30]' --round_from=20: π_I^10 and π_I^30 join the table; round a starts from π_I^20."""
    cfg = ExperimentConfig(name="state", state_only=True, subsets=[10, 20, 30], round_from=20, rounds=["a"])
    rounds = []

    def train(self, name, label, demos, data, **kw):
        return TrainedPolicy(name, label, demos, None, Path(name), name)

    def takeover_round(self, index, r, driver, base):
        rounds.append((driver.name, base))
        return TrainedPolicy(f"pi_IT_{r}", f"π_IT^{r}", driver.demos + 20, None, Path(r), r), base

    monkeypatch.setattr(Protocol, "collect", lambda self: "D_I_60")
    monkeypatch.setattr(Protocol, "initial_data", lambda self, full: {n: f"D_I_{n}" for n in (10, 20, 30, 60)})
    monkeypatch.setattr(Protocol, "train", train)
    monkeypatch.setattr(Protocol, "takeover_round", takeover_round)
    monkeypatch.setattr(Protocol, "evaluate", lambda self, jobs: {})
    monkeypatch.setattr(Protocol, "ood", lambda self, policies, evals: {})
    _, policies, _, _ = run_protocol(cfg)
    assert rounds == [("pi_I_20", "D_I_20")]
    assert [p.name for p in policies] == ["pi_I_10", "pi_I_20", "pi_I_30", "pi_IT_a", "pi_I_60"]


def test_switches_reach_the_training_flags_and_name_the_outputs():
    ablation = Protocol(ExperimentConfig(name="cpu", context="imitate"))
    assert "--context=imitate" in ablation.train_args("pi_IT_a") and "--camera=ee_cam" in ablation.train_args("x")
    # π_I has no context frames: the same flags as the masked run's, so the ablation can take its π_I from there
    main = Protocol(ExperimentConfig(name="cpu"))
    assert ablation.train_inputs("pi_I_20", "k", 0) == main.train_inputs("pi_I_20", "k", 0)
    assert ablation.train_inputs("pi_IT_a", "k") != main.train_inputs("pi_IT_a", "k")
    # ... in its own folder and datasets, never the masked run's, reusing that run's stages (per seed too)
    a = ablation.cfg
    assert a.output_dir == Path("outputs/experiment/cpu/pen_in_box_ee_cam_context_imitate") != main.cfg.output_dir
    assert a.reuse == main.cfg.output_dir and main.cfg.reuse is None
    assert a.repo_prefix == "local/rtot_cpu_pen_in_box_ee_cam_context_imitate"
    seeded = ExperimentConfig(name="cpu", context="imitate", seeds=[1, 2]).for_seed(2)
    assert seeded.reuse == main.cfg.output_dir / "seed_2" and seeded.output_dir == a.output_dir / "seed_2"
    state = ExperimentConfig(name="cpu", state_only=True, task="rice_scoop")
    assert state.cameras == [] and state.output_dir == Path("outputs/experiment/cpu/rice_scoop_state")
    assert not any(a.startswith("--camera") for a in Protocol(state).train_args("pi_I_20"))
    assert Protocol(state).hub_ref("D_I_60").path == Path("outputs/hub/local/rtot_cpu_rice_scoop_state_D_I_60")
    lane = Protocol(ExperimentConfig(name="state", state_only=True, state="tcp", env_state=True)).robot("x")
    assert (lane.camera_names, lane.state, lane.env_state) == ([], "tcp", True)
    # π_IT draws a quarter of its samples from takeovers unless told otherwise; π_I holds none to draw
    assert "--takeover_share=0.25" in main.train_args("pi_IT_a") and not any(
        a.startswith("--takeover_share") for a in main.train_args("pi_I_20", rounds=0))
    natural = Protocol(ExperimentConfig(name="cpu", takeover_share=None))
    assert not any(a.startswith("--takeover_share") for a in natural.train_args("pi_IT_a"))
    assert natural.train_inputs("pi_I_20", "k", 0) == main.train_inputs("pi_I_20", "k", 0)
    # per round, each round's takeovers take the share and the data before keep their proportions; π_IT^a's
    # flags (and so its stage) stay the union's, which a variant of round b alone reuses
    per_round = Protocol(ExperimentConfig(name="cpu", takeover_share_per="round"))
    assert per_round.train_args("pi_IT_a") == main.train_args("pi_IT_a")
    assert "--takeover_share=0.4375" in per_round.train_args("pi_IT_b", rounds=2)
    assert "--takeover_share=0.25" in main.train_args("pi_IT_b", rounds=2)
    with pytest.raises(ValueError, match="--takeover_share_per"):
        ExperimentConfig(takeover_share_per="episode")


def test_a_tasks_own_environment_state_normalization_trains_from_the_runs_own_config(tmp_path):
    """A task's landmarks fed raw (`--env_state_norm`): its run writes the preset with that one mapping changed and
    keys its trainings on it; pen's run trains on the preset itself, its keys as before."""
    def lane(task: str, *flags: str) -> Protocol:
        return Protocol(draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/state.yaml"),
                                      args=[f"--task={task}", f"--output_dir={tmp_path / task}", *flags]))

    pen, trousers = lane("pen_in_box"), lane("trousers_fold", "--env_state_norm={trousers_fold: IDENTITY}")
    preset = ROOT / "configs/train/state.yaml"
    assert pen.train_file.samefile(preset) and not (tmp_path / "pen_in_box").exists()
    assert pen.train_inputs("pi_I_60", "k", 0)["config"] == preset.read_text()
    written = trousers.train_file
    assert written.parent == tmp_path / "trousers_fold" and written.name == "state_env_identity.yaml"
    parsed = draccus.parse(RtotTrainConfig, config_path=str(written), args=["--dataset.repo_id=x"])
    assert {k: v.value for k, v in parsed.policy.normalization_mapping.items()} == {
        "VISUAL": "MEAN_STD", "STATE": "MIN_MAX", "ENV": "IDENTITY", "ACTION": "MIN_MAX"}
    assert (parsed.steps, parsed.policy.down_dims) == (6000, (32, 64, 128))  # the rest is the preset's
    normalized = lane("trousers_fold")  # the state lane's own: the preset's min-max
    assert normalized.train_file.samefile(preset)
    assert trousers.train_inputs("pi_I_60", "k", 0) != normalized.train_inputs("pi_I_60", "k", 0)
    with pytest.raises(ValueError, match="modes of"):
        ExperimentConfig(env_state_norm={"trousers_fold": "RAW"})


@pytest.mark.parametrize("mode", CONTEXT_MODES)
def test_every_context_mode_passes_through_the_clis(mode):
    """draccus takes a flag value starting with "include" for a file to include: no mode may be spelled so."""
    assert draccus.parse(ExperimentConfig, args=[f"--context={mode}"]).context == mode
    assert draccus.parse(RtotTrainConfig, args=[f"--context={mode}", "--dataset.repo_id=x"]).context == mode


def test_bootstrap_interval_covers_the_mean_and_narrows_with_more_trials():
    rng = np.random.default_rng(0)
    x = rng.binomial(1, 0.4, 200).astype(float)
    lo, hi = bootstrap_ci(x, 2000, rng)
    lo20, hi20 = bootstrap_ci(x[:20], 2000, rng)
    assert lo < x.mean() < hi and hi - lo < hi20 - lo20


def test_intervals_over_seeds_hold_the_spread_between_training_runs():
    """Three seeds on the same 40 trials: one seed's policy is much better. Resampling seeds widens the interval
    beyond the one over the 120 pooled trials, which treats them as independent."""
    rng = np.random.default_rng(1)
    grid = np.stack([rng.binomial(1, p, 40) for p in (0.2, 0.3, 0.9)]).astype(float)
    lo, hi = bootstrap_ci(grid, 4000, rng)
    flat_lo, flat_hi = bootstrap_ci(grid.ravel(), 4000, rng)
    assert lo < grid.mean() < hi and hi - lo > 1.5 * (flat_hi - flat_lo)


def test_seeds_each_get_their_own_run_and_the_pooled_report_recomputes_from_trials(tmp_path):
    cfg = ExperimentConfig(name="state", state_only=True, seeds=[1, 2, 3], output_dir=tmp_path)
    one = cfg.for_seed(2)
    assert (one.seed, one.seeds, one.output_dir) == (2, [2], tmp_path / "seed_2")
    assert one.repo_prefix == "local/rtot_state_pen_in_box_state_s2" and Protocol(one).train_args("x")[1] == "--seed=2"
    single = ExperimentConfig(seed=7)
    assert single.seeds == [7] and single.for_seed(7) is single  # a one-seed run keeps its layout
    check = ExperimentConfig(seed=7, output_dir=tmp_path).for_seed(7, own_folder=True)  # the scale check's
    assert check.output_dir == tmp_path / "seed_7" and check.repo_prefix.endswith("_s7")
    with pytest.raises(ValueError, match="repeats"):
        ExperimentConfig(seeds=[1, 1])
    # the pooled report over three planted seeds' reports: pen-like 0/1 scores on the same trials, each seed's
    # results.json where its run leaves it
    rng = np.random.default_rng(0)
    names = [("pi_I_20", "π_I^20", 20), ("pi_I_40", "π_I^40", 40), ("pi_IT_a", "π_IT^a", 40)]

    def plant(seed: int, reused_diffs: list[float] | None = None) -> dict:
        trials = {n: {split: {"seeds": list(range(k)), "scores": rng.binomial(1, 0.3 + 0.4 * (n == "pi_IT_a"),
                                                                                k).tolist()}
                      for split, k in (("paper", 10), ("extended", 40))} for n, _, _ in names}
        diff = np.subtract(trials["pi_IT_a"]["extended"]["scores"], trials["pi_I_40"]["extended"]["scores"])
        comps = [{"policy": "π_IT^a", "against": "π_I^40", "diff": diff.mean(), "diffs": diff.tolist()}]
        if reused_diffs is not None:
            comps.append({"policy": "π_IT^a", "against": "π_IT^a of the reused run", "diffs": reused_diffs})
        # π_IT^a's data hold a quarter of the way from π_I^20's seconds to π_I^40's
        results = {"scores": {n: {"label": lab, "demos": d, "expert_s": 5.0 * (25 if n == "pi_IT_a" else d)}
                              for n, lab, d in names},
                   "trials": trials,
                   "comparisons": comps}
        path = cfg.for_seed(seed).output_dir / "report" / "results.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results))
        return results

    runs = {seed: plant(seed) for seed in cfg.seeds}
    assert seed_results(cfg) == runs
    text = SeedsReport(cfg, seed_results(cfg)).write().read_text()
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    assert (tmp_path / "report" / "expert_time.png").stat().st_size > 10_000 and "![](expert_time.png)" in text
    for n, label, demos in names:
        ext = np.array([r["trials"][n]["extended"]["scores"] for r in runs.values()], float)
        got = results["policies"][n]
        assert got["trials"]["extended"]["scores_by_seed"]["2"] == ext[1].tolist()
        assert got["extended_mean"] == pytest.approx(ext.mean())
        assert got["extended_ci"][0] < ext.mean() < got["extended_ci"][1]
        assert re.search(rf"\| {re.escape(label)} \| {demos} \|.* {100 * ext.mean():.0f} % \[", text)
    diff = np.array([r["comparisons"][0]["diffs"] for r in runs.values()])
    comp = results["comparisons"][0]
    assert (comp["policy"], comp["against"]) == ("π_IT^a", "π_I^40")
    assert comp["per_seed"] == pytest.approx(diff.mean(axis=1).tolist()) and comp["ci"][0] < diff.mean()
    # and against the policy round a deployed, from the trials alone (the seeds' own reports did not pair them)
    grid = {n: np.array([r["trials"][n]["extended"]["scores"] for r in runs.values()], float) for n, _, _ in names}
    comp = results["comparisons"][1]
    assert (comp["policy"], comp["against"]) == ("π_IT^a", "π_I^20")
    assert comp["per_seed"] == pytest.approx((grid["pi_IT_a"] - grid["pi_I_20"]).mean(axis=1).tolist())
    assert "| π_IT^a | π_I^20 |" in text
    # and against the π_I curve at π_IT^a's expert seconds, trial by trial
    comp = results["comparisons"][2]
    assert (comp["policy"], comp["against"]) == ("π_IT^a", "π_I^N at its expert seconds")
    curve = 0.75 * grid["pi_I_20"] + 0.25 * grid["pi_I_40"]
    assert comp["per_seed"] == pytest.approx((grid["pi_IT_a"] - curve).mean(axis=1).tolist())
    assert len(results["comparisons"]) == 3 and "| π_IT^a | π_I^N at its expert seconds |" in text
    # an ablation's seeds: each also compares its π_IT^a with the reused run's, on the same trials
    ablated = rng.choice([-1.0, 0.0, 1.0], (3, 40))
    runs = {seed: plant(seed, d.tolist()) for seed, d in zip(cfg.seeds, ablated, strict=True)}
    SeedsReport(cfg, seed_results(cfg)).write()
    comps = json.loads((tmp_path / "report" / "results.json").read_text())["comparisons"]
    assert [(c["policy"], c["against"]) for c in comps] == [("π_IT^a", "π_I^40"), ("π_IT^a", "π_I^20"),
                                                            ("π_IT^a", "π_IT^a of the reused run"),
                                                            ("π_IT^a", "π_I^N at its expert seconds")]
    assert comps[2]["per_seed"] == pytest.approx(ablated.mean(axis=1).tolist())
    plant(1)  # seed 1 without the reused run's comparison (its reused run stopped before the round): the pair is
    SeedsReport(cfg, seed_results(cfg)).write()  # pooled over none, and said where it is
    comps = json.loads((tmp_path / "report" / "results.json").read_text())["comparisons"]
    assert ("π_IT^a", "π_IT^a of the reused run") not in [(c["policy"], c["against"]) for c in comps]
    assert "Not pooled" in (text := (tmp_path / "report" / "report.md").read_text())
    assert "π_IT^a against π_IT^a of the reused run (seed 2, 3)" in text
    runs = {seed: plant(seed) for seed in cfg.seeds}
    runs[3]["scores"]["pi_IT_a"]["expert_s"] = 201.0  # beyond π_I^40's in one seed: the curve is not extrapolated
    runs[2]["scores"] = dict(reversed(runs[2]["scores"].items()))  # a seed lists its policies in another order
    SeedsReport(cfg, runs).write()
    comps = json.loads((tmp_path / "report" / "results.json").read_text())["comparisons"]
    assert [c["against"] for c in comps] == ["π_I^40", "π_I^20"]
    runs[2]["trials"]["pi_I_40"]["paper"]["seeds"] = list(range(1, 11))
    with pytest.raises(ValueError, match="different trials"):
        SeedsReport(cfg, runs).write()
    (cfg.for_seed(3).output_dir / "report" / "results.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"no report for seed 3 .*without --report_only"):
        seed_results(cfg)
    with pytest.raises(ValueError, match="two or more --seeds"):
        ExperimentConfig(seeds=[1], report_only=True)


def test_a_round_that_kept_fewer_takeovers_meets_the_pi_I_it_was_to_match():
    """A round over failing trials may keep 16 of the 20 takeovers it asked for: π_IT^a (36) still meets π_I^40."""
    assert standard_pairs({"pi_I_20": 20, "pi_IT_a": 36, "pi_I_40": 40}, {"pi_IT_a": "pi_I_20"}) == [
        ("pi_IT_a", "pi_I_40"), ("pi_IT_a", "pi_I_20")]
    assert standard_pairs({"pi_I_20": 20, "pi_IT_a": 44, "pi_I_40": 40}, {"pi_IT_a": "pi_I_20"}) == [
        ("pi_IT_a", "pi_I_20")]


@pytest.mark.slow
def test_report_only_pools_the_seeds_reports_without_running_anything(tmp_path):
    """The CLI with --report_only=true: seeds run elsewhere (their report/ folders copied in) pool into one report;
    nothing is trained, collected or evaluated, so no stage cache appears."""
    args = [f"--config_path={ROOT / 'configs/experiment/state.yaml'}", f"--output_dir={tmp_path}",
            "--seeds=[5, 6]", "--report_only=true"]
    missing = subprocess.run([sys.executable, "-m", "lerobot_rtot.scripts.experiment", *args], capture_output=True,
                             text=True, timeout=300)
    assert missing.returncode != 0 and "no report for seed 5" in missing.stderr + missing.stdout
    for seed, rate in ((5, 0.2), (6, 0.8)):
        trials = {n: {split: {"seeds": list(range(k)), "scores": [float(i < k * rate) for i in range(k)]}
                      for split, k in (("paper", 10), ("extended", 40))} for n in ("pi_I_40", "pi_IT_a")}
        results = {"scores": {"pi_I_40": {"label": "π_I^40", "demos": 40}, "pi_IT_a": {"label": "π_IT^a", "demos": 40}},
                   "trials": trials, "comparisons": [{"policy": "π_IT^a", "against": "π_I^40", "diffs": [0.0] * 40}]}
        (tmp_path / f"seed_{seed}" / "report").mkdir(parents=True)
        (tmp_path / f"seed_{seed}" / "report" / "results.json").write_text(json.dumps(results))
    subprocess.run([sys.executable, "-m", "lerobot_rtot.scripts.experiment", *args], check=True, timeout=300)
    pooled = json.loads((tmp_path / "report" / "results.json").read_text())
    assert pooled["seeds"] == [5, 6] and pooled["policies"]["pi_I_40"]["extended_mean"] == pytest.approx(0.5)
    assert "| π_I^40 | 40 | 20 % / 20 % | 80 % / 80 % |" in (tmp_path / "report" / "report.md").read_text()
    assert not list(tmp_path.rglob("stages.json"))


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("experiment")
    args = [f"--config_path={ROOT / 'configs/experiment/smoke.yaml'}", f"--output_dir={out / 'run'}",
            f"--hub={out / 'hub'}"]
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    run = subprocess.run([str(Path(sys.executable).parent / "rtot-experiment"), *args], env=env,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    return out, args, run.stderr


@pytest.mark.slow
def test_smoke_preset_runs_every_stage_and_says_where_the_report_is(smoke):
    out, _, log = smoke
    stages = json.loads((out / "run" / "stages.json").read_text())
    expected = ["collect", "subset_2", "subset_3", "train_pi_I_2", "train_pi_I_3", "train_pi_I_4", "round_a",
                "train_pi_IT_a", "round_b", "train_pi_IT_b",
                *[f"eval_{p}_{s}" for p in POLICIES for s in ("paper", "extended")], "ood"]
    # two trainings at a time, one torch thread each, each into its own log; round a beside them once π_I^2 is
    # trained (so the ledger's order is the order they started in, which varies)
    assert sorted(stages) == sorted(expected) and all("seconds" in s for s in stages.values())
    assert list(stages)[:3] == expected[:3] and list(stages)[-11:] == expected[-11:]
    for p in ["pi_I_2", "pi_I_3", "pi_I_4", "pi_IT_a", "pi_IT_b"]:
        assert "1 torch threads" in (out / "run" / "train" / f"{p}.log").read_text()
    assert json.loads(Path(stages["round_a"]["lineage"]).read_text())["inputs"]["policy"] == stages[
        "train_pi_I_2"]["policy"]
    assert f"The report: {out / 'run' / 'report' / 'report.md'}" in log
    # every dataset in the local hub; round b's union holds the initial demos and both rounds' takeovers
    merged = out / "hub" / "local" / "rtot_smoke_pen_in_box_ee_cam_D_IT_b"
    sources = [m["source"] for m in read_episode_meta(merged).values()]
    assert sources == ["scripted_expert", "scripted_expert", "takeover", "takeover"]
    assert [m.get("round") for m in read_episode_meta(merged).values()][2:] == ["a", "b"]
    lineage = json.loads(Path(stages["round_b"]["lineage"]).read_text())  # round b drives π_IT^a, trained on D_IT^a
    assert lineage["inputs"]["policy"] == stages["train_pi_IT_a"]["policy"] and lineage["inputs"]["train"] is False
    assert stages["round_b"]["collected"]["episodes"] == 1 and stages["round_b"]["collected"]["rollouts"] >= 1
    for p in POLICIES:  # each policy on the same trials
        assert stages[f"eval_{p}_paper"]["seeds"] == stages[f"eval_{POLICIES[0]}_paper"]["seeds"]


@pytest.mark.slow
def test_report_holds_the_stored_evaluation_numbers_and_its_figures(smoke):
    out, _, _ = smoke
    report = out / "run" / "report"
    text = (report / "report.md").read_text()
    stages = json.loads((out / "run" / "stages.json").read_text())
    results = json.loads((report / "results.json").read_text())
    for p in POLICIES:
        paper = np.array(stages[f"eval_{p}_paper"]["scores"])
        ext = np.array(stages[f"eval_{p}_extended"]["scores"])
        got = results["scores"][p]
        assert got["paper_mean"] == pytest.approx(paper.mean()) and got["extended_mean"] == pytest.approx(ext.mean())
        row = next(line for line in text.splitlines() if line.startswith(f"| {got['label']} |"))
        assert f"| {100 * paper.mean():.0f} % |" in row and f"{got['demo_s']:.1f}" in row
    # demonstration time: the datasets' own episode lengths
    meta = LeRobotDatasetMetadata("x", root=out / "hub" / "local" / "rtot_smoke_pen_in_box_ee_cam_D_I_4")
    total = np.asarray(meta.episodes["length"]).sum() / meta.fps
    assert results["demo_seconds"]["D_I^4"] == pytest.approx(list(np.asarray(meta.episodes["length"]) / meta.fps))
    assert re.search(rf"\| D_I\^4 \| 4 \| {total:.1f} \|", text)
    # each round's collection, from its stage and its takeovers' own facts: one takeover, from one trial, and how
    # it ended (its episode's reason) in the column for it
    for d, r in zip(results["rounds"], ("a", "b"), strict=True):
        collected = stages[f"round_{r}"]["collected"]
        assert (d["round"], d["rollouts"], d["episodes"], d["trials"]) == (r, collected["rollouts"], 1, 1)
        (reason,) = [m["reason"] for m in read_episode_meta(Path(stages[f"round_{r}"]["takeovers"]["root"])).values()]
        endings = ("release", "rollout_end", "time_limit")  # the table's order: handed back / trial done / clock
        assert d["ended"] == {k: int(k == reason) for k in endings}
        ended = " / ".join(str(d["ended"][k]) for k in endings)
        assert f"| {r} | {collected['rollouts']} | 1 | {collected['discarded']} | {ended} | 1 | — |" in text
    # the expert drove every initial frame; a takeover's context frames are the policy's
    assert results["operator_seconds"]["D_I^4"] == pytest.approx(total)
    assert 0 < results["operator_seconds"]["D_T^a"] < sum(results["demo_seconds"]["D_T^a"])
    # each policy's expert seconds: every frame of an initial set, a union's operator frames
    assert results["scores"]["pi_I_4"]["expert_s"] == pytest.approx(total)
    assert results["scores"]["pi_IT_a"]["expert_s"] == pytest.approx(results["operator_seconds"]["D_IT^a"])
    for png in ("demo_time.png", "trials.png", "violins.png", "expert_time.png"):
        assert (report / png).stat().st_size > 10_000 and f"![]({png})" in text
    assert sorted(p.name for p in report.glob("trial_*.png")) == sorted(f"trial_{p}_paper_000.png" for p in POLICIES)
    df = pd.read_parquet(out / "run" / "ood" / "distances.parquet")
    assert set(df["model"]) == set(POLICIES) and set(df["estimator"]) == {"mcd", "oas"}
    # each estimator's distance scores, then the time elapsed once: it knows no estimator
    assert [r["estimator"] for r in results["failure_prediction"]][-1] is None
    assert {r["estimator"] for r in results["failure_prediction"][:-1]} == {"mcd", "oas"}


@pytest.mark.slow
def test_a_second_run_resumes_with_nothing_left_to_do(smoke):
    _, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=args[1:])  # the CLI's flags
    proto, policies, _, _ = run_protocol(config)
    assert proto.stages.ran == [] and [p.name for p in policies] == POLICIES


@pytest.mark.slow
def test_the_scale_check_is_the_protocols_own_pi_I_and_its_trials(smoke):
    out, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=[*args[1:], "--scale_check=true"])
    before = (out / "run" / "stages.json").read_bytes()
    result = run_scale_check(config)
    assert (out / "run" / "stages.json").read_bytes() == before  # every stage it needs was the protocol's, done
    stages = json.loads(before)
    assert result["policy"] == "π_I^4" and result["expert_score"] == stages["collect"]["expert_score"]
    for split in ("paper", "extended"):
        scores = stages[f"eval_pi_I_4_{split}"]["scores"]
        assert result[split]["mean"] == pytest.approx(np.mean(scores)) and result[split]["n"] == len(scores)
    assert json.loads((out / "run" / "scale_check.json").read_text())["extended"] == result["extended"]


@pytest.mark.slow
def test_the_context_ablation_reuses_the_masked_runs_pi_I_and_compares_its_round_with_that_runs(smoke):
    out, args, _ = smoke
    main = out / "run"
    before = (main / "stages.json").read_bytes()
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=[*args[1:], "--context=imitate", "--rounds=[a]", f"--output_dir={out / 'ablation'}",
                                 f"--reuse={main}"])
    parts = run_protocol(config)
    proto = parts[0]
    # no π_I trained or evaluated again, nor round a's takeovers collected: only π_IT^a's training differs
    anew = ["train_pi_IT_a", "eval_pi_IT_a_paper", "eval_pi_IT_a_extended", "ood"]
    assert sorted(proto.stages.ran) == sorted(anew)
    ours, theirs = proto.stages.log, json.loads(before)
    for name in set(ours) - set(anew):
        assert ours[name]["reused"] and {**ours[name], "reused": None} == {**theirs[name], "reused": None}
    assert (main / "stages.json").read_bytes() == before  # the masked run is left as it was
    trained = json.loads((Path(ours["train_pi_IT_a"]["policy"]) / "train_config.json").read_text())
    assert trained["context"] == "imitate" and trained["dataset"]["repo_id"] == theirs["round_a"]["repo_id"]
    assert ours["train_pi_IT_a"]["policy"].startswith(str(out / "ablation"))
    Report(*parts).write()
    results = json.loads((out / "ablation" / "report" / "results.json").read_text())
    comps = {(c["policy"], c["against"]): c["diff"] for c in results["comparisons"]}
    d = np.subtract(ours["eval_pi_IT_a_extended"]["scores"], theirs["eval_pi_IT_a_extended"]["scores"])
    assert set(comps) == {("π_IT^a", "π_I^3"), ("π_IT^a", "π_I^2"), ("π_IT^a", "π_IT^a of the reused run")}
    assert comps["π_IT^a", "π_IT^a of the reused run"] == pytest.approx(d.mean())
    main_results = json.loads((main / "report" / "results.json").read_text())
    assert results["demo_seconds"]["D_I^4"] == main_results["demo_seconds"]["D_I^4"]  # the masked run's D_I
    assert "| train_pi_I_4 (reused) |" in (out / "ablation" / "report" / "report.md").read_text()


@pytest.mark.slow
def test_takeovers_the_detector_asks_for_where_the_operator_judges_nothing(smoke):
    """--round_detector with an operator without its own judgement: a stage fits the policy's own score for round
    a's driver, the live alert on it asks for every takeover the round keeps, and only the round anew."""
    out, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=[*args[1:], "--rounds=[a]", "--round_detector=denoising_loss",
                                 # the median of the held-out scores, which a smoke policy's four rollouts cross
                                 # (at 5 % they asked for nothing on this machine, at 7dee30e too)
                                 "--ood_alpha=0.5",
                                 "--operator={own_judgement: false}", f"--output_dir={out / 'asked'}",
                                 f"--reuse={out / 'run'}"])
    proto = run_protocol(config)[0]
    log = proto.stages.log
    ran = set(proto.stages.ran)
    assert {"detector_a", "round_a", "train_pi_IT_a"} <= ran and "train_pi_I_2" not in ran
    detector = load_detector(Path(log["detector_a"]["path"]))
    assert detector.kind == "denoising_loss" and detector.info["model"] == "pi_I_2" and np.isfinite(detector.threshold)
    takeovers = LeRobotDataset(log["round_a"]["takeovers"]["repo_id"], root=log["round_a"]["takeovers"]["root"])
    assert takeovers.meta.total_episodes >= 1
    measured = np.asarray(takeovers.hf_dataset.with_format("numpy")["takeover.ood_measured"]).ravel()
    assert measured.any()  # the policy's frames carry the live score the request came from
    lineage = json.loads(Path(log["round_a"]["lineage"]).read_text())
    assert lineage["inputs"]["policy"] == log["train_pi_I_2"]["policy"]
    with pytest.raises(ValueError, match="--round_detector"):
        ExperimentConfig(round_detector="loss")
    with pytest.raises(ValueError, match="give it at least 4 rollouts"):
        ExperimentConfig(round_detector="learned_risk", risk_rollouts=3)  # judged out of fold: 2 of each outcome


@pytest.mark.slow
def test_a_learned_risk_that_asks_is_fitted_on_the_drivers_rollouts_on_trials_of_its_own(smoke):
    """--round_detector=learned_risk: the driver plays --risk_rollouts trials alone first (a stage), on train
    trials that neither the round (10 000 on) nor the evaluations play; a driver that fails them all has no risk
    to learn, and the run says so and what to raise before the round starts."""
    out, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=[*args[1:], "--rounds=[a]", "--round_detector=learned_risk", "--risk_rollouts=4",
                                 "--operator={own_judgement: false}", f"--output_dir={out / 'risk'}",
                                 f"--reuse={out / 'run'}"])
    with pytest.raises(RuntimeError, match=r"no learned risk for π_I\^2 from its 4 rollouts alone .*raise "
                                           r"--risk_rollouts"):
        run_protocol(config)
    log = json.loads((out / "risk" / "stages.json").read_text())
    assert log["risk_a"]["seeds"] == list(range(15_000, 15_004)) and not any(log["risk_a"]["successes"])
    assert "seconds" not in log["detector_a"] and not log.get("round_a", {}).get("started")  # stopped before the round


@pytest.mark.slow
def test_without_rounds_the_initial_policies_run_alone_and_are_reported(smoke):
    """--rounds='[]': the π_I stages alone, as a confirmation runs them before its rounds so that nothing of their
    takeovers is seen first; the report lists the π_I and sets no union against D_I (it crashed there)."""
    out, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=[*args[1:], "--rounds=[]", f"--output_dir={out / 'initial'}", f"--reuse={out / 'run'}"])
    parts = run_protocol(config)
    assert not any(name.startswith(("round_", "train_pi_IT", "eval_pi_IT")) for name in parts[0].stages.log)
    text = Report(*parts).write().read_text()
    assert "π_IT" not in text and re.search(r"\| D_I\^4 \| 4 \|", text)


def plant_diagnosis(cfg: DiagnosisConfig, data: Path) -> dict[tuple[str, int], dict]:
    """Each variant's runs as their reports and stages leave them, with planted per-trial scores (π_I's the same
    in every variant: reused), and small datasets for the default round's label check."""
    rng = np.random.default_rng(3)
    demos = make(data / "demos", 1, [12, 14, 10], camera=False)  # D_I^2 is its first 2 episodes
    takeovers = make(data / "takeovers", 3, [9, 11], context=3, source="takeover", camera=False)
    datasets = {"collect": {"repo_id": demos.repo_id, "root": str(demos.path)}, "subset_2": {
        "repo_id": "local/d1_2", "root": str(subset(demos, DatasetRef("local/d1_2", data / "d2"), 2).path)},
        "takeovers": {"repo_id": takeovers.repo_id, "root": str(takeovers.path)}}
    planted: dict[tuple[str, int], dict] = {}
    initial = ["pi_I_20", "pi_I_40", *(["pi_I_60"] if cfg.round == "b" else [])]
    for variant in cfg.variants:
        for seed in cfg.seeds:
            policies = {*initial, "pi_IT_a", cfg.policy_of(variant)}
            trials = {p: {split: {"seeds": list(range(k)), "scores": rng.binomial(1, 0.5, k).tolist()}
                          for split, k in (("paper", 10), ("extended", 40))} for p in sorted(policies)}
            for p in initial:
                trials[p] = planted.get(("default", seed), {"trials": trials})["trials"][p]
            planted[variant, seed] = {"trials": trials, "operator_seconds": {f"D_T^{cfg.round}": 40.0 + seed}}
            run = cfg.run_dir(variant, seed)
            (run / "report").mkdir(parents=True)
            (run / "report" / "results.json").write_text(json.dumps(planted[variant, seed]))
            (run / "stages.json").write_text(json.dumps({**datasets, f"round_{cfg.round}": {
                "key": "k", "seconds": 1.0, "collected": {"episodes": 20, "discarded": seed, "rollouts": 9,
                                                          **({"policy_s": 60.0 * seed} if cfg.round == "b" else {})},
                "takeovers": datasets["takeovers"]}}))
    return planted


def planted_grid(planted: dict[tuple[str, int], dict], seeds: list[int], variant: str, policy: str) -> np.ndarray:
    """(seeds, trials) of `policy`'s planted scores in `variant`'s runs, the paper's trials then the extended."""
    return np.array([[*planted[variant, s]["trials"][policy]["paper"]["scores"],
                      *planted[variant, s]["trials"][policy]["extended"]["scores"]] for s in seeds], float)


def test_the_diagnosis_runs_each_variant_on_the_defaults_stages_and_tables_paired_differences(tmp_path):
    """Variants reuse the default run; the table's differences recompute from the planted per-trial scores."""
    variants = {"default": Variant(), "stats": Variant(["--round_train_args=[--normalization_stats=initial]"]),
                "more": Variant(["--subsets=[20, 27]"], policy="pi_I_27")}
    cfg = DiagnosisConfig(seeds=[5, 6], flags=["--rounds=[a]"], variants=variants, output_dir=tmp_path)
    cmd = cfg.command("stats", 6)
    assert cmd[1:4] == ["--config_path=state", "--task=pen_in_box", "--seed=6"]
    assert cmd[4:6] == ["--rounds=[a]", "--round_train_args=[--normalization_stats=initial]"]
    assert f"--reuse={tmp_path / 'seed_6' / 'default'}" in cmd
    assert f"--output_dir={tmp_path / 'seed_6' / 'stats'}" in cmd
    assert not any(a.startswith("--reuse") for a in cfg.command("default", 6))
    with pytest.raises(ValueError, match="choose from"):
        DiagnosisConfig(only=["nothing"])
    planted = plant_diagnosis(cfg, tmp_path / "data")
    cfg.variants["unfinished"] = Variant(["--x=1"])
    (cfg.run_dir("unfinished", 5) / "report").mkdir(parents=True)  # one seed of two: tabled over that seed
    (cfg.run_dir("unfinished", 5) / "report" / "results.json").write_text(json.dumps(planted["stats", 5]))
    cfg.variants["unstarted"] = Variant(["--x=2"])  # no seed: not in the table
    text = Diagnosis(cfg).write().read_text()
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    rows = {r["variant"]: r for r in results["rows"]}
    assert list(rows) == ["default", "stats", "more", "unfinished"]
    one = rows["unfinished"]  # paired with the default on its own seed
    assert one["seeds"] == [5] and one["per_seed"] == [rows["stats"]["per_seed"][0]]
    assert one["minus_default"]["diff"] == pytest.approx(
        (planted_grid(planted, [5], "stats", "pi_IT_a") - planted_grid(planted, [5], "default", "pi_IT_a")).mean())
    assert "seed 5 only) |" in text and "| — / — |" in text

    grid = partial(planted_grid, planted, cfg.seeds)

    d = grid("stats", "pi_IT_a") - grid("default", "pi_I_20")
    assert results["pi_I"]["pi_I_20"]["scores"] == grid("default", "pi_I_20").tolist()  # every difference recomputes
    assert rows["stats"]["scores"] == grid("stats", "pi_IT_a").tolist()
    assert rows["stats"]["minus_pi_I_20"]["diff"] == pytest.approx(d.mean())
    lo, hi = rows["stats"]["minus_pi_I_20"]["ci"]
    assert lo < d.mean() < hi
    assert rows["default"]["minus_default"]["diff"] == 0.0
    assert rows["more"]["mean"] == pytest.approx(grid("more", "pi_I_27").mean()) and "operator_s" not in rows["more"]
    assert rows["stats"]["operator_s"] == [45.0, 46.0] and rows["stats"]["discarded"] == [5, 6]
    assert "| stats |" in text and "20 / 5 · 20 / 6 | — / — |" in text and "| more |" in text  # rounds before
    # the policy's seconds were counted have no rate
    labels = results["label_consistency"]["5"]  # synthetic takeovers: state (3, e, i), demos (1, e, i)
    assert labels["takeovers"]["frames"] == 20 - 2 * 3 and labels["new_demos"]["frames"] == 10
    assert labels["takeovers"]["state_gap"] > labels["new_demos"]["state_gap"]
    assert labels["takeovers"]["actions_outside_range"] > 0 == labels["new_demos"]["actions_outside_range"]
    assert labels["reopens_gripper"] is None  # the synthetic episodes have no gripper


def test_a_default_that_stopped_before_its_round_leaves_its_seed_to_the_variants_own_pi_I(tmp_path):
    """A default run whose round collected too few takeovers has a π_I but no π_IT: a variant's rows still pair
    with π_I on every seed (its own run's, reused from the default), and with the default where it scored."""
    cfg = DiagnosisConfig(seeds=[5, 6], variants={"default": Variant(), "asks": Variant(["--x=1"])},
                          output_dir=tmp_path)
    planted = plant_diagnosis(cfg, tmp_path / "data")
    stopped = cfg.run_dir("default", 6) / "report" / "results.json"
    stopped.unlink()  # the default of seed 6 stopped in round a
    text = Diagnosis(cfg).write().read_text()
    rows = {r["variant"]: r for r in json.loads((tmp_path / "report" / "results.json").read_text())["rows"]}
    asks = rows["asks"]
    assert asks["seeds"] == [5, 6] and rows["default"]["seeds"] == [5]
    grid = partial(planted_grid, planted)
    assert asks["minus_pi_I_40"]["diff"] == pytest.approx(
        (grid([5, 6], "asks", "pi_IT_a") - grid([5, 6], "default", "pi_I_40")).mean())
    assert asks["minus_default"]["seeds"] == [5] and asks["minus_default"]["diff"] == pytest.approx(
        (grid([5], "asks", "pi_IT_a") - grid([5], "default", "pi_IT_a")).mean())
    assert "(seed 5) |" in text and "# Takeover diagnosis: pen_in_box, seeds 5, 6" in text
    for report in (cfg.run_dir("default", 5), cfg.run_dir("asks", 5), cfg.run_dir("asks", 6)):
        (report / "report" / "results.json").unlink()
    with pytest.raises(FileNotFoundError, match="without --report_only"):
        Diagnosis(cfg)


def test_a_diagnosis_of_round_b_scores_its_pi_IT_against_every_initial_policy(tmp_path):
    """--round=b: the rows score π_IT^b (a variant of round b's training alone reuses π_IT^a and round b's
    takeovers), against π_I^20 / 40 / 60 and the default's π_IT^b, with round b's operator seconds."""
    variants = {"default": Variant(), "per_round": Variant(["--takeover_share_per=round"])}
    cfg = DiagnosisConfig(seeds=[5, 6], round="b", variants=variants, output_dir=tmp_path)
    assert cfg.policy_of("per_round") == "pi_IT_b"
    assert f"--repo_prefix=local/diag_{tmp_path.name}_s6_per_round" in cfg.command("per_round", 6)
    planted = plant_diagnosis(cfg, tmp_path / "data")
    cfg.variants["round_a_only"] = Variant(["--rounds=[a]"])  # stopped after round a: no π_IT^b to table
    (cfg.run_dir("round_a_only", 5) / "report").mkdir(parents=True)
    trials = {p: t for p, t in planted["per_round", 5]["trials"].items() if p != "pi_IT_b"}
    (cfg.run_dir("round_a_only", 5) / "report" / "results.json").write_text(json.dumps({"trials": trials}))
    text = Diagnosis(cfg).write().read_text()
    rows = {r["variant"]: r for r in json.loads((tmp_path / "report" / "results.json").read_text())["rows"]}
    assert list(rows) == ["default", "per_round"]

    grid = partial(planted_grid, planted, cfg.seeds)

    d = grid("per_round", "pi_IT_b") - grid("default", "pi_I_60")
    assert rows["per_round"]["minus_pi_I_60"]["diff"] == pytest.approx(d.mean())
    assert rows["per_round"]["minus_default"]["diff"] == pytest.approx(
        (grid("per_round", "pi_IT_b") - grid("default", "pi_IT_b")).mean())
    assert rows["per_round"]["operator_s"] == [45.0, 46.0]
    assert rows["per_round"]["presses_per_s"] == pytest.approx([25 / 300, 26 / 360])  # kept + discarded
    assert "| 5.0 / 4.3 |" in text
    header = next(line for line in text.splitlines() if line.startswith("| variant"))
    assert "− π_I^60 | − default π_IT^b |" in header
    assert header.count("|") == next(line for line in text.splitlines() if line.startswith("| per_round")).count("|")
    assert "new demonstrations (D_I^3 beyond D_I^2)" in text
    assert "takeovers begin" not in text  # the synthetic takeovers hold no pen: nothing to read


def test_a_diagnosis_tables_how_each_rows_takeovers_begin_per_seed(tmp_path, monkeypatch):
    """Each row's round takeovers, read per seed by the task's reading (here one that counts their episodes); the
    table where --report_dir says."""
    cfg = DiagnosisConfig(seeds=[5, 6], variants={"default": Variant(), "x": Variant(["--x=1"])}, output_dir=tmp_path)
    plant_diagnosis(cfg, tmp_path / "data")
    monkeypatch.setitem(diagnosis.OPENINGS, "pen_in_box", lambda ds: {
        "takeovers": ds.meta.total_episodes, "early": 1, "late": ds.meta.total_episodes - 1})
    cfg.report_dir = tmp_path / "round_a"
    text = Diagnosis(cfg).write().read_text()
    assert (tmp_path / "round_a" / "results.json").is_file() and not (tmp_path / "report").exists()
    assert "| variant | takeovers | early | late |" in text and "| x | 2 / 2 | 1 / 1 | 1 / 1 |" in text


@pytest.mark.slow
def test_the_readmes_diagnosis_table_command_as_printed(tmp_path):
    """`rtot-diagnose ... --report_only=true` from the README, in a checkout-like folder holding finished runs."""
    argv = ["rtot-diagnose", *readme_command("rtot-diagnose", containing="--report_only=true")]
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    cfg = draccus.parse(DiagnosisConfig, config_path=str(ROOT / argv[1].split("=", 1)[1]), args=[])
    cfg.output_dir = tmp_path / cfg.output_dir
    plant_diagnosis(cfg, tmp_path / "data")
    p = subprocess.run([str(Path(sys.executable).parent / argv[0]), *argv[1:]], cwd=tmp_path, capture_output=True,
                       text=True, env={**os.environ, "HF_HUB_OFFLINE": "1"}, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    table = (cfg.output_dir / "report" / "table.md").read_text()
    assert all(f"| {name} |" in table for name in cfg.variants) and "Label consistency" in table


@pytest.mark.parametrize("path", sorted((ROOT / "configs" / "diagnosis").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_shipped_diagnosis_runs_variants_the_experiment_accepts(path):
    """Each variant's command, as `rtot-diagnose` would run it, parses into a valid experiment (a typo in a flag
    otherwise surfaces an hour into the default's run), with the variant's own flags in effect."""
    cfg = draccus.parse(DiagnosisConfig, config_path=str(path), args=[])
    for variant in cfg.variants:
        argv = with_shipped_config(cfg.command(variant, cfg.seeds[0]), "experiment")
        run = draccus.parse(ExperimentConfig, config_path=argv[1].removeprefix("--config_path="), args=argv[2:])
        assert (run.task, run.seed, run.output_dir) == (cfg.task, cfg.seeds[0], cfg.run_dir(variant, cfg.seeds[0]))
        assert (run.reuse is None) == (variant == "default")
        if "--round_detector=plan_loss" in cfg.variants[variant].flags:
            assert run.round_detector == "plan_loss" and run.operator.get("own_judgement") is False


def test_a_takeover_that_undoes_a_grasp_is_counted(tmp_path):
    """Three takeovers begin with the gripper closed: the operator opens it at once in one, keeps it closed in one,
    and carries for a second before it lets go in one (an operator who finishes: not undone); a fourth begins
    open."""
    feats = {"observation.state": {"dtype": "float32", "shape": (2,), "names": ["x.pos", "gripper.pos"]},
             "action": {"dtype": "float32", "shape": (1,), "names": ["gripper.pos"]},
             "intervention": {"dtype": "bool", "shape": (1,), "names": None}}
    ds = LeRobotDataset.create("local/grip", fps=10, features=feats, root=tmp_path / "grip", use_videos=False)
    for state, commands in ((1.0, [1.0, 0.0, 0.0]), (1.0, [1.0, 1.0, 1.0]), (1.0, [1.0] * 10 + [0.0]),
                            (0.0, [0.0, 0.0, 1.0])):
        for i, command in enumerate([None, *commands]):  # a context frame, then the operator's
            ds.add_frame({"observation.state": np.array([i, state], np.float32), "task": "t",
                          "action": np.array([command if command is not None else state], np.float32),
                          "intervention": np.array([command is not None])})
        ds.save_episode()
    ds.finalize()
    assert reopened_grasps(LeRobotDataset("local/grip", root=tmp_path / "grip")) == pytest.approx(1 / 4)


def takeover_features(task: str) -> tuple[list[str], dict]:
    """A task's environment state names, and the features of its takeovers in the state lane's tcp layout (tool
    position and gripper), a gripper command and who drives."""
    names = list(TASKS[task].env_state_names)
    return names, {
        "observation.state": {"dtype": "float32", "shape": (4,), "names": [*TCP_NAMES[:3], "gripper.pos"]},
        "observation.environment_state": {"dtype": "float32", "shape": (len(names),), "names": names},
        "action": {"dtype": "float32", "shape": (1,), "names": ["gripper.pos"]},
        "intervention": {"dtype": "bool", "shape": (1,), "names": None}}


def test_how_pen_takeovers_begin_is_read_from_the_context_and_the_first_operator_frame(tmp_path):
    """Five takeovers: the pen carried in the context, then lost; a grasp closed beside the pen with the hand risen
    8 cm; one closed 1 cm above it; one open; one the operator never drove (not a takeover)."""
    names, feats = takeover_features("pen_in_box")
    ds = LeRobotDataset.create("local/pen", fps=10, features=feats, root=tmp_path / "p", use_videos=False)
    pen = np.array([0.0, -0.1, 0.008])
    takeovers = ((0.1, (0, -0.1, 0.2), 1.0, True), (0.008, (0.01, -0.1, 0.088), 1.0, True),
                 (0.008, (0.01, -0.1, 0.018), 1.0, True), (0.008, (0, -0.1, 0.1), 0.0, True),
                 (0.008, (0, -0.1, 0.1), 1.0, False))
    for context_pen_z, tool, grip, operator in takeovers:
        for z, drives in ((context_pen_z, False), (0.008, operator)):
            at = dict(zip(("pen.x", "pen.y", "pen.z"), (pen[0], pen[1], z), strict=True))
            at |= {f"pen.d{c}": at[f"pen.{c}"] - t for c, t in zip("xyz", tool, strict=True)}
            env = np.array([at.get(n.removesuffix(".pos"), 0.0) for n in names], np.float32)
            ds.add_frame({"observation.state": np.array([*tool, grip], np.float32),
                          "observation.environment_state": env, "action": np.array([grip], np.float32),
                          "intervention": np.array([drives]), "task": "t"})
        ds.save_episode()
    ds.finalize()
    assert takeover_openings(LeRobotDataset("local/pen", root=tmp_path / "p")) == {
        "takeovers": 4, "dropped": 1, "risen_without": 1, "closed_low": 1, "open": 1}
    with pytest.raises(ValueError, match=re.escape("--robot.env_state=true")):
        ref = make(tmp_path / "s", 0, [5], camera=False)
        takeover_openings(LeRobotDataset(ref.repo_id, root=ref.root))


@pytest.mark.parametrize("tool_z", [0.2, None])
def test_a_trousers_policys_grasps_are_told_apart_as_empty_dropped_and_carried(tmp_path, tool_z):
    """One rollout, three grasps: closed over the flat cloth; the left hem lifted and let go far from its waist;
    the right hem lifted and let go over its waist. The landmarks seen from a tool 0.2 m up (the task's layout
    since its revision 2), or as they lie (`tool_z` None: datasets recorded before)."""
    names = list(TASKS["trousers_fold"].env_state_names)
    if tool_z is None:
        names = [n.replace(".dx.", ".x.").replace(".dy.", ".y.").replace(".dz.", ".z.") for n in names]
    feats = {"observation.state": {"dtype": "float32", "shape": (4,), "names": [*TCP_NAMES[:3], "gripper.pos"]},
             "observation.environment_state": {"dtype": "float32", "shape": (len(names),), "names": names},
             "action": {"dtype": "float32", "shape": (1,), "names": ["gripper.pos"]}}
    ds = LeRobotDataset.create("local/grasps", fps=10, features=feats, root=tmp_path / "g", use_videos=False)
    tool = np.array([0.0, 0.0, tool_z or 0.0])
    at = {f"{leg}.{part}.{c}": 0.004 if c == "z" else 0.0 for leg in ("left", "right") for part in ("hem", "knee")
          for c in "xyz"} | {f"{leg}.waist.{c}": 0.2 if c == "y" else 0.0 for leg in ("left", "right") for c in "xy"}
    frames = [(1.0, {})] * 5 + [(0.0, {})]  # empty: nothing rises
    frames += [(1.0, {"left.hem.z": 0.1})] * 5 + [(0.0, {"left.hem.z": 0.05})]  # let go 0.2 m short
    frames += [(1.0, {"right.hem.z": 0.1})] * 5 + [(0.0, {"right.hem.y": 0.18})]  # let go over the waist
    for grip, changes in frames:
        env = {**at, **changes}
        seen = [env[n.removesuffix(".pos").replace(".d", ".")] - (tool["xyz".index(n[-5])] if tool_z else 0.0)
                for n in names]
        ds.add_frame({"observation.state": np.r_[tool, grip].astype(np.float32),
                      "observation.environment_state": np.array(seen, np.float32),
                      "action": np.array([grip], np.float32), "task": "t"})
    ds.save_episode()
    ds.finalize()
    assert grasp_outcomes(LeRobotDataset("local/grasps", root=tmp_path / "g")) == {
        "empty": 1.0, "dropped": 1.0, "carried": 1.0}


def test_grasp_outcomes_of_a_dataset_without_the_trousers_landmarks_say_what_they_need(tmp_path):
    ref = make(tmp_path / "s", 0, [5], camera=False)
    with pytest.raises(ValueError, match=re.escape("--robot.env_state=true")):
        grasp_outcomes(LeRobotDataset(ref.repo_id, root=ref.root))


def test_grasps_the_operator_undid_are_told_apart_as_of_nothing_and_of_a_held_hem(tmp_path):
    """Three takeovers: the operator opens a gripper closed on nothing, one holding the left hem up, and keeps one."""
    names, feats = takeover_features("trousers_fold")
    ds = LeRobotDataset.create("local/undone", fps=10, features=feats, root=tmp_path / "u", use_videos=False)
    tool_z = 0.2
    for hem_z, command in ((0.004, 0.0), (0.1, 0.0), (0.1, 1.0)):
        env = np.array([((hem_z if n == "left.hem.dz.pos" else 0.004) - tool_z) if n.endswith("dz.pos") else 0.0
                        for n in names], np.float32)
        for operator in (False, True, True):
            ds.add_frame({"observation.state": np.array([0.0, 0.0, tool_z, 1.0], np.float32),
                          "observation.environment_state": env,
                          "action": np.array([command if operator else 1.0], np.float32),
                          "intervention": np.array([operator]), "task": "t"})
        ds.save_episode()
    ds.finalize()
    assert undone_grasps(LeRobotDataset("local/undone", root=tmp_path / "u")) == {
        "takeovers": 3, "undone": 2, "empty": 1, "held": 1}


def trousers_frames(root: Path, episodes: list[list[tuple[dict[str, float], float, bool]]],
                    tool=(0.1, 0.1, 0.05)) -> LeRobotDataset:
    """Trousers frames in the task's layout, seen from a tool at `tool`: per episode, per frame, the landmarks
    changed from the left hem lying on its waist and the right leg flat (hem at y = -0.2), the gripper, and whether
    the operator drives."""
    names, feats = takeover_features("trousers_fold")
    ds = LeRobotDataset.create("local/trousers", fps=10, features=feats, root=root, use_videos=False)
    lying = {f"{leg}.{part}.{c}": 0.0 for leg in ("left", "right") for part in ("hem", "knee") for c in "xyz"} | {
        f"{leg}.waist.{c}": 0.2 if c == "y" else 0.0 for leg in ("left", "right") for c in "xy"} | {
        "left.hem.y": 0.19, "right.hem.y": -0.2}
    for frames in episodes:
        for changes, grip, operator in frames:
            at = lying | changes
            seen = [at[n.removesuffix(".pos").replace(".d", ".")] - tool["xyz".index(n[-5])] for n in names]
            ds.add_frame({"observation.state": np.r_[tool, grip].astype(np.float32),
                          "observation.environment_state": np.array(seen, np.float32),
                          "action": np.array([grip], np.float32), "intervention": np.array([operator]), "task": "t"})
        ds.save_episode()
    ds.finalize()
    return LeRobotDataset("local/trousers", root=root)


def test_takeovers_that_leave_the_legs_folded_and_folds_the_operator_undid_are_counted(tmp_path):
    """Two takeovers, the left leg folded at the press in both: the operator folds the right one in the first, and in
    the second drags the right leg's waist away from a hem that lay on it, while the left stays."""
    episodes = [[(press, 1.0, False), (press, 1.0, True), (end, 1.0, True)]
                for press, end in (({}, {"right.hem.y": 0.21}),
                                   ({"right.hem.y": 0.2}, {"right.hem.y": 0.2, "right.waist.y": 0.3}))]
    assert takeover_folds(trousers_frames(tmp_path / "f", episodes)) == {"takeovers": 2, "folded": 1, "unfolded": 1}


def test_the_picks_and_places_a_trousers_rollout_ends_without_are_counted(tmp_path):
    """Three rollouts, the left leg picked and placed in each: the right one placed too (score 1.0), laid 8 cm short
    of its waist without its hem held (0.5: neither its pick nor its place), and on its waist but still in the
    fingers of a tool at its hem (0.75: picked, not placed)."""
    ends = [({"right.hem.y": 0.2}, 0.0), ({"right.hem.y": 0.12}, 0.0),
            ({"right.hem.x": 0.1, "right.hem.y": 0.1, "right.hem.z": 0.05, "right.waist.x": 0.1,
              "right.waist.y": 0.12}, 1.0)]
    ds = trousers_frames(tmp_path / "r", [[({}, 0.0, False), (end, grip, False)] for end, grip in ends])
    for e, score in enumerate((1.0, 0.5, 0.75)):
        append_episode_meta(ds.root, e, score=score)
    assert missing_parts(LeRobotDataset("local/trousers", root=ds.root)) == pytest.approx(
        {"places": 2 / 3, "short": 1 / 3, "picks": 1 / 3})
