"""Every command this package installs answers `--help` (a stray `%` in a flag's comment once broke one)."""

import subprocess
import sys
from importlib.metadata import distribution
from pathlib import Path

import pytest

SCRIPTS = sorted(ep.name for ep in distribution("lerobot_robot_rtot").entry_points if ep.group == "console_scripts")


def test_the_package_installs_its_commands():
    assert {"rtot-record", "rtot-train", "rtot-experiment", "rtot-dataset"} <= set(SCRIPTS)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS)
def test_help_runs(script):
    p = subprocess.run([str(Path(sys.executable).parent / script), "--help"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "usage:" in p.stdout
