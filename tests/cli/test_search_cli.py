"""`linterp search --method …`, `--budget`, `--roots`, `--complex-pair` on the command line."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import TABLE1
from typer.testing import CliRunner

from linterp.cli import app

pytest.importorskip("cmaes")
pytest.importorskip("optuna")

runner = CliRunner()
SMALL = ["--set", "simulation.n_steps=60", "--config", str(TABLE1), "--quiet"]


def tune(out, *extra, p="1"):
    return runner.invoke(app, ["search", "--p", p, *SMALL, "--out", str(out), *extra])


def _meta(path):
    return json.loads(pq.read_schema(path).metadata[b"linterp"])


def test_every_method_writes_a_table_and_a_history_of_the_same_columns(tmp_path):
    names = {}
    for method in ("random", "sobol", "cmaes", "tpe"):
        res = tune(tmp_path, "--method", method, "--budget", "24")
        assert res.exit_code == 0, res.output
        stem = "tune_li_lsq_p1" + ("" if method == "random" else f"_{method}")
        table = pq.read_table(tmp_path / f"{stem}.parquet").to_pandas()
        hist = pq.read_table(tmp_path / f"{stem}_history.parquet").to_pandas()
        assert len(table) == len(hist) == 24
        assert set(hist["method"]) == {method}
        np.testing.assert_array_equal(hist["cost"], table["cost"])  # candidate c = sim c
        np.testing.assert_array_equal(hist["best_so_far"], np.minimum.accumulate(table["cost"]))
        assert _meta(tmp_path / f"{stem}_history.parquet")["method"] == method
        names[method] = list(hist.columns)
    assert len({tuple(v) for v in names.values()}) == 1, names


def test_roots_open_is_recorded_and_respected(tmp_path):
    res = tune(tmp_path, "--method", "cmaes", "--budget", "30", "--roots", "open")
    assert res.exit_code == 0, res.output
    path = tmp_path / "tune_li_lsq_p1_cmaes.parquet"
    tun = _meta(path)["config"]["tuning"]
    assert (tun["root_low"], tun["root_high"]) == (0.001, 0.999)
    df = pq.read_table(path).to_pandas()
    assert ((df[["r1", "r2"]] > 0.001) & (df[["r1", "r2"]] < 0.999)).all().all()
    assert (df[["r1", "r2"]] < 0.88).any().any()  # it did leave the paper's box


def test_a_complex_pair_writes_rho_and_phi(tmp_path):
    res = tune(tmp_path, "--method", "sobol", "--budget", "8", "--complex-pair", p="2")
    assert res.exit_code == 0, res.output
    df = pq.read_table(tmp_path / "tune_li_lsq_p2_sobol_pair.parquet").to_pandas()
    assert {"r1", "rho", "phi", "k", "K1", "K2"} <= set(df.columns)
    assert ((df["phi"] > 0) & (df["phi"] < np.pi)).all()
    np.testing.assert_allclose(df["k"], df["r1"] * df["rho"] ** 2, rtol=1e-14)


@pytest.mark.parametrize(
    "extra,p,flag",
    [
        (["--method", "grid"], "1", "--method"),
        (["--budget", "20", "--n", "10"], "1", "--n"),  # search has --budget only
        (["--budget", "0"], "1", "--budget"),
        (["--complex-pair"], "0", "--p"),
        (["--complex-pair", "--controller", "vfo"], "0", "--complex-pair"),
        (["--roots", "wide"], "1", "--roots"),
        (["--method", "cmaes", "--resume"], "1", "--resume"),  # a search does not resume
        (["--method", "cmaes", "--backend", "dask"], "1", "--backend"),
        (["--method", "cmaes", "--scenario-set", "nominal"], "1", "--scenario-set"),
    ],
)
def test_bad_search_options_are_one_line_exit_2_and_no_file(tmp_path, extra, p, flag):
    out = tmp_path / "o"
    out.mkdir()
    res = tune(out, *extra, p=p)
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error:") and flag in err, err
    assert "Traceback" not in res.output
    assert list(out.iterdir()) == []


def test_a_search_does_not_replace_its_tables_without_overwrite(tmp_path):
    assert tune(tmp_path, "--method", "sobol", "--budget", "4").exit_code == 0
    before = (tmp_path / "tune_li_lsq_p1_sobol.parquet").read_bytes()
    res = tune(tmp_path, "--method", "sobol", "--budget", "5")
    assert res.exit_code == 2 and "--overwrite" in res.stderr
    assert (tmp_path / "tune_li_lsq_p1_sobol.parquet").read_bytes() == before
    res = tune(tmp_path, "--method", "sobol", "--budget", "5", "--overwrite")
    assert res.exit_code == 0, res.output
    assert len(pq.read_table(tmp_path / "tune_li_lsq_p1_sobol.parquet")) == 5


def test_a_search_on_a_scenario_set_writes_three_tables(tmp_path):
    res = runner.invoke(app, ["robust", "--p", "1", "--method", "cmaes", "--n", "8",
                              "--scenario-set", "nominal", "--n-scenarios", "2",
                              "--objective", "mean", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    stem = tmp_path / "tune_nominal_li_p1_cmaes"
    cand = pq.read_table(f"{stem}_candidates.parquet").to_pandas()
    hist = pq.read_table(f"{stem}_history.parquet").to_pandas()
    assert len(pq.read_table(f"{stem}_matrix.parquet")) == 16
    np.testing.assert_array_equal(hist["cost"], cand["objective"])
    np.testing.assert_array_equal(hist["n_sims"], 2 * np.arange(1, 9))


def test_simulate_and_validate_read_a_pair_table_as_its_own_controller(tmp_path):
    # the pair's draws are (r1, rho, phi): read as roots they would give other gains
    assert (
        tune(tmp_path, "--method", "sobol", "--budget", "6", "--complex-pair", p="2").exit_code == 0
    )
    path = tmp_path / "tune_li_lsq_p2_sobol_pair.parquet"
    df = pq.read_table(path).to_pandas()
    b = int(df["cost"].idxmin())
    res = runner.invoke(app, ["simulate", "--gains", str(path), "--set", "simulation.n_steps=60",
                              "--config", str(TABLE1), "--out", str(tmp_path / "run.parquet")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"k={df['k'][b]:.6g}" in res.output and f"{df['cost'][b]:.6g}" in res.output
    res = runner.invoke(app, ["validate", "--gains", str(path), "--scenario-set", "nominal",
                              "--n-scenarios", "2", "--out", str(tmp_path / "v")])  # fmt: skip
    assert res.exit_code == 0, res.output
    summary = json.loads((tmp_path / "v" / "validate_tune_li_lsq_p2_sobol_pair.json").read_text())
    np.testing.assert_allclose(summary["gains"]["K2"], df["K2"][b], rtol=1e-15)


def test_searches_and_scenario_sets_draw_a_bar_that_counts_candidates(tmp_path, monkeypatch):
    import contextlib
    import importlib

    real, counts = importlib.import_module("linterp.cli._progress").progress_bar, {}

    @contextlib.contextmanager
    def shown(show, description, total, unit="sims"):  # the real bar, counts recorded
        seen = counts.setdefault((description, total, unit, show), [])
        with real(show, description, total, unit) as update:
            yield None if update is None else (lambda k: (seen.append(k), update(k)))

    tune_cli = importlib.import_module("linterp.cli.tune")  # the module, not the command
    monkeypatch.setattr(tune_cli, "progress_bar", shown)  # every command's bars
    monkeypatch.setattr(tune_cli, "shows", lambda quiet: not quiet)  # as on a terminal
    res = tune(tmp_path / "a", "--method", "cmaes", "--budget", "24")  # SMALL has --quiet
    assert res.exit_code == 0 and counts == {("p=1 cmaes", 24, "sims", False): []}
    args = ["search", "--p", "1", "--set", "simulation.n_steps=60", "--config", str(TABLE1)]
    res = runner.invoke(app, [*args, "--method", "cmaes", "--budget", "24", "--out",
                              str(tmp_path / "b")])  # fmt: skip
    assert res.exit_code == 0, res.output
    single = counts[("p=1 cmaes", 24, "sims", True)]
    assert single[-1] == 24 and single == sorted(set(single)) and len(single) > 1, single
    res = runner.invoke(app, ["robust", "--p", "1", "--n", "7", "--chunk-size", "2",
                              "--scenario-set", "nominal", "--n-scenarios", "2",
                              "--out", str(tmp_path / "c")])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert counts[("p=1 random", 7, "candidates", True)] == [2, 4, 6, 7]  # chunk by chunk
