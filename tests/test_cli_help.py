"""Every command this package installs answers `--help` (a stray `%` in a flag's comment once broke one)."""

from importlib.metadata import distribution

import pytest

from commands import run_commands

SCRIPTS = sorted(ep.name for ep in distribution("lerobot_robot_rtot").entry_points if ep.group == "console_scripts")


def test_the_package_installs_its_commands():
    assert {"rtot-record", "rtot-train", "rtot-experiment", "rtot-dataset"} <= set(SCRIPTS)


@pytest.mark.slow
def test_every_command_answers_help():
    answers = dict(zip(SCRIPTS, run_commands(*([name, "--help"] for name in SCRIPTS)), strict=True))
    assert {name: a.code for name, a in answers.items() if a.code != 0 or "usage:" not in a.stdout} == {}
