"""Every command this package installs answers `--help` (a stray `%` in a flag's comment once broke one)."""

import ast
import subprocess
import sys
from importlib.metadata import distribution

import pytest

SCRIPTS = sorted(ep.name for ep in distribution("lerobot_robot_rtot").entry_points if ep.group == "console_scripts")

# Each command's own entry point, called as its console script calls it, in one fresh process (one import of
# torch and LeRobot for all of them instead of one each).
EVERY_HELP = """
import contextlib, io, sys
from importlib.metadata import distribution
answers = {}
for ep in distribution("lerobot_robot_rtot").entry_points:
    if ep.group != "console_scripts":
        continue
    sys.argv, out = [ep.name, "--help"], io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            ep.load()()
        code = 0
    except SystemExit as e:
        code = e.code or 0
    except Exception as e:  # the command broke before it could answer
        code = repr(e)[:300]
    answers[ep.name] = (code, "usage:" in out.getvalue())
print(repr(answers))
"""


def test_the_package_installs_its_commands():
    assert {"rtot-record", "rtot-train", "rtot-experiment", "rtot-dataset"} <= set(SCRIPTS)


@pytest.mark.slow
def test_every_command_answers_help():
    p = subprocess.run([sys.executable, "-c", EVERY_HELP], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    answers = ast.literal_eval(p.stdout.strip().splitlines()[-1])
    assert sorted(answers) == SCRIPTS
    assert {name: a for name, a in answers.items() if a != (0, True)} == {}
