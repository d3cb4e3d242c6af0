"""The code's shape, checked: short functions, one version, no notes a user cannot see."""

from __future__ import annotations

import ast
import re
import sys

from helpers import ROOT

import linterp

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10, the declared minimum: the backport that src uses too
    import tomli as tomllib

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


def _guarded(node: ast.AST, parents: dict) -> bool:
    """True when ``node`` sits under ``if sys.version_info >= (3, 11)`` or in a ``try``
    whose handler catches the ImportError of Python 3.10."""
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.If) and "version_info" in ast.unparse(node.test):
            return True
        if isinstance(node, ast.Try) and any(
            "ImportError" in ast.unparse(h.type or ast.Name("BaseException")) for h in node.handlers
        ):
            return True
    return False


def test_tomllib_is_imported_only_with_the_python_310_fallback():
    """tomllib is in the standard library from Python 3.11; requires-python is >= 3.10, so
    a bare ``import tomllib`` breaks import (and test collection) on 3.10."""
    bare = []
    for path in sorted([*SRC.rglob("*.py"), *(ROOT / "tests").rglob("*.py")]):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        parents = {c: n for n in ast.walk(tree) for c in ast.iter_child_nodes(n)}
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if "tomllib" in names and not _guarded(node, parents):
                bare.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bare, bare
