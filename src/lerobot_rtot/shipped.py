"""The configuration files that ship inside the package (`lerobot_rtot/configs/`; the repository's top-level
`configs/` is a link to it). Found through `importlib.resources`, so an installed wheel finds its presets as a
checkout does, and every command takes a shipped file by name: `--config_path=state` is
`configs/<kind>/state.yaml`."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped(kind: str) -> Path:
    """The folder of shipped `kind` configs (train, experiment)."""
    return Path(str(resources.files("lerobot_rtot") / "configs" / kind))


def named(kind: str, name: str) -> Path:
    path = shipped(kind) / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in shipped(kind).glob("*.yaml"))
        raise FileNotFoundError(f"no {kind} config named {name!r}: pass one of {names} or a config file's path")
    return path


def config_file(config: str | Path, kind: str) -> Path:
    """A shipped config's name (tiny, cpu, state, ...) or a config file, as the file."""
    return Path(config) if str(config).endswith((".yaml", ".yml", ".json")) else named(kind, str(config))


def with_shipped_config(argv: list[str], kind: str) -> list[str]:
    """`argv` with a `--config_path=NAME` that names a shipped config (and no file) replaced by its path."""
    flag = "--config_path="
    return [f"{flag}{config_file(a.removeprefix(flag), kind)}"
            if a.startswith(flag) and not Path(a.removeprefix(flag)).exists() else a for a in argv]
