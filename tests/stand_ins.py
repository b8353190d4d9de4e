"""Stand-ins for hardware that is not here (a speaker): a command on PATH that writes what it was given."""

from pathlib import Path


def command_on_path(tmp_path: Path, monkeypatch, name: str, before: str = "") -> Path:
    """Make `name` the only command on PATH (so no real player or speaker is found instead); returns the file
    each call appends its arguments to, after running `before` (give its commands by absolute path)."""
    heard = tmp_path / f"{name}.args"
    script = tmp_path / "bin" / name
    script.parent.mkdir(exist_ok=True)
    script.write_text(f'#!/bin/sh\n{before}\necho "$@" >> {heard}\n')
    script.chmod(0o755)
    monkeypatch.setenv("PATH", str(script.parent))
    return heard
