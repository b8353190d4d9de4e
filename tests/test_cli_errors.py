"""A path a user got wrong is named in one line: a missing dataset folder, a missing policy, a damaged file."""

import shutil
from pathlib import Path

import pytest

from commands import run_commands
from lerobot_rtot.datasets import DatasetRef
from synthetic import make


@pytest.fixture(scope="module")
def damaged(tmp_path_factory) -> tuple[DatasetRef, Path]:
    """A dataset whose data file lost its end (a copy killed mid-write), and that file."""
    ref = make(tmp_path_factory.mktemp("ds") / "d", 1, [4, 5], camera=False)
    data = next((ref.path / "data").rglob("*.parquet"))
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    return ref, data


def test_a_damaged_file_is_named_with_the_fix(damaged):
    ref, data = damaged
    with pytest.raises(ValueError, match=f"{data} is damaged.*restore it"):
        ref.load()


def test_a_recording_that_did_not_end_normally_names_repair(damaged, tmp_path):
    ref, _ = damaged
    copy = DatasetRef(ref.repo_id, tmp_path / "c")
    shutil.copytree(ref.path, copy.path)
    (copy.path / "meta" / "rtot_commit.json").write_text("{}")  # what the recording writer leaves until it closes
    with pytest.raises(ValueError, match=f"--root={copy.path} --operation.type=repair"):
        copy.load()


CASES = ["missing dataset", "damaged dataset", "missing policy", "dataset for training", "negative context",
         "no trials", "detector without its policy", "no image size", "round without its data", "token not text",
         "malformed config", "damaged training data", "damaged merge source", "unknown teleoperator", "unknown task",
         "unknown trial split", "unknown state layout", "an operator nobody asks"]
USAGE_ERRORS = {"unknown teleoperator"}  # argparse's, exit 2


