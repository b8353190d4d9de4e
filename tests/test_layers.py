"""One direction of dependence: a module imports only from its own layer or the layers below it."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "lerobot_rtot"

# Lowest first. A name is a subpackage or module of lerobot_rtot (dotted for a module inside a subpackage that
# sits higher than its siblings); a module's layer is that of its longest listed prefix.
LAYERS = [
    # foundations: no simulator, no policy
    {"threads", "scratch", "atomic", "ledger", "lazy", "schema", "episode_meta", "shipped", "choices",
     "lerobot_internals", "columns"},
    {"sim"},  # MuJoCo scenes, tasks, experts
    {"robots"},  # the simulator as a LeRobot robot
    {"teleoperators", "envs", "datasets"},  # devices, the gym/lerobot-eval env, dataset tools
    {"ood"},  # detectors: the mathematics of the distance
    {"policy"},  # a trained policy: loaded, run, embedded
    {"takeover", "viz", "ood.analysis"},  # the control loop and its writer; Algorithm 1 over policies
    {"recording"},  # sessions through a robot: takeovers, demos, rollouts
    {"training"},  # training and rounds
    {"experiment"},  # the paper's protocol
    {"scripts", "registration", "__init__"},  # command lines and LeRobot/gym registration
]


def layer(name: str) -> int:
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        prefix = ".".join(parts[:n])
        for i, names in enumerate(LAYERS):
            if prefix in names:
                return i
    raise AssertionError(f"lerobot_rtot.{name} is in no layer: add it to LAYERS")


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" and len(parts) > 1 else parts)


def imported(path: Path) -> set[str]:
    """The lerobot_rtot modules `path` imports, as dotted names below the package."""
    package = module_name(path).split(".")[:-1] if path.name != "__init__.py" else module_name(path).split(".")
    if path.parent == PACKAGE:
        package = []
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - node.level + 1]
            if node.module:
                names.add(".".join([*base, node.module]))
            else:
                names.update(".".join([*base, a.name]) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("lerobot_rtot."):
            names.add(node.module.removeprefix("lerobot_rtot."))
        elif isinstance(node, ast.Import):
            names.update(a.name.removeprefix("lerobot_rtot.") for a in node.names if a.name.startswith("lerobot_rtot."))
    return names


def test_no_module_imports_from_a_layer_above_its_own():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = module_name(path)
        for dep in imported(path):
            if layer(dep) > layer(me):
                upward.append(f"{me} (layer {layer(me)}) imports {dep} (layer {layer(dep)})")
    assert upward == []


def test_the_check_sees_an_upward_import():
    assert layer("sim.world") < layer("policy.runner") < layer("recording.demos")
    assert "policy.runner" in imported(PACKAGE / "recording" / "demos.py")


def test_registering_the_plugin_loads_no_simulator_and_sets_no_environment():
    """What every LeRobot CLI pays on a machine with the plugin installed, even one driving a real arm."""
    import os
    import subprocess
    import sys

    code = ("import os, sys; import lerobot_robot_rtot; "
            "print(sorted(m for m in ('mujoco', 'matplotlib', 'lerobot_rtot.sim.world', 'cv2') if m in sys.modules), "
            "'MUJOCO_GL' in os.environ)")
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[-2] == "[] False", out.stdout
