"""The code's shape, checked: short functions, one version, no notes a user cannot see."""

from __future__ import annotations

import ast
import re

import tomllib
from helpers import ROOT

import linterp

SRC = ROOT / "src" / "linterp"
MAX_LINES = 60


def test_no_function_is_longer_than_60_lines():
    long = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_LINES:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n})")
    assert not long, long


def test_the_version_is_written_once():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and meta["project"]["dynamic"] == ["version"]
    version = meta["tool"]["scikit-build"]["metadata"]["version"]
    assert version["input"] == "src/linterp/_version.py"
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: \"?{re.escape(linterp.__version__)}\"?$", cff, re.M)


def test_no_document_cites_notes_a_user_cannot_see():
    places = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *SRC.rglob("*.py")]
    places += [*(ROOT / "configs").glob("*.toml"), ROOT / "Makefile"]
    cited = [str(p.relative_to(ROOT)) for p in places if "NOTES §" in p.read_text()]
    assert not cited, cited
