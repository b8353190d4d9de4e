"""The README and the design and result notes under docs/ link only to files that are there."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
LINK = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")  # a markdown link's target, without its anchor


@pytest.mark.parametrize("note", NOTES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(note):
    targets = [t for t in LINK.findall(note.read_text()) if not re.match(r"[a-z]+:", t)]  # not https: or mailto:
    missing = [t for t in targets if not (note.parent / t).exists()]
    assert not missing, f"{note.relative_to(ROOT)} links to files that are not there: {missing}"
