"""Every committed figure belongs to exactly one make target, and that target writes it:
`make figures` regenerates them all (the Makefile's FIGURES_* table, `make figures-list`).

A static check of the repository's files and of `make -n` (nothing is run)."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from helpers import ROOT

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs make")

# where figures are kept: results/ and the benchmarks' measured outputs
FIGURE_DIRS = ("results", "benchmarks/results", "docs")


def _make(*args: str) -> str:
    return subprocess.run(["make", "-s", *args], cwd=ROOT, capture_output=True, text=True,
                          check=True, timeout=60).stdout  # fmt: skip


def _table() -> dict[str, list[str]]:
    rows = [ln.split(":", 1) for ln in _make("figures-list").splitlines() if ":" in ln]
    return {t.strip(): pats.split() for t, pats in rows}


def test_each_committed_figure_belongs_to_exactly_one_target():
    table = _table()
    assert len(table) >= 8
    owned: dict[str, list[str]] = {}
    for target, patterns in table.items():
        for pat in patterns:
            hits = sorted(str(p.relative_to(ROOT)) for p in ROOT.glob(pat))
            assert hits, f"{target}: {pat} matches no committed figure"
            for h in hits:
                owned.setdefault(h, []).append(target)
    figures = {str(p.relative_to(ROOT)) for d in FIGURE_DIRS for p in (ROOT / d).rglob("*.png")}
    assert figures, "no figures found"
    assert {f: ts for f, ts in owned.items() if len(ts) > 1} == {}  # no figure twice
    assert sorted(figures - set(owned)) == []  # none without a target
    # `make figures` runs every one of those targets
    every = set(_make("-n", "figures").splitlines())
    for target in table:
        lines = set(_make("-n", target).splitlines())
        assert lines and lines <= every, target


def test_each_target_writes_where_its_figures_are():
    for target, patterns in _table().items():
        dry = _make("-n", target)
        for pat in patterns:
            for fig in ROOT.glob(pat):
                rel = fig.relative_to(ROOT)
                # the file itself, or a directory holding it (two levels at least) is an output
                places = [str(rel)] + [str(p) for p in rel.parents if len(p.parts) >= 2]
                assert any(p in dry for p in places), (target, str(rel))
