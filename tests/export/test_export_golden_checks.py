"""The golden test of an export can fail: a C step that forgets its state, a golden.csv
cut short, renumbered or with a field that is not a number are all caught, in double and
in float."""

from __future__ import annotations

import pytest
from export_fixtures import make_table, needs_cc

from linterp.export import export_controller
from linterp.export.native import run_golden_test

pytestmark = needs_cc


@pytest.fixture(scope="module")
def li_table(tmp_path_factory):
    return make_table(tmp_path_factory.mktemp("li"), "li", 2, "lsq")


def _export(li_table, d, precision):
    res = export_controller(li_table, out_dir=d, precision=precision)
    return res.spec


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_unchanged_export_passes(li_table, tmp_path, precision):
    spec = _export(li_table, tmp_path, precision)
    proc = run_golden_test(tmp_path, spec, precision)
    assert proc.returncode == 0 and "PASS" in proc.stdout, proc.stdout + proc.stderr
    assert "stored state vs the recorded next" in proc.stdout


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("forget", ["s->theta_ref = theta_next;", "s->U[0][q] = s->U[0][q] + c->Ts * e[q];"])  # fmt: skip
def test_a_step_that_does_not_store_its_state_fails(li_table, tmp_path, precision, forget):
    spec = _export(li_table, tmp_path, precision)
    src = tmp_path / "linterp_li.c"
    text = src.read_text()
    assert text.count(forget) == 1
    src.write_text(text.replace(forget, "/* the state write-back removed */"))
    proc = run_golden_test(tmp_path, spec, precision)
    assert proc.returncode == 1 and "FAIL" in proc.stdout, proc.stdout


def _cut(path, keep):
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[: keep + 1]))


@pytest.mark.parametrize("keep", [1, 5])
@pytest.mark.parametrize("precision", ["double", "float"])
def test_a_golden_csv_cut_short_fails(li_table, tmp_path, keep, precision):
    spec = _export(li_table, tmp_path, precision)
    _cut(tmp_path / "golden.csv", keep)
    proc = run_golden_test(tmp_path, spec, precision)
    assert proc.returncode == 2 and f"has {keep} rows" in proc.stderr, proc.stderr


def _edit_row(path, row, column, value):
    lines = path.read_text().splitlines()
    fields = lines[row + 1].split(",")
    fields[column] = value
    lines[row + 1] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    "column, value",
    [(0, "3"), (1, "0.5abc"), (1, ""), (2, "x")],  # n renumbered, trailing text, empty, a word
)
def test_a_golden_row_that_is_not_numbers_fails(li_table, tmp_path, column, value):
    spec = _export(li_table, tmp_path, "double")
    _edit_row(tmp_path / "golden.csv", 7, column, value)
    proc = run_golden_test(tmp_path, spec, "double")
    assert proc.returncode == 2 and "bad row 8" in proc.stderr, proc.stderr
