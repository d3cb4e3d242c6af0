"""Robust tuning and held-out validation from the command line, end to end; the report section."""

from __future__ import annotations

import json
from importlib.metadata import version

import numpy as np
import pytest
from helpers import ROOT, small_config
from typer.testing import CliRunner

from linterp.cli import app
from linterp.errors import LinterpError
from linterp.io.results import read_tune, write_tune
from linterp.scenario.sets import SETS_DIR
from linterp.tuning import tune

runner = CliRunner()


def _tiny_set(tmp_path):
    text = (SETS_DIR / "robust-v1.toml").read_text().replace("duration = 40.0", "duration = 3.0")
    f = tmp_path / "tiny.toml"
    f.write_text(text.replace('name = "robust-v1"', 'name = "tiny"'))
    return f


def test_cli_robust_and_validate(tmp_path):
    sset = _tiny_set(tmp_path)
    args = ["robust", "--p", "1", "--n", "6", "--n-scenarios", "3", "--scenario-set", str(sset),
            "--cost", "whole", "--objective", "mean", "--out", str(tmp_path), "--jobs", "1"]  # fmt: skip
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    cand = tmp_path / "tune_tiny_li_p1_candidates.parquet"
    df, meta = read_tune(cand)
    mat, _ = read_tune(tmp_path / "tune_tiny_li_p1_matrix.parquet")
    assert len(df) == 6 and len(mat) == 18 and meta["objective"] == "mean"
    means = mat.groupby("sim")["cost_whole"].mean().to_numpy()
    np.testing.assert_allclose(df["objective"], np.where(df["feasible"], means, np.inf))
    res = runner.invoke(app, ["validate", "--gains", str(cand), "--scenario-set", str(sset),
                              "--n-scenarios", "5", "--cost", "whole", "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "validate_tune_tiny_li_p1_candidates.json").read_text())
    assert s["n_scenarios"] == 5 and s["stream"] == 1 and s["row"].startswith("best by mean")
    # the libraries that computed them: numpy (the runs), scipy (the Clopper-Pearson bound)
    assert set(meta["versions"]) == {"numpy"} and meta["versions"]["numpy"] == np.__version__
    assert s["versions"] == {"numpy": np.__version__, "scipy": version("scipy")}


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--objective", "cvar:2"], "--objective must be"),
        (["--cost", "ise"], "--cost must be one of"),
        (["--antiwindup", "magic"], "--antiwindup must be one of"),
        (["--controller", "vfo", "--antiwindup", "clamp:0.5"], "li controller only"),
    ],
)
def test_cli_bad_robust_options(tmp_path, extra, fragment):
    res = runner.invoke(app, ["robust", "--p", "0", "--n", "2", "--scenario-set", "offset",
                              "--out", str(tmp_path), *extra])  # fmt: skip
    assert res.exit_code == 2 and fragment in res.stderr, res.output


def test_cli_refuses_a_set_naming_an_experiment(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        (SETS_DIR / "offset.toml").read_text().replace('name = "offset"', 'name = "circles"')
    )
    res = runner.invoke(app, ["robust", "--p", "0", "--n", "2", "--scenario-set", str(f),
                              "--out", str(tmp_path)])  # fmt: skip
    assert res.exit_code == 2 and "held out" in res.stderr, res.output


def test_report_section_reads_the_numbers_from_the_files(tmp_path):
    from linterp.report.robust import robust_section, tuning_rows

    sset = _tiny_set(tmp_path)
    out = tmp_path / "robust"
    for extra in ([], ["--controller", "vfo"]):
        res = runner.invoke(app, ["robust", "--p", "0", "--n", "4", "--n-scenarios", "2", "--scenario-set",
                                  str(sset), "--cost", "whole", "--out", str(out), *extra])  # fmt: skip
        assert res.exit_code == 0, res.output
    for name, f in (("table1_vfo", "tune_tiny_vfo_p0"), ("robust_vfo", "tune_tiny_vfo_p0")):
        res = runner.invoke(app, ["validate", "--gains", str(out / f"{f}_candidates.parquet"),
                                  "--scenario-set", str(sset), "--n-scenarios", "3", "--label", name,
                                  "--cost", "whole", "--out", str(out)])  # fmt: skip
        assert res.exit_code == 0, res.output
    text = robust_section(out, tmp_path)
    s = json.loads((out / "validate_robust_vfo.json").read_text())
    assert text.startswith("## Robust tuning")
    assert f"| {s['diverged']} |" in text and f"{s['exceedances']}/3" in text
    df, _ = read_tune(out / "tune_tiny_li_p0_candidates.parquet")
    best = df["mean"].min()
    assert f"{best:.4g}" in text and len(tuning_rows(out)) == 2
    assert (tmp_path / "robust_validation.png").stat().st_size > 10_000
    assert robust_section(tmp_path / "absent") == ""
    # `linterp report` adds the section from RESULTS/robust; --no-robust (make table1) not
    write_tune(tune(small_config(), 0, n=4, seed=0, jobs=1), tmp_path)
    for flag, present in (("--robust", True), ("--no-robust", False)):
        rep = tmp_path / f"rep{flag}"
        res = runner.invoke(app, ["report", "--results", str(tmp_path), "--out", str(rep),
                                  "--no-paper-law", flag])  # fmt: skip
        assert res.exit_code == 0, res.output
        assert ("## Robust tuning" in (rep / "report.md").read_text()) is present
        assert (rep / "robust_validation.png").exists() is present


