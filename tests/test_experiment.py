"""The paper's experiment: cached stages, and the smoke preset end to end with its report."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import draccus
import numpy as np
import pandas as pd
import pytest
from lerobot.datasets import LeRobotDatasetMetadata

from lerobot_rtot.episode_meta import read_episode_meta
from lerobot_rtot.experiment import ExperimentConfig, SeedsReport, run_protocol
from lerobot_rtot.experiment.protocol import Protocol
from lerobot_rtot.experiment.report import bootstrap_ci
from lerobot_rtot.experiment.stages import Stages

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ["pi_I_2", "pi_I_3", "pi_IT_a", "pi_I_4", "pi_IT_b"]  # the paper's table order at smoke size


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


def test_config_names_the_fix_for_bad_input():
    with pytest.raises(ValueError, match="increasing and below"):
        ExperimentConfig(demos=30, subsets=[20, 40])
    with pytest.raises(ValueError, match="state_only"):
        ExperimentConfig(camera="wrist")
    with pytest.raises(ValueError, match="choose from"):
        ExperimentConfig(estimators=["mincovdet"])


def test_switches_reach_the_training_flags_and_name_the_outputs():
    ablation = Protocol(ExperimentConfig(name="cpu", context="include"))
    assert "--context=include" in ablation.train_args("pi_I_20") and "--camera=ee_cam" in ablation.train_args("x")
    state = ExperimentConfig(name="cpu", state_only=True, task="rice_scoop")
    assert state.cameras == [] and state.output_dir == Path("outputs/experiment/cpu/rice_scoop_state")
    assert not any(a.startswith("--camera") for a in Protocol(state).train_args("pi_I_20"))
    assert Protocol(state).hub_ref("D_I_60").path == Path("outputs/hub/local/rtot_cpu_rice_scoop_state_D_I_60")
    lane = Protocol(ExperimentConfig(name="state", state_only=True, state="tcp", env_state=True)).robot("x")
    assert (lane.camera_names, lane.state, lane.env_state) == ([], "tcp", True)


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
    with pytest.raises(ValueError, match="repeats"):
        ExperimentConfig(seeds=[1, 1])
    # the pooled report over three planted runs: pen-like 0/1 scores on the same trials
    rng = np.random.default_rng(0)
    names = [("pi_I_40", "π_I^40", 40), ("pi_IT_a", "π_IT^a", 40)]
    runs = []
    for seed in cfg.seeds:
        evals = {(n, split): {"seeds": list(range(k)), "scores": rng.binomial(1, 0.3 + 0.4 * (n == "pi_IT_a"),
                                                                               k).tolist()}
                 for n, _, _ in names for split, k in (("paper", 10), ("extended", 40))}
        policies = [SimpleNamespace(name=n, label=lab, demos=d) for n, lab, d in names]
        runs.append(SimpleNamespace(cfg=SimpleNamespace(seed=seed), evals=evals, policies=policies,
                                    fmt=lambda m, std=None: f"{100 * m:.0f} %"))
    text = SeedsReport(cfg, runs).write().read_text()
    results = json.loads((tmp_path / "report" / "results.json").read_text())
    for n, label, _ in names:
        ext = np.array([r.evals[n, "extended"]["scores"] for r in runs], float)
        got = results["policies"][n]
        assert got["trials"]["extended"]["scores_by_seed"]["2"] == ext[1].tolist()
        assert got["extended_mean"] == pytest.approx(ext.mean())
        assert got["extended_ci"][0] < ext.mean() < got["extended_ci"][1]
        assert re.search(rf"\| {re.escape(label)} \| 40 \|.* {100 * ext.mean():.0f} % \[", text)
    diff = (np.array([r.evals["pi_IT_a", "extended"]["scores"] for r in runs], float)
            - np.array([r.evals["pi_I_40", "extended"]["scores"] for r in runs], float))
    comp = results["comparisons"][0]
    assert (comp["policy"], comp["against"]) == ("π_IT^a", "π_I^40")
    assert comp["per_seed"] == pytest.approx(diff.mean(axis=1).tolist()) and comp["ci"][0] < diff.mean()
    runs[1].evals["pi_I_40", "paper"]["seeds"] = list(range(1, 11))
    with pytest.raises(ValueError, match="different trials"):
        SeedsReport(cfg, runs).write()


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
                "round_b", *[f"eval_{p}_{s}" for p in POLICIES for s in ("paper", "extended")], "ood"]
    assert list(stages) == expected and all("seconds" in s for s in stages.values())
    assert f"The report: {out / 'run' / 'report' / 'report.md'}" in log
    # every dataset in the local hub; round b's union holds the initial demos and both rounds' takeovers
    merged = out / "hub" / "local" / "rtot_smoke_pen_in_box_ee_cam_D_IT_b"
    sources = [m["source"] for m in read_episode_meta(merged).values()]
    assert sources == ["scripted_expert", "scripted_expert", "takeover", "takeover"]
    assert [m.get("round") for m in read_episode_meta(merged).values()][2:] == ["a", "b"]
    lineage = Path(stages["round_b"]["policy"]) / "rtot_lineage.json"
    assert json.loads(lineage.read_text())["inputs"]["policy"] == stages["round_a"]["policy"]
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
    # the expert drove every initial frame; a takeover's context frames are the policy's
    assert results["operator_seconds"]["D_I^4"] == pytest.approx(total)
    assert 0 < results["operator_seconds"]["D_T^a"] < sum(results["demo_seconds"]["D_T^a"])
    for png in ("demo_time.png", "trials.png", "violins.png"):
        assert (report / png).stat().st_size > 10_000 and f"![]({png})" in text
    assert sorted(p.name for p in report.glob("trial_*.png")) == sorted(f"trial_{p}_paper_000.png" for p in POLICIES)
    df = pd.read_parquet(out / "run" / "ood" / "distances.parquet")
    assert set(df["model"]) == set(POLICIES) and set(df["estimator"]) == {"mcd", "oas"}
    assert all(r["estimator"] in ("mcd", "oas") for r in results["failure_prediction"])


@pytest.mark.slow
def test_a_second_run_resumes_with_nothing_left_to_do(smoke):
    _, args, _ = smoke
    config = draccus.parse(ExperimentConfig, config_path=str(ROOT / "configs/experiment/smoke.yaml"),
                           args=args[1:])  # the CLI's flags
    proto, policies, _, _ = run_protocol(config)
    assert proto.stages.ran == [] and [p.name for p in policies] == POLICIES
