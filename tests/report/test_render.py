"""report.md and report.html render: every Markdown table has as many cells per row as
its separator (so no table falls back to raw text), exponents are superscripts in the
HTML, `report` names every file it writes and a missing paper-law table names
--no-paper-law."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, small_config
from typer.testing import CliRunner

from linterp.cli import app
from linterp.errors import LinterpError
from linterp.io.results import write_tune
from linterp.report.html import markdown_to_html, superscripts
from linterp.report.markdown import cell, split_row, table_problems
from linterp.report.table1 import make_report
from linterp.report.windows import windows_markdown
from linterp.tuning import tune

runner = CliRunner()

# the header of the experiment window tables before the fix: 10 cells against 8
OLD_HEADER = (
    "| gains | controller | reached at (s) | |e| after reach: median / 95 % / max (m) | "
    "follows | whole | reach | common |\n|---|---|---|---|---|---|---|---|\n"
)


def _tables(text: str) -> int:
    return sum(1 for ln in text.splitlines() if ln.startswith("|---"))


def test_table_problems_sees_an_unescaped_pipe_and_cell_escapes_it():
    assert table_problems(OLD_HEADER) == ["line 1: 10 cells, separator has 8"]
    fixed = OLD_HEADER.replace("|e|", cell("|e|"))
    assert table_problems(fixed) == [] and cell("|e|") == "\\|e\\|"
    assert cell(cell("a|b")) == "a\\|b"  # escaping twice changes nothing
    assert split_row("| a \\| b | c |") == [" a \\| b ", " c "]
    # a row with a missing cell is found, and a fenced block is not a table
    assert table_problems("| a | b |\n|---|---|\n| 1 |\n") == ["line 3: 1 cells, separator has 2"]
    assert table_problems("```\n| a | b |\n|---|\n```\n") == []
    # markdown-it (the HTML renderer) agrees: the broken header is no table, the fixed one is
    assert "<table>" not in markdown_to_html(OLD_HEADER, ROOT)
    assert "<table>" in markdown_to_html(fixed, ROOT) and "|e|" in markdown_to_html(fixed, ROOT)


def _experiment_runs(d, errors: dict):
    d.mkdir(parents=True)
    for name in ("square", "circles"):
        for lab, e in errors.items():
            e = np.asarray(e, dtype=float)
            pd.DataFrame({"t": np.arange(e.size) * 0.1, "e_x": e, "e_y": 0 * e}).to_parquet(
                d / f"{name}_{lab}.parquet"
            )


def test_window_tables_render(tmp_path):
    base = np.array([1.0, 0.5, 0.04, 0.02, 0.01, 0.01])
    errs = {f"C{i}": base * (1 + i) for i in range(1, 6)}
    _experiment_runs(tmp_path / "a", errs)
    _experiment_runs(tmp_path / "b", errs)
    text = windows_markdown({"Table 1 gains": tmp_path / "a", "robust gains": tmp_path / "b"})
    assert _tables(text) == 3 and table_problems(text) == []
    assert markdown_to_html(text, tmp_path).count("<table>") == 3


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    d = tmp_path_factory.mktemp("results")
    for p in (0, 1):
        write_tune(tune(small_config(), p, n=6, seed=0, jobs=1), d)
    return d


def test_report_tables_and_superscripts_render(results, tmp_path):
    lines = []
    path = make_report(results, tmp_path / "rep", paper_law=False, log=lines.append)
    text = path.read_text()
    assert table_problems(text) == [] and _tables(text) >= 2
    page = (path.parent / "report.html").read_text()
    assert page.count("<table>") == _tables(text)
    assert "C^Φ" in text and "s^−j" in text  # the Markdown keeps its carets
    assert "C<sup>Φ</sup>" in page and "s<sup>−j</sup>" in page
    body = page.split("<body>")[1].split("<script>")[0]
    text_only = re.sub(r"<[^>]*>", "", re.sub(r"<code>.*?</code>", "", body, flags=re.S))
    assert "^" not in text_only
    # every file it wrote is named: the page, the Markdown and each linked figure
    wrote = {ln.removeprefix("wrote ") for ln in lines if ln.startswith("wrote ")}
    on_disk = {str(f) for f in path.parent.iterdir()}
    assert wrote == on_disk and {"report.md", "report.html", "fig2.png"} <= {
        f.rsplit("/", 1)[-1] for f in wrote
    }


def test_superscripts_leave_code_and_attributes_alone():
    html = '<p>C^Φ, <code>x^2</code> <img alt="C^Φ" src="a.png"> m^-1 and a^bcdef</p>'
    assert superscripts(html) == (
        '<p>C<sup>Φ</sup>, <code>x^2</code> <img alt="C^Φ" src="a.png"> m<sup>-1</sup> and a^bcdef</p>'
    )


def test_report_command_prints_every_file_and_names_no_paper_law(results, tmp_path):
    out = tmp_path / "rep"
    res = runner.invoke(
        app, ["report", "--results", str(results), "--out", str(out), "--no-robust"]
    )
    assert res.exit_code == 2 and "--no-paper-law" in res.stderr, res.output
    assert not out.exists()
    with pytest.raises(LinterpError, match="--no-paper-law"):
        make_report(results, out, log=None)
    res = runner.invoke(app, ["report", "--results", str(results), "--out", str(out),
                              "--no-paper-law", "--no-robust"])  # fmt: skip
    assert res.exit_code == 0, res.output
    printed = {
        ln.removeprefix("wrote ") for ln in res.stdout.splitlines() if ln.startswith("wrote")
    }
    assert printed == {str(f) for f in out.iterdir()} and len(printed) >= 4


def test_schema_reference_table_renders():
    from linterp.scenario.schema import build_schema

    text = build_schema().table()
    assert table_problems(text) == [] and _tables(text) == 1


def test_every_committed_markdown_table_has_consistent_columns():
    """A static check of the committed text (README, docs, the results' reports and
    summaries): a table whose rows disagree with its separator renders as raw text."""
    files = [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "results").rglob("*.md")]
    assert len(files) > 20
    bad = {str(f.relative_to(ROOT)): table_problems(f.read_text()) for f in files}
    assert {f: p for f, p in bad.items() if p} == {}