def test_experiment_gains_option(tmp_path):
    import shutil

    from linterp.experiments.gains import gains_directory

    res = tmp_path / "res"
    (res / "robust").mkdir(parents=True)
    assert gains_directory("table1", res) == res
    with pytest.raises(LinterpError, match="^gains robust: no "):
        gains_directory("robust", res)
    sset = _tiny_set(tmp_path)
    r = runner.invoke(app, ["robust", "--p", "1", "--n", "4", "--n-scenarios", "2", "--scenario-set",
                            str(sset), "--cost", "whole", "--out", str(res / "robust")])  # fmt: skip
    assert r.exit_code == 0, r.output
    shutil.move(res / "robust" / "tune_tiny_li_p1_candidates.parquet",
                res / "robust" / "tune_robust_li_p1_candidates.parquet")  # fmt: skip
    d = gains_directory("robust", res)
    df, meta = read_tune(d / "tune_li_lsq_p1.parquet")
    cand, _ = read_tune(res / "robust" / "tune_robust_li_p1_candidates.parquet")
    b = int(np.argmin(cand["cvar:0.9"]))
    assert len(df) == 1 and df["k"][0] == cand["k"][b] and df["cost"][0] == cand["cvar:0.9"][b]
    with pytest.raises(LinterpError, match="^gains must be"):
        gains_directory("nowhere", res)
    r = runner.invoke(app, ["experiment", "square", "--gains", str(tmp_path / "nowhere"),
                            "--config", str(ROOT / "configs/experiments.toml"),
                            "--out", str(tmp_path / "exp")])  # fmt: skip
    assert r.exit_code == 2 and "--gains must be table1, robust or" in r.stderr, r.output
    assert not (tmp_path / "exp").exists()
    r = runner.invoke(app, ["robust", "--p", "1", "--n", "2", "--scenario-set", "offset", "--resume",
                            "--out", str(tmp_path)])  # fmt: skip
    assert r.exit_code == 2 and "No such option: --resume" in r.stderr  # robust has no resume


def test_gains_robust_takes_the_packaged_robust_first_then_robust_v1(tmp_path):
    # make robust tunes on robust-v1 (tune_robust-v1_*); --gains robust finds those when
    # no table of the packaged robust set is there, and prefers robust's when both are
    from linterp.experiments.gains import gains_directory, robust_gains_set

    base = tmp_path / "robust"
    base.mkdir()
    assert robust_gains_set(tmp_path) == "robust"  # none: the message names robust
    sset = _tiny_set(tmp_path)
    r = runner.invoke(app, ["robust", "--p", "1", "--n", "4", "--n-scenarios", "2", "--scenario-set",
                            str(sset), "--cost", "whole", "--out", str(base)])  # fmt: skip
    assert r.exit_code == 0, r.output
    tiny = base / "tune_tiny_li_p1_candidates.parquet"
    v1 = base / "tune_robust-v1_li_p1_candidates.parquet"
    v1.write_bytes(tiny.read_bytes())
    assert robust_gains_set(tmp_path) == "robust-v1"
    assert (gains_directory("robust", tmp_path, "robust-v1") / "tune_li_lsq_p1.parquet").is_file()
    (base / "tune_robust_li_p1_candidates.parquet").write_bytes(tiny.read_bytes())
    assert robust_gains_set(tmp_path) == "robust"


