"""One reader for every kind of table: each kind linterp writes is recognised, the kinds
that hold gains are accepted wherever gains are read, and the best row is the minimum of
the table's own objective, never a NaN."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.errors import LinterpError
from linterp.io.kinds import GAINS_KINDS, KINDS, read_table
from linterp.io.results import META_KEY
from linterp.report.robust import export_best_gains

runner = CliRunner()
FAST = ["--config", str(TABLE1), "--set", "simulation.n_steps=20", "--quiet"]


def _ok(args):
    res = runner.invoke(app, [str(a) for a in args])
    assert res.exit_code == 0, res.output
    return res


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """One table of every kind, each written by the command that writes it."""
    d = tmp_path_factory.mktemp("kinds")
    _ok(["tune", "--p", "1", "--n", "4", "--out", d / "mc", *FAST])
    _ok(["search", "--p", "1", "--method", "sobol", "--budget", "4", "--out", d / "s", *FAST])
    rob = ["--scenario-set", "nominal", "--n-scenarios", "2", "--n", "4", "--out", d / "rob"]
    _ok(["robust", "--p", "1", *rob, *FAST])
    cand = d / "rob" / "tune_nominal_li_p1_candidates.parquet"
    gains = export_best_gains(cand, d / "gains", "mean")
    _ok(["validate", "--gains", cand, "--scenario-set", "nominal", "--n-scenarios", "2",
         "--out", d / "val"])  # fmt: skip
    _ok(["experiment", "square", "--controllers", "C1", "--out", d / "exp"])
    return {
        "montecarlo": d / "mc" / "tune_li_lsq_p1.parquet",
        "history": d / "mc" / "tune_li_lsq_p1_history.parquet",
        "search": d / "s" / "tune_li_lsq_p1_sobol.parquet",
        "candidates": cand,
        "matrix": d / "rob" / "tune_nominal_li_p1_matrix.parquet",
        "gains": gains,
        "validation": d / "val" / "validate_tune_nominal_li_p1_candidates.parquet",
        "experiment": d / "exp" / "square_C1.parquet",
    }


def test_every_kind_linterp_writes_is_recognised_and_passes_its_checks(made):
    for name, path in made.items():
        assert read_table(path).kind.name == name, path
    assert set(made) <= set(KINDS)


@pytest.mark.parametrize("kind", ["matrix", "history", "validation", "experiment"])
def test_a_kind_without_gains_is_refused_naming_the_file_and_its_kind(made, kind):
    with pytest.raises(LinterpError) as e:
        read_table(made[kind], GAINS_KINDS, "gains")
    assert str(made[kind]) in str(e.value) and KINDS[kind].what.split(" (")[0] in str(e.value)
    assert e.value.param == "gains"


def _with_objective(src, dst, objective):
    """A copy of a candidates table with its ``objective`` column replaced."""
    t = pq.read_table(src)
    i = t.column_names.index("objective")
    pq.write_table(t.set_column(i, "objective", pa.array(objective, pa.float64())), dst)
    return dst


def test_a_candidates_table_is_gains_for_simulate_export_and_compare_by_its_objective(
    made, tmp_path
):
    # the objective's minimum is at a row that is not the minimum of the mean column
    mean = pq.read_table(made["candidates"]).column("mean").to_numpy()
    j = 1 if int(np.argmin(mean)) != 1 else 2
    obj = np.array([4.0, 3.0, 2.0, np.inf])
    obj[j] = 0.5
    cand = _with_objective(made["candidates"], tmp_path / "c_candidates.parquet", obj)
    res = _ok(["simulate", "--gains", cand, *FAST[:4]])
    assert f"sim {j} (its objective 0.5)" in res.output
    _ok(["export", "--from", cand, "--out", tmp_path / "x", "--lang", "json"])
    assert json.loads((tmp_path / "x" / "linterp_li.json").read_text())["sim"] == j
    res = _ok(["compare", made["montecarlo"], cand])
    assert "diverged=1" in res.output  # the infeasible candidate (+inf) counts as diverged
    t = read_table(cand, GAINS_KINDS, "gains")
    assert t.best_row() == j and t.objective == "objective"


def test_a_one_row_gains_table_is_accepted_without_sim(made):
    res = _ok(["simulate", "--gains", made["gains"], *FAST[:4]])
    sim = int(pq.read_table(made["gains"]).column("sim")[0].as_py())
    assert f"sim {sim} (its cost" in res.output


def test_a_nan_is_never_the_best_row(made, tmp_path):
    cand = _with_objective(
        made["candidates"], tmp_path / "n_candidates.parquet", [np.inf, 2.0, 1.0, 3.0]
    )
    t = read_table(cand)
    t.df.loc[2, "objective"] = np.nan  # what a reader of a lying file could meet
    assert t.best_row() == 1
    t.df["objective"] = np.nan
    with pytest.raises(LinterpError, match="no row with status ok"):
        t.best_row()


def test_a_best_row_that_diverged_is_never_chosen(made, tmp_path):
    t = read_table(made["montecarlo"])
    b = t.best_row()
    t.df.loc[b, "status"] = "diverged"
    assert t.best_row() != b


def test_report_refuses_a_gains_table_by_its_kind(made, tmp_path):
    res = runner.invoke(app, ["report", "--results", str(made["gains"].parent), "--out",
                              str(tmp_path / "r"), "--no-paper-law"])  # fmt: skip
    assert res.exit_code == 2 and "exported gains table" in res.stderr
    assert not (tmp_path / "r").exists()


def test_history_without_budget_is_refused(made, tmp_path):
    t = pq.read_table(made["history"])
    meta = json.loads(t.schema.metadata[META_KEY])
    del meta["budget"]
    f = tmp_path / "h.parquet"
    pq.write_table(t.replace_schema_metadata({META_KEY: json.dumps(meta)}), f)
    with pytest.raises(LinterpError, match="'budget'"):
        read_table(f)


def test_a_report_of_a_table_whose_every_run_diverged_is_written_whole(made, tmp_path):
    t = pq.read_table(made["montecarlo"])
    for name, values in (("cost", [np.inf] * 4), ("status", ["diverged"] * 4)):
        i = t.column_names.index(name)
        t = t.set_column(i, name, pa.array(values, t.schema.field(name).type))
    (tmp_path / "res").mkdir()
    pq.write_table(t, tmp_path / "res" / "tune_li_lsq_p1.parquet")
    out = tmp_path / "rep"
    _ok(["report", "--results", tmp_path / "res", "--out", out, "--no-paper-law"])
    assert {"report.md", "fig2.png", "cost_vs_roots.png"} <= {f.name for f in out.iterdir()}
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # no staging left
