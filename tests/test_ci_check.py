"""The CI check of a reproduced Table 1 (.ci/check_table1.py) passes on a Table 1 made
here (n = 1000 per p, as the check demands, on 8 s of the scenario) and fails on each
defect it is meant to catch. The committed results/ are checked by .ci/run itself."""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import ROOT, small_config

from linterp.io.results import write_tune
from linterp.report.table1 import make_report
from linterp.tuning import tune


def _check_module():
    spec = importlib.util.spec_from_file_location("check_table1", ROOT / ".ci" / "check_table1.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


check = _check_module()


@pytest.fixture(scope="module")
def table1(tmp_path_factory):
    """tune_li_{lsq,paper}_p{0,1,2}.parquet and report/ as `make table1` lays them out."""
    d = tmp_path_factory.mktemp("table1")
    cfg = small_config()
    for p in (0, 1, 2):
        for law in ("lsq", "paper"):
            write_tune(tune(cfg, p, n=1000, seed=0, jobs=1, v_law=law), d)
    make_report(d, d / "report", robust=False, log=lambda s: None)
    return d


@pytest.fixture
def copy(table1, tmp_path):
    d = tmp_path / "results"
    shutil.copytree(table1, d)
    return d


def _edit(path, column, fn):
    """Rewrite one column of a results file, keeping its linterp metadata."""
    t = pq.read_table(path)
    i = t.schema.get_field_index(column)
    new = pa.array(fn(t.column(column).to_numpy().copy()))
    t = t.set_column(i, column, new).replace_schema_metadata(t.schema.metadata)
    pq.write_table(t, path)


def test_a_fresh_table1_passes(copy, table1, capsys):
    assert check.main(str(copy), against=str(table1)) == 0
    assert "Table 1 check passed" in capsys.readouterr().out


def _fails(d, fragment, capsys, against=None):
    assert check.main(str(d), against=against) == 1
    err = capsys.readouterr().err
    assert fragment in err, err


def test_wrong_gain_fails(copy, capsys):
    # a relative error of 1e-7 in K1 is far above rounding (≤ 1e-12 here): must be caught
    _edit(copy / "tune_li_lsq_p1.parquet", "K1", lambda k: k * (1 + 1e-7))
    _fails(copy, "p=1: K1 violates eqs. (26)-(27)", capsys)


def test_cost_not_decreasing_fails(copy, capsys):
    _edit(copy / "tune_li_lsq_p2.parquet", "cost", lambda c: c + 1.0)
    _fails(copy, "does not strictly decrease", capsys)


def test_stable_divergence_fails(copy, capsys):
    def one_diverged(s):
        s[3] = "diverged"
        return s

    _edit(copy / "tune_li_lsq_p0.parquet", "status", one_diverged)
    _fails(copy, "p=0: 1 stable-law runs diverged", capsys)


def test_paper_law_with_other_roots_fails(copy, capsys):
    _edit(copy / "tune_li_paper_p2.parquet", "r1", lambda r: np.roll(r, 1))
    _fails(copy, "tune_li_paper_p2.parquet: different roots", capsys)


def test_report_not_matching_files_fails(copy, capsys):
    _edit(copy / "tune_li_lsq_p0.parquet", "cost", lambda c: c * 0.5)
    _fails(copy, "report.md Table 1 does not give", capsys)


def test_reproduction_against_committed(copy, table1, capsys):
    _edit(copy / "tune_li_lsq_p1.parquet", "cost", lambda c: c * (1 + 1e-5))
    _fails(copy, "p=1: costs differ from the committed", capsys, against=str(table1))


def test_missing_file_fails(copy, capsys):
    (copy / "tune_li_lsq_p2.parquet").unlink()
    _fails(copy, "does not exist", capsys)