@pytest.fixture(scope="module")
def answers(damaged, tmp_path_factory) -> dict[str, tuple]:
    """Each case's command, all run in one process: (its answer, the path it must name, where nothing may be)."""
    ref, data = damaged
    tmp = tmp_path_factory.mktemp("cli")
    missing = tmp / "nowhere"
    ood_yaml = tmp / "ood.yaml"
    bad_yaml = tmp / "bad.yaml"
    bad_yaml.write_text("models: [\n  {name: p\n")  # a bracket never closed
    ood_yaml.write_text(f"models: [{{name: p, policy: {missing}, repo_id: {ref.repo_id}, root: {ref.path}}}]\n"
                        f"rollouts: [{{repo_id: {ref.repo_id}, root: {ref.path}}}]\n")
    cases = {
        "missing dataset": (["rtot-dataset", "--repo_id=local/x", f"--root={missing}", "--operation.type=info"],
                            str(missing)),
        "damaged dataset": (["rtot-dataset", f"--repo_id={ref.repo_id}", f"--root={ref.path}",
                             "--operation.type=info"], str(data)),
        "missing policy": (["rtot-sim-eval", f"--policy.path={missing}", f"--output_dir={tmp / 'eval'}"],
                           str(missing)),
        "dataset for training": (["rtot-train", "--policy.type=diffusion", "--dataset.repo_id=local/x",
                                  f"--dataset.root={missing}", f"--output_dir={tmp / 'train'}"], str(missing)),
        "negative context": (["rtot-record", "--robot.type=rtot_sim", "--robot.id=sim", "--teleop.type=rtot_sim_expert",
                              "--teleop.robot_id=sim", "--context_s=-1", "--dataset.repo_id=local/x",
                              f"--dataset.root={tmp / 'rec'}", "--dataset.single_task=t"], "--context_s=-1"),
        "no trials": (["rtot-sim-eval", f"--policy.path={missing}", "--eval.n_episodes=0",
                       f"--output_dir={tmp / 'eval'}"], "--eval.n_episodes=0"),
        "detector without its policy": (["rtot-ood", f"--config_path={ood_yaml}", f"--output_dir={tmp / 'ood'}"],
                                        str(missing)),
        "no image size": (["rtot-experiment", "--image_size=0", f"--output_dir={tmp / 'exp'}"], "--image_size=0"),
        "round without its data": (["rtot-round", "--round_name=a", f"--policy.path={missing}",
                                    "--base_repo_id=local/x", f"--base_root={missing}", "--num_takeovers=1",
                                    "--robot.type=rtot_sim", "--teleop.type=rtot_sim_operator",
                                    f"--output_dir={tmp / 'round'}", "--dataset.repo_id=local/t",
                                    f"--dataset.root={tmp / 'rec'}"], str(missing)),
        "token not text": (["rtot-record", "--robot.type=rtot_sim", "--robot.id=sim", "--teleop.type=rtot_network",
                            "--teleop.token=s\udcffcret", "--dataset.repo_id=local/x", f"--dataset.root={tmp / 'rec'}",
                            "--dataset.single_task=t"], "--teleop.token"),  # a non-UTF-8 argument, as Python reads it
        "damaged training data": (["rtot-train", "--policy.type=diffusion", f"--dataset.repo_id={ref.repo_id}",
                                   f"--dataset.root={ref.path}", f"--output_dir={tmp / 'train'}"], str(data)),
        "damaged merge source": (["rtot-dataset", "--operation.type=merge",
                                  f"--operation.repo_ids=[{ref.repo_id}, {ref.repo_id}]",
                                  f"--operation.roots=[{ref.path}, {ref.path}]", "--new_repo_id=local/m",
                                  f"--new_root={tmp / 'merged'}"], str(data)),
        "unknown teleoperator": (["rtot-record", "--robot.type=rtot_sim", "--robot.id=sim", "--teleop.type=nosuch",
                                  "--dataset.repo_id=local/x", f"--dataset.root={tmp / 'rec'}",
                                  "--dataset.single_task=t"], "invalid choice: 'nosuch' (choose from"),
        "unknown task": (["rtot-record", "--robot.type=rtot_sim", "--robot.id=sim", "--robot.task=nosuch",
                          "--teleop.type=rtot_sim_expert", "--teleop.robot_id=sim", "--dataset.repo_id=local/x",
                          f"--dataset.root={tmp / 'rec'}", "--dataset.single_task=t"],
                         "--robot.task='nosuch' is not known; choose one of ['pen_in_box', 'rice_scoop'"),
        "malformed config": (["rtot-ood", f"--config_path={bad_yaml}", f"--output_dir={tmp / 'ood'}"], str(bad_yaml)),
        # every command that runs simulated trials checks its sim options one way (sim/options.py)
        "unknown trial split": (["rtot-sim-eval", f"--policy.path={missing}", "--env.trial_split=nosuch",
                                 f"--output_dir={tmp / 'eval'}"], "--env.trial_split='nosuch' is not known"),
        "unknown state layout": (["rtot-experiment", "--state=nosuch", f"--output_dir={tmp / 'exp'}"],
                                 "--state='nosuch' is not known; choose one of ['pose', 'tcp', 'tilt']"),
        "an operator nobody asks": (["rtot-experiment", "--operator={own_judgement: false}",
                                     f"--output_dir={tmp / 'exp'}"], "pass --round_detector"),
    }
    got = run_commands(*(args for args, _ in cases.values()))
    return {case: (answer, named, tmp) for (case, (_, named)), answer in zip(cases.items(), got, strict=True)}


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_each_command_says_what_is_wrong_in_one_line(case, answers):
    answer, named, tmp = answers[case]
    lines = answer.stderr.strip().splitlines()
    assert answer.code == (2 if case in USAGE_ERRORS else 1), answer.stderr[-3000:]
    assert "Traceback" not in answer.stderr and "usage:" not in answer.stderr, answer.stderr[-3000:]
    assert named in lines[-1], lines[-1]
    assert not any((tmp / name).exists() for name in ("eval", "train", "rec", "ood", "exp", "round", "merged"))
