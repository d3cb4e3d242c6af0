"""Provenance and words: a gains file names the linterp that computed it, export says
what its cost is, compare gives every file its own label and warns on mixed costs."""

from __future__ import annotations

import shutil

import pytest
from helpers import small_config
from typer.testing import CliRunner

from linterp import __version__
from linterp.cli import app
from linterp.io.results import read_tune, write_tune
from linterp.report.robust import export_best_gains
from linterp.scenario.sets import SETS_DIR
from linterp.tuning import tune

runner = CliRunner()


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("prov")
    text = (SETS_DIR / "offset.toml").read_text()
    sset = d / "tiny.toml"
    sset.write_text(text.replace('name = "offset"', 'name = "tiny"'))
    res = runner.invoke(app, ["robust", "--p", "1", "--n", "8", "--n-scenarios", "2",
                              "--scenario-set", str(sset), "--cost", "whole", "--objective",
                              "mean", "--out", str(d), "--jobs", "1", "--set",
                              "simulation.n_steps=80"])  # fmt: skip
    assert res.exit_code == 0, res.output
    cand = d / "tune_tiny_li_p1_candidates.parquet"
    assert read_tune(cand)[1]["version"] == __version__
    return export_best_gains(cand, d / "gains", objective="mean"), d


def test_gains_file_exports_name_the_linterp_version(gains_file, tmp_path):
    path, _ = gains_file
    meta = read_tune(path)[1]
    assert meta["version"] == __version__ and meta["exported_by_version"] == __version__
    res = runner.invoke(app, ["export", "--from", str(path), "--lang", "c", "--out",
                              str(tmp_path / "c")])  # fmt: skip
    assert res.exit_code == 0, res.output
    header = (tmp_path / "c" / "linterp_params.h").read_text()
    assert f"written by linterp {__version__}" in " ".join(header.split())
    assert "linterp ?" not in header
    # the robust objective is named, not called "cost"
    assert "mean of the per-scenario whole cost over 2 scenarios" in " ".join(res.stdout.split())
    assert "(cost " not in res.stdout
    res = runner.invoke(app, ["export", "--from", str(path), "--lang", "yaml", "--out",
                              str(tmp_path / "y")])  # fmt: skip
    assert res.exit_code == 0, res.output
    yaml = next((tmp_path / "y").glob("*.yaml")).read_text()
    assert f'table_linterp_version: "{__version__}"' in yaml or (
        f"table_linterp_version: {__version__}" in yaml
    )


def test_compare_labels_are_unique_and_mixed_costs_warn(gains_file, tmp_path):
    gains, _ = gains_file
    for d in ("a", "b"):
        write_tune(tune(small_config(), 1, n=6, seed=ord(d), jobs=1), tmp_path / d)
    a, b = tmp_path / "a" / "tune_li_lsq_p1.parquet", tmp_path / "b" / "tune_li_lsq_p1.parquet"
    res = runner.invoke(app, ["compare", str(a), str(b)])
    assert res.exit_code == 0, res.output
    assert "  a/tune_li_lsq_p1.parquet" in res.stdout and "  b/tune_li_lsq_p1.parquet" in res.stdout
    assert "warning" not in res.stderr and "Costs C^Φ (eq. 25):" in res.stdout
    shutil.copy(gains, tmp_path / "gains.parquet")
    res = runner.invoke(app, ["compare", str(a), str(tmp_path / "gains.parquet")])
    assert res.exit_code == 0, res.output
    assert res.stderr.startswith("warning: the files' costs are different quantities")
    assert "tune_li_lsq_p1.parquet: C^Φ" in res.stderr and "mean of the per-scenario" in res.stderr
