"""The command line: exit codes and one-line messages for bad input, and real runs."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, SHORT, TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.io.results import read_tune

runner = CliRunner()
FAST = [f"--set={s}" for s in SHORT]


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def assert_error(res, *fragments):
    assert res.exit_code == 2, (res.exit_code, res.output)
    err = res.stderr.strip()
    assert err.startswith("error: ") and "\n" not in err, err
    assert "Traceback" not in res.output
    for f in fragments:
        assert f in err, err
    assert res.stdout == ""


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--p", "-1"], ["--p must be integers in [0, 20]", "-1"]),
        (["--p", "two"], ["--p must be integers"]),
        (["--p", "1", "--n", "0"], ["--n must be an integer >= 1; got 0"]),
        (["--p", "1", "--jobs", "0"], ["--jobs must be an integer >= 1; got 0"]),
        (["--p", "1", "--set", "tuning.root_low=1.5"], ["'tuning.root_low'", "(0, 1)"]),
        (["--p", "1", "--set", "tuning.root_high=0"], ["'tuning.root_high'", "(0, 1)"]),
        (
            ["--p", "1", "--set", "tuning.root_low=0.95", "--set", "tuning.root_high=0.9"],
            ["0 < a < b < 1", "a=0.95, b=0.9"],
        ),
        (["--p", "1", "--v-law", "fast"], ["--v-law must be one of"]),
        (["--p", "1", "--backend", "mpi"], ["--backend must be one of"]),
        (["--p", "1", "--set", "plant.wheels=4"], ["unknown config key 'plant.wheels'"]),
    ],
)
def test_tune_bad_input(tmp_path, args, fragments):
    out = tmp_path / "out"
    res = run("tune", *args, "--config", TABLE1, "--out", out)
    assert_error(res, *fragments)
    assert not out.exists()  # nothing created


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        # Typer/Click's own parse errors, worded like the commands' own checks
        (["tune", "--p", "1", "--n", "abc"], ["--n must be an integer >= 1; got 'abc'"]),
        (["tune", "--p", "1", "--jobs", "1.5"], ["--jobs must be an integer >= 1; got 1.5"]),
        (["tune", "--p", "1", "--seed", "x"], ["--seed must be an integer >= 0; got 'x'"]),
        (["tune", "--p", "1", "--chunk-size", "x"], ["--chunk-size must be an integer >= 1"]),
        (
            ["simulate", "--p", "a", "--roots", "0.9"],
            ["--p must be an integer in [0, 20]; got 'a'"],
        ),
        (["tune", "--p", "1", "--bogus"], ["No such option: --bogus", "'linterp tune --help'"]),
        (["tune"], ["missing option --p", "a list 0,1,2, or 'all'"]),
        (["simulate", "--p", "1"], ["simulate needs --p and --roots, or --gains FILE"]),
        (["report", "--results"], ["'--results' requires an argument"]),
        (["tune", "--p", "1", "--v-law", "fast"], ["--v-law must be one of paper, arc, lsq"]),
        (["frobnicate"], ["No such command 'frobnicate'"]),
    ],
)
def test_parse_errors_are_one_line(tmp_path, args, fragments):
    res = runner.invoke(app, args, prog_name="linterp")
    assert_error(res, *fragments)
    assert "╭" not in res.output and "Usage:" not in res.output  # no rich usage box


def test_parse_error_one_line_from_python_m():
    # the real entry point (console script and `python -m linterp` both call app())
    proc = subprocess.run([sys.executable, "-m", "linterp", "tune", "--p", "1", "--n", "abc"],
                          capture_output=True, text=True, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT / "src")})  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr == "error: --n must be an integer >= 1; got 'abc'\n"
    assert proc.stdout == ""


def test_no_arguments_shows_help():
    res = runner.invoke(app, [], prog_name="linterp")
    assert res.exit_code == 2 and "tune" in res.output and "error:" not in res.output


def test_bad_config_files(tmp_path):
    out = tmp_path / "out"
    assert_error(run("tune", "--p", "1", "--config", tmp_path / "no.toml", "--out", out),
                 "config file", "does not exist")  # fmt: skip
    bad = tmp_path / "bad.toml"
    bad.write_text("[tuning]\nn = = 3\n")
    assert_error(run("tune", "--p", "1", "--config", bad, "--out", out), "is not valid TOML")
    typo = tmp_path / "typo.toml"
    typo.write_text(TABLE1.read_text().replace("root_high", "root_hgh"))
    assert_error(run("tune", "--p", "1", "--config", typo, "--out", out),
                 "unknown config key 'tuning.root_hgh'")  # fmt: skip
    assert not out.exists()


def test_unwritable_out_and_existing_files_untouched(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    assert_error(run("tune", "--p", "1", "--config", TABLE1, "--out", afile),
                 "--out", "not a directory")  # fmt: skip
    assert_error(run("tune", "--p", "1", "--config", TABLE1, "--out", afile / "sub"),
                 "--out", "not a writable directory")  # fmt: skip
    assert afile.read_text() == "keep"
    # an existing result is never overwritten by a rejected run
    out = tmp_path / "out"
    out.mkdir()
    (out / "tune_li_lsq_p1.parquet").write_bytes(b"old")
    assert_error(run("tune", "--p", "1", "--n", "0", "--config", TABLE1, "--out", out), "--n")
    assert (out / "tune_li_lsq_p1.parquet").read_bytes() == b"old"
    assert sorted(f.name for f in out.iterdir()) == ["tune_li_lsq_p1.parquet"]


def test_tune_runs_and_summarises(tmp_path):
    out = tmp_path / "out"
    res = run("tune", "--p", "0,2", "--n", 12, "--jobs", 1, "--seed", 3, "--config", TABLE1,
              "--out", out, *FAST)  # fmt: skip
    assert res.exit_code == 0, res.output
    df, meta = read_tune(out / "tune_li_lsq_p2.parquet")
    b = int(np.argmin(df["cost"]))
    assert f"best    C^Φ = {df['cost'][b]:.6g}  (sim {b}; k={df['k'][b]:.6g}" in res.stdout
    assert f"median  C^Φ = {np.median(df['cost']):.6g}" in res.stdout
    assert "diverged    0/12" in res.stdout and "simulations/s" in res.stdout
    assert (out / "tune_li_lsq_p0.parquet").exists()
    assert meta["config"]["simulation"]["n_steps"] == 80 and meta["seed"] == 3
    # quiet when not a terminal: no progress bar characters on stderr
    assert res.stderr == ""


def test_tune_same_output_for_jobs_1_and_2(tmp_path):
    costs = []
    for jobs in (1, 2):
        out = tmp_path / f"j{jobs}"
        res = run("tune", "--p", "1", "--n", 16, "--jobs", jobs, "--config", TABLE1, "--out",
                  out, *FAST)  # fmt: skip
        assert res.exit_code == 0, res.output
        costs.append(read_tune(out / "tune_li_lsq_p1.parquet")[0]["cost"].to_numpy().tobytes())
    assert costs[0] == costs[1]


def test_tune_bar_moves_inside_a_chunk_and_the_table_is_the_same(tmp_path, monkeypatch):
    import contextlib
    import importlib

    tune_cli = importlib.import_module("linterp.cli.tune")  # the module, not the command

    counts, bar = [], tune_cli.progress_bar

    @contextlib.contextmanager
    def shown(show, description, total, unit="sims"):  # as on a terminal, counts recorded
        with bar(True, description, total, unit) as update:
            yield lambda k: (counts.append(k), update(k))

    args = ["--p", "2", "--n", 600, "--chunk-size", 600, "--jobs", 1, "--config", TABLE1, *FAST]
    assert run("tune", *args, "--out", tmp_path / "q", "--quiet").exit_code == 0
    assert counts == []
    monkeypatch.setattr(tune_cli, "progress_bar", shown)
    monkeypatch.setattr("linterp.tuning.progress.REPORT_INTERVAL", 0.0)  # numpy engine
    res = run("tune", *args, "--out", tmp_path / "bar")
    assert res.exit_code == 0, res.output
    assert counts[-1] == 600 and counts == sorted(set(counts)), counts
    assert len([k for k in counts if k < 600]) >= 3, counts  # one chunk, several counts
    name = "tune_li_lsq_p2.parquet"
    assert (tmp_path / "bar" / name).read_bytes() == (tmp_path / "q" / name).read_bytes()


def test_simulate(tmp_path):
    out, plot = tmp_path / "run.parquet", tmp_path / "run.png"
    res = run("simulate", "--p", 1, "--roots", "0.9,0.92", "--config", TABLE1, "--out", out,
              "--plot", plot, *FAST)  # fmt: skip
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(out)
    assert list(df.columns[:8]) == ["t", "x", "y", "theta", "x_ref", "y_ref", "V", "W"]
    assert len(df) == 81
    assert (
        f"C^Φ = {0.5 * ((df.x - df.x_ref) ** 2 + (df.y - df.y_ref) ** 2).sum():.6g}" in res.stdout
    )
    assert plot.read_bytes()[:4] == b"\x89PNG" and plot.stat().st_size > 10_000


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--p", "1", "--roots", "0.9"], "--roots needs p+1 = 2 values"),
        (["--p", "1", "--roots", "0.9,1.0"], "--roots must lie in the open interval (0, 1)"),
        (["--p", "0", "--roots", "abc"], "--roots must be numbers"),
        (["--p", "-1", "--roots", "0.9"], "--p must be an integer in [0, 20]; got -1"),
    ],
)
def test_simulate_bad_input(tmp_path, args, fragment):
    out = tmp_path / "run.parquet"
    assert_error(run("simulate", *args, "--config", TABLE1, "--out", out), fragment)
    assert not out.exists()


def test_simulate_unwritable_outputs(tmp_path):
    assert_error(run("simulate", "--p", 0, "--roots", "0.9", "--config", TABLE1,
                     "--out", tmp_path / "nodir" / "r.parquet"), "--out", "does not exist")  # fmt: skip
    assert_error(run("simulate", "--p", 0, "--roots", "0.9", "--config", TABLE1,
                     "--plot", tmp_path / "r.jpg"), "--plot must end in .png")  # fmt: skip
    assert list(tmp_path.iterdir()) == []


def test_report_command(tmp_path):
    res_dir = tmp_path / "res"
    assert_error(run("report", "--results", res_dir, "--out", tmp_path / "rep"), "no tune_li_lsq_p")
    assert run("tune", "--p", "0,1", "--n", 6, "--jobs", 1, "--config", TABLE1, "--out",
               res_dir, *FAST).exit_code == 0  # fmt: skip
    res = run("report", "--results", res_dir, "--out", tmp_path / "rep", "--no-paper-law")
    assert res.exit_code == 0, res.output
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "## Table 1" in text and (tmp_path / "rep" / "fig2.png").stat().st_size > 0
    assert not (res_dir / "tune_li_paper_p0.parquet").exists()


def test_help_lists_commands_and_imports_no_heavy_modules():
    res = run("--help")
    assert res.exit_code == 0
    for cmd in ("tune", "report", "simulate"):
        assert cmd in res.stdout
    code = (
        "import sys; from linterp.cli import app; "
        "heavy = [m for m in ('pandas', 'pyarrow', 'matplotlib', 'joblib') if m in sys.modules]; "
        "print(','.join(heavy))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env={"PYTHONPATH": str(ROOT / "src")}, check=True)  # fmt: skip
    assert proc.stdout.strip() == ""
    proc = subprocess.run([sys.executable, "-m", "linterp", "--help"], capture_output=True,
                          text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT / "src")})  # fmt: skip
    assert proc.returncode == 0 and "simulate" in proc.stdout


def test_every_command_takes_the_experiments_config(tmp_path):
    """Regression: `simulate` and `tune` refused configs/experiments.toml ("unknown config
    key 'experiments.results'") while `experiment` accepted it: the schema depended on
    which modules had been imported. It is now one schema for every command."""
    config = ROOT / "configs" / "experiments.toml"
    sim = run("simulate", "--p", "0", "--roots", "0.9", "--config", config, "--set", SHORT[0])
    assert sim.exit_code == 0, sim.output
    res = run("tune", "--p", "0", "--n", 4, "--jobs", 1, "--config", config, "--set", SHORT[0],
              "--out", tmp_path, "--quiet")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert (tmp_path / "tune_li_lsq_p0.parquet").is_file()


def test_existing_result_needs_overwrite(tmp_path):
    """A re-run with another n never silently replaces a table (issue: n = 20 over 200)."""
    out = tmp_path / "out"
    args = ["tune", "--p", "1", "--jobs", 1, "--config", TABLE1, "--out", out, *FAST]
    assert run(*args, "--n", 8).exit_code == 0
    before = (out / "tune_li_lsq_p1.parquet").read_bytes()
    assert_error(run(*args, "--n", 4), "tune_li_lsq_p1.parquet' exists", "n = 8", "--overwrite")
    assert (out / "tune_li_lsq_p1.parquet").read_bytes() == before
    res = run(*args, "--n", 4, "--overwrite")
    assert res.exit_code == 0, res.output
    assert len(read_tune(out / "tune_li_lsq_p1.parquet")[0]) == 4
    # a resume finding this very run finished keeps it, without --overwrite
    res = run(*args, "--n", 4, "--resume")
    assert res.exit_code == 0 and "already complete" in res.stderr


def test_baselines_take_no_p_or_v_law(tmp_path):
    base = ["tune", "--controller", "vfo", "--n", 4, "--config", TABLE1, "--out", tmp_path, *FAST]
    assert_error(run(*base, "--p", "1"), "--p must be 0 for controller vfo")
    assert_error(run(*base, "--p", "0", "--v-law", "paper"), "--v-law applies to the li")
    res = run(*base, "--p", "0", "--jobs", 1)
    assert res.exit_code == 0, res.output
    assert "v_law=none" in res.stdout
    df, meta = read_tune(tmp_path / "tune_vfo_p0.parquet")
    assert meta["v_law"] == "none" and (df["controller"] == "vfo").all()


def test_version_and_plain_help():
    import linterp

    res = run("--version")
    assert res.exit_code == 0 and res.stdout.strip() == f"linterp {linterp.__version__}"
    tune_help = run("tune", "--help").stdout
    assert "<bool>" not in tune_help  # flags are flags
    for choices in ("paper", "kanayama", "dask"):
        assert choices in tune_help  # --v-law, --controller, --backend list their choices
    exp_help = " ".join(run("experiment", "--help").stdout.split())
    assert "[config: experiments.results]" in exp_help  # not swallowed as markup
    assert "mujoco" in exp_help  # --plant lists every plant of the library's table
    top = " ".join(run("--help").stdout.split())
    assert "Monte Carlo tuning (paper Sec. 4.1)" in top


def test_configs_lists_the_packaged_scenarios_and_the_reference():
    res = run("configs")
    assert res.exit_code == 0
    assert "configs/table1.toml" in res.stdout and "table1" in res.stdout
    assert "configs/mujoco.toml" in res.stdout
    assert "| `tuning.n` |" in res.stdout


def test_configs_lists_the_scenario_sets_and_how_to_use_them():
    from linterp.scenario.sets import load_scenario_set, packaged_sets

    out = run("configs", "--no-reference").stdout
    names = packaged_sets()
    assert {"nominal", "offset", "robust"} <= set(names)
    section = out[out.index("scenario sets") :]
    for name in names:  # each set on its own line, with its one-line description
        line = f"  {name:<10} {load_scenario_set(name).description}"
        assert line in section.splitlines(), section
    assert "linterp robust --p 2 --scenario-set NAME" in section
    assert "--scenario-set" in run("robust", "--help").stdout  # the option it names exists
    assert "| `tuning.n` |" not in out  # --no-reference leaves the reference out


def test_simulate_from_a_tuning_table_and_plot_a_saved_run(tmp_path):
    out = tmp_path / "res"
    base = ["--n", 6, "--jobs", 1, "--config", TABLE1, "--out", out, *FAST]
    assert run("tune", "--p", "1", *base).exit_code == 0
    assert run("tune", "--controller", "vfo", "--p", "0", *base).exit_code == 0
    df, _ = read_tune(out / "tune_li_lsq_p1.parquet")
    best = int(df["sim"][np.argmin(df["cost"])])
    res = run("simulate", "--gains", out / "tune_li_lsq_p1.parquet", "--config", TABLE1, *FAST,
              "--out", tmp_path / "run.parquet", "--plot", tmp_path / "run.pdf")  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"sim {best}" in res.stdout and f"C^Φ = {df['cost'][best]:.6g}" in res.stdout
    assert (tmp_path / "run.pdf").read_bytes()[:4] == b"%PDF"
    res = run("simulate", "--gains", out / "tune_vfo_p0.parquet", "--sim", 2, "--controller",
              "vfo", "--config", TABLE1, *FAST)  # fmt: skip
    vfo, _ = read_tune(out / "tune_vfo_p0.parquet")
    assert res.exit_code == 0 and f"C^Φ = {vfo['cost'][2]:.6g}" in res.stdout, res.output
    # --best names the default (the minimum-cost run); with --sim it is refused, in one line
    res = run(
        "simulate", "--gains", out / "tune_li_lsq_p1.parquet", "--best", "--config", TABLE1, *FAST
    )
    assert res.exit_code == 0 and f"sim {best}" in res.stdout, res.output
    other = (best + 1) % len(df)
    res = run(
        "simulate",
        "--gains",
        out / "tune_li_lsq_p1.parquet",
        "--sim",
        other,
        "--config",
        TABLE1,
        *FAST,
    )
    assert res.exit_code == 0 and f"sim {other}" in res.stdout, res.output
    both = [
        "--gains",
        out / "tune_li_lsq_p1.parquet",
        "--sim",
        1,
        "--best",
        "--out",
        tmp_path / "x.csv",
    ]
    assert_error(
        run("simulate", *both, "--config", TABLE1), "give either --sim N or --best, not both"
    )
    assert not (tmp_path / "x.csv").exists()
    assert_error(
        run("simulate", "--p", 1, "--roots", "0.9,0.9", "--best"), "--best needs --gains FILE"
    )
    assert_error(run("simulate", "--controller", "vfo", "--config", TABLE1), "needs --gains")
    assert_error(run("simulate", "--gains", out / "tune_vfo_p0.parquet", "--controller", "li",
                     "--config", TABLE1), "differs from the gains file")  # fmt: skip
    res = run("plot", tmp_path / "run.parquet", "--out", tmp_path / "again.svg")
    assert res.exit_code == 0 and (tmp_path / "again.svg").read_bytes().startswith(b"<?xml")
    res = run("plot", out / "tune_li_lsq_p1.parquet", "--out", tmp_path / "costs.png")
    assert res.exit_code == 0 and (tmp_path / "costs.png").stat().st_size > 10_000
    assert_error(run("plot", tmp_path / "nope.parquet"), "does not exist")


def test_compare_reports_mann_whitney_and_effect_size(tmp_path):
    from scipy.stats import mannwhitneyu

    out = tmp_path / "res"
    base = ["--p", "1", "--n", 12, "--jobs", 1, "--config", TABLE1, "--out", out, *FAST]
    assert run("tune", *base).exit_code == 0
    assert run("tune", *base, "--v-law", "arc").exit_code == 0
    a, b = out / "tune_li_lsq_p1.parquet", out / "tune_li_arc_p1.parquet"
    res = run("compare", a, b, "--plot", tmp_path / "cmp.png")
    assert res.exit_code == 0, res.output
    ca, cb = (read_tune(f)[0]["cost"].to_numpy() for f in (a, b))
    ref = mannwhitneyu(cb, ca, alternative="two-sided")
    assert f"U={ref.statistic:.6g}" in res.stdout and f"p={ref.pvalue:.3g}" in res.stdout
    a12 = ((ca[:, None] < cb[None, :]).sum() + 0.5 * (ca[:, None] == cb[None, :]).sum()) / 144
    assert f"A12={a12:.3f}" in res.stdout
    assert (tmp_path / "cmp.png").stat().st_size > 5_000
    assert_error(run("compare", a), "at least two")
