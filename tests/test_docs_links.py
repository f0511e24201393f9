"""Every docs page the code, the tests and the docs send a reader to exists (a renamed or never
written page leaves a dead pointer: tplfd.vision.heights pointed at a heights page that never was)."""

from __future__ import annotations

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = re.compile(r"\bdocs/([A-Za-z0-9_.-]+\.md)\b")
SOURCES = ("shared", "services", "tests", "docs", "deploy")


def _texts():
    yield ROOT / "README.md"
    for folder in SOURCES:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.suffix in (".py", ".md", ".toml", ".json5", ".sh") or path.name in ("demo", "test"):
                if path.is_file() and ".venv" not in path.parts:
                    yield path


def test_every_docs_page_named_in_the_project_exists():
    missing = sorted({f"{path.relative_to(ROOT)}: docs/{name}"
                      for path in _texts() for name in PAGE.findall(path.read_text(errors="replace"))
                      if not (ROOT / "docs" / name).is_file()})
    assert missing == []


def test_the_check_finds_a_page_named_in_a_docstring():
    assert PAGE.findall("Accuracy and what fails: " + "docs/" + "heights.md.") == ["heights.md"]
