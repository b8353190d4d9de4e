"""This package's commands run by their own entry points, as their console scripts call them, several in one
fresh process: one import of torch and LeRobot for all of them instead of one each."""

import json
import os
import subprocess
import sys
from dataclasses import dataclass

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
