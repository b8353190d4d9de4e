"""This package's commands run by their own entry points, as their console scripts call them, several in one
fresh process: one import of torch and LeRobot for all of them instead of one each."""

import json
import os
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

RUNNER = """
import contextlib, io, json, sys
from importlib.metadata import distribution
points = {ep.name: ep for ep in distribution("lerobot_robot_rtot").entry_points if ep.group == "console_scripts"}
answers = []
for argv in json.loads(sys.argv[1]):
    sys.argv, out, err = argv, io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            points[argv[0]].load()()
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else int(e.code is not None)
        except BaseException as e:  # the command broke without its one-line error
            code = repr(e)[:300]
    answers.append([code, out.getvalue(), err.getvalue()])
print(json.dumps(answers))
"""


@dataclass
class Answer:
    code: int | str  # the exit status, or the exception that escaped the command
    stdout: str
    stderr: str


def run_commands(*commands: list[str], timeout: float = 600) -> list[Answer]:
    p = subprocess.run([sys.executable, "-c", RUNNER, json.dumps(commands)], capture_output=True, text=True,
                       timeout=timeout, env={**os.environ, "HF_HUB_OFFLINE": "1"})
    assert p.returncode == 0, p.stderr[-3000:]
    return [Answer(*a) for a in json.loads(p.stdout.strip().splitlines()[-1])]


def readme_command(program: str, paths: dict[str, str] | None = None, containing: str = "") -> list[str]:
    """The arguments of the README's first `program` command (holding `containing`), continuation lines joined
    and its comment dropped, exactly as printed but for the flags in `paths` (a placeholder path, set to a real
    one): a test that runs it meets what a user who copies it meets."""
    lines = (Path(__file__).parents[1] / "README.md").read_text().splitlines()
    for i, line in enumerate(lines):
        if not line.startswith(f"{program} "):
            continue
        text = line
        while text.rstrip().endswith("\\"):
            i += 1
            text = text.rstrip()[:-1] + " " + lines[i].strip()
        if containing in text:
            args = shlex.split(text.split("#")[0])[1:]
            paths = paths or {}
            return [f"{a.split('=', 1)[0]}={paths[a.split('=', 1)[0]]}" if a.split("=", 1)[0] in paths else a
                    for a in args]
    raise AssertionError(f"the README prints no {program} command holding {containing!r}")
