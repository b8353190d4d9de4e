"""The shipped configs (presets, experiment configs) are package data: taken by name, and found by an installed
wheel outside the checkout."""

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from lerobot_rtot.shipped import named, shipped, with_shipped_config

ROOT = Path(__file__).resolve().parents[1]


def test_a_shipped_config_is_taken_by_name_and_a_file_stays_a_file(tmp_path):
    own = tmp_path / "state"  # a file of a shipped config's name, in the working folder: the user's file wins
    own.write_text("{}")
    argv = ["rtot-train", "--config_path=state", "--steps=3", f"--config_path={own}"]
    assert with_shipped_config(argv, "train") == ["rtot-train", f"--config_path={named('train', 'state')}",
                                                  "--steps=3", f"--config_path={own}"]
    assert named("train", "state").parent == shipped("train")
    with pytest.raises(FileNotFoundError, match=r"no experiment config named 'stat'.*'smoke'.*'state'"):
        with_shipped_config(["--config_path=stat"], "experiment")


def test_the_repositorys_configs_are_the_packages():
    assert (ROOT / "configs").resolve() == shipped("train").parent.resolve()


@pytest.mark.slow
def test_an_installed_wheel_finds_every_shipped_config_outside_the_checkout(tmp_path):
    source = tmp_path / "source"  # pip builds in the tree it is given: a copy keeps the checkout clean
    shutil.copytree(ROOT, source, symlinks=True, ignore=shutil.ignore_patterns(
        ".git", ".venv", "outputs", "build", "*.egg-info", "__pycache__", "docs", ".*_cache"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "--no-index",
                    "-w", str(tmp_path / "dist"), str(source)], check=True)
    site = tmp_path / "site"
    zipfile.ZipFile(next((tmp_path / "dist").glob("*.whl"))).extractall(site)
    probe = ("import json, lerobot_rtot; from lerobot_rtot.shipped import named, shipped; "
             "from lerobot_rtot.sim.catalog import TASK_FACTS; "
             "print(json.dumps({'package': lerobot_rtot.__file__, 'state': str(named('train', 'state')), "
             "'files': {k: sorted(p.name for p in shipped(k).glob('*.yaml')) for k in ('train', 'experiment')}, "
             "'tasks': sorted(TASK_FACTS)}))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True,
                         env={"PYTHONPATH": str(site), "PATH": ""})
    assert out.returncode == 0, out.stderr[-2000:]
    found = json.loads(out.stdout)
    assert Path(found["package"]).is_relative_to(site)  # the wheel's copy, not the checkout's
    assert Path(found["state"]).read_text() == (ROOT / "configs/train/state.yaml").read_text()
    assert found["files"] == {k: sorted(p.name for p in (ROOT / "configs" / k).glob("*.yaml"))
                              for k in ("train", "experiment")}
    assert found["tasks"] == ["pen_in_box", "rice_scoop", "trousers_fold"]  # each task's folder is in the wheel