@pytest.mark.parametrize(
    ("command", "extra", "fragment"),
    [
        (
            "robust",
            ["--antiwindup", "backcalc:2"],
            "--antiwindup 'backcalc:2': k_aw must be in (0, 1]",
        ),
        ("robust", ["--antiwindup", "clamp:-1"], "--antiwindup 'clamp:-1': clamp must be"),
        ("robust", ["--reach-distance", "-1"], "--reach-distance must be > 0 m"),
        ("robust", ["--scenario-set", "nope"], "--scenario-set must be one of nominal, offset"),
        ("validate", ["--gains", "missing.parquet"], "does not exist"),
        ("validate", ["--scenario-set", "nope"], "--scenario-set must be one of nominal, offset"),
        ("validate", ["--sim", "5000"], "--sim 5000 is not a row of"),
        ("validate", ["--confidence", "0.3"], "--confidence must be in (0.5, 1)"),
        ("validate", ["--sim", "1", "--best"], "give either --sim N or --best, not both"),
    ],
)
def test_cli_bad_input_is_one_line_and_creates_nothing(tmp_path, command, extra, fragment):
    out = tmp_path / "out"
    if command == "robust":
        args = ["robust", "--p", "1", "--n", "2", "--scenario-set", "offset"]
    else:
        args = [
            "validate",
            "--gains",
            str(write_tune(tune(small_config(), 1, n=6, seed=0, jobs=1), tmp_path / "gains")),
            "--scenario-set",
            "offset",
        ]
    res = runner.invoke(app, [*args, *extra, "--out", str(out)])
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], res.stderr
    assert not out.exists()


def test_the_summary_counts_the_memory_of_running_loky_workers(tmp_path):
    # loky keeps its workers alive after the run, so rusage alone reported "workers 0 MB";
    # a fresh process, so that no earlier child of the test run is counted
    import os
    import subprocess
    import sys

    sset = _tiny_set(tmp_path)
    args = ["robust", "--p", "1", "--n", "8", "--chunk-size", "2", "--n-scenarios", "2",
            "--scenario-set", str(sset), "--out", str(tmp_path), "--jobs", "2", "--quiet"]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    res = subprocess.run([sys.executable, "-m", "linterp", *args], capture_output=True,
                         text=True, env=env, timeout=300)  # fmt: skip
    assert res.returncode == 0, res.stderr
    _, meta = read_tune(tmp_path / "tune_tiny_li_p1_candidates.parquet")
    workers = meta["peak_memory_mb"]["children"]
    assert workers > 20, meta["peak_memory_mb"]  # a worker imports numpy and linterp
    assert f"(workers {workers:.0f} MB)" in res.stdout


def test_a_failing_chunk_of_robust_tuning_is_the_one_line_of_tune(tmp_path, capsys):
    """Robust tuning dispatches its blocks through map_chunks, as tune does: a block that
    raises (sims 8.. of this family) stops the run with tune's one line, exit code 1, no
    traceback and no table."""
    import dataclasses

    import typer
    from custom_family import FAILS_LATE
    from helpers import SHORT, TABLE1

    from linterp.api import robust_tune
    from linterp.api.tuning import _run_one
    from linterp.cli.tune import run_guard
    from linterp.scenario.config import load_config
    from linterp.tuning.runs import plan_run_files
    from linterp.tuning.spec import resolve_run

    # robust tuning searches the family's box even for the paper's random draws
    fails_late = dataclasses.replace(FAILS_LATE, ranges={"k_draw": (0.0, 16.0)})
    lines = {}
    cfg = load_config(TABLE1, SHORT)
    spec = resolve_run(cfg, 0, n=16, jobs=1, chunk_size=4, controller=FAILS_LATE)
    files = plan_run_files(spec, tmp_path / "tune", resume=False)
    for name, run in {
        "tune": lambda: _run_one(files, tmp_path / "tune", None, None),
        "robust": lambda: robust_tune(p=0, scenario_set=str(_tiny_set(tmp_path)), n=16,
                                      n_scenarios=2, controller=fails_late, jobs=1,
                                      chunk_size=4, backend="sequential", config=TABLE1,
                                      sets=SHORT, out=tmp_path / "robust"),
    }.items():  # fmt: skip
        with pytest.raises(typer.Exit) as exit_:
            with run_guard():  # what both commands do around their runs
                run()
        err = capsys.readouterr().err
        assert exit_.value.exit_code == 1, name
        assert "Traceback" not in err and err.count("\n") == 1, err
        lines[name] = err
    head = "error: chunk 2 (sims 8..11) failed: LinterpError: this family fails for sims >= 8; no table written"
    assert lines["tune"].startswith(head + ", 2 finished chunks kept in "), lines["tune"]
    assert lines["robust"] == head + "\n"
    assert not list((tmp_path / "robust").glob("*.parquet"))
