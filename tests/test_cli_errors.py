"""A path a user got wrong is named in one line: a missing dataset folder, a missing policy, a damaged file."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lerobot_rtot.datasets import DatasetRef
from synthetic import make

BIN = Path(sys.executable).parent
ENV = {**os.environ, "HF_HUB_OFFLINE": "1"}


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


@pytest.mark.slow
@pytest.mark.parametrize("case", ["missing dataset", "damaged dataset", "missing policy", "dataset for training"])
def test_each_command_says_what_is_wrong_in_one_line(case, damaged, tmp_path):
    ref, data = damaged
    missing = tmp_path / "nowhere"
    args, named = {
        "missing dataset": (["rtot-dataset", "--repo_id=local/x", f"--root={missing}", "--operation.type=info"],
                            str(missing)),
        "damaged dataset": (["rtot-dataset", f"--repo_id={ref.repo_id}", f"--root={ref.path}",
                             "--operation.type=info"], str(data)),
        "missing policy": (["rtot-sim-eval", f"--policy.path={missing}", f"--output_dir={tmp_path / 'eval'}"],
                           str(missing)),
        "dataset for training": (["rtot-train", "--policy.type=diffusion", "--dataset.repo_id=local/x",
                                  f"--dataset.root={missing}", f"--output_dir={tmp_path / 'train'}"], str(missing)),
    }[case]
    p = subprocess.run([str(BIN / args[0]), *args[1:]], env=ENV, capture_output=True, text=True, timeout=300)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr[-3000:]
    assert named in lines[-1], lines[-1]
    assert not (tmp_path / "eval").exists() and not (tmp_path / "train").exists()
