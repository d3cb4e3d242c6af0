"""``linterp benchmark``: the paired design, resume after a kill, independence of --jobs
and the chunking, the user's own sets and families, a different spec refused.

Each benchmark here is 2 controllers, a budget of 4, 4 training and 4 validation
scenarios: a few seconds.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT
from typer.testing import CliRunner

from linterp.api.benchmark import benchmark
from linterp.cli import app
from linterp.core.families import FAMILIES
from linterp.report.leaderboard import write_leaderboard
from linterp.scenario.sets import SETS_DIR

runner = CliRunner()
SMALL = dict(controllers="li-p1,vfo", budget=4, n_scenarios=4, n_validation=4, seed=3,
             margin=False, config=ROOT / "configs" / "table1.toml")  # fmt: skip
ARGV = ["benchmark", "--train-set", "robust", "--controllers", "li-p1,vfo", "--budget", "4",
        "--n-scenarios", "4", "--n-validation", "4", "--seed", "3", "--no-margin",
        "--config", str(ROOT / "configs" / "table1.toml"), "--quiet"]  # fmt: skip
DESCRIPTORS = ["kind", "family", "offset", "at_rest", "parameters", "disturbance_bound"]


def _my_set(tmp: Path) -> Path:
    """A user's set file: the packaged approach set under another name."""
    text = (SETS_DIR / "approach.toml").read_text()
    path = tmp / "my.toml"
    path.write_text(text.replace('name = "approach"', 'name = "my-approach"'))
    return path


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One uninterrupted benchmark (sequential), on a packaged set and a user's file."""
    tmp = tmp_path_factory.mktemp("bench")
    tests = f"approach,{_my_set(tmp)}"
    out = tmp / "out"
    facts = benchmark(train_set="robust", test_sets=tests, out=out, jobs=1,
                      backend="sequential", leaderboard=write_leaderboard, **SMALL)  # fmt: skip
    return {"out": out, "tests": tests, "facts": facts, "tmp": tmp}


def test_files_and_columns(run):
    out = run["out"]
    for name in ("matrix.parquet", "tuning.parquet", "benchmark.json", "leaderboard.parquet",
                 "leaderboard.md"):  # fmt: skip
        assert (out / name).is_file(), name
    m = pd.read_parquet(out / "matrix.parquet")
    assert set(m["controller"]) == {"li-p1", "vfo"}
    assert set(m["test_set"]) == {"approach", "my-approach"}
    assert (m["plant"] == "analytic").all()
    assert len(m) == 2 * 2 * 4
    keys = ["test_set", "plant", "controller", "scenario"]
    assert m[keys].equals(m.sort_values(keys)[keys].reset_index(drop=True))
    ok = m["status"] == "ok"
    assert np.isinf(m.loc[~ok, "cost"]).all()
    assert np.allclose(m.loc[ok, "cost"], m.loc[ok, "cost_reach"])
    reached = m["reached_at"] >= 0
    assert np.allclose(m.loc[reached, "time_to_reach"], m.loc[reached, "reached_at"] * 0.1)
    assert m.loc[~reached, "time_to_reach"].isna().all()
    t = pd.read_parquet(out / "tuning.parquet")
    assert list(t["controller"]) == ["li-p1", "vfo"]
    assert (t["n_candidates"] == 4).all() and (t["objective"] == "cvar:0.9").all()


def test_paired_design_same_scenarios(run):
    """Every controller is validated on the same scenarios of each test set."""
    m = pd.read_parquet(run["out"] / "matrix.parquet")
    for _, g in m.groupby(["test_set", "plant"]):
        frames = [d[["scenario", *DESCRIPTORS]].reset_index(drop=True)
                  for _, d in g.groupby("controller")]  # fmt: skip
        assert len(frames) == 2
        pd.testing.assert_frame_equal(frames[0], frames[1])
    # the user's file is the approach set renamed: the same seed draws the same scenarios
    a = m[m["test_set"] == "approach"].reset_index(drop=True)
    b = m[m["test_set"] == "my-approach"].reset_index(drop=True)
    pd.testing.assert_frame_equal(a.drop(columns="test_set"), b.drop(columns="test_set"))


def test_same_tuning_budget_and_seed_for_all(run):
    spec = run["facts"]
    assert spec["budget"] == 4 and spec["seed"] == 3 and spec["method"] == "cmaes"
    t = pd.read_parquet(run["out"] / "tuning.parquet")
    assert t["n_candidates"].nunique() == 1


def test_independent_of_jobs_and_chunking(run, tmp_path):
    out = tmp_path / "threads"
    benchmark(train_set="robust", test_sets=run["tests"], out=out, jobs=2, backend="threads",
              chunk_size=1, leaderboard=write_leaderboard, **SMALL)  # fmt: skip
    a, b = run["out"] / "matrix.parquet", out / "matrix.parquet"
    assert a.read_bytes() == b.read_bytes()
    ta = pd.read_parquet(run["out"] / "tuning.parquet").drop(columns="tune_wall_s")
    tb = pd.read_parquet(out / "tuning.parquet").drop(columns="tune_wall_s")
    pd.testing.assert_frame_equal(ta, tb)


def test_a_dask_cluster_gives_the_same_bytes(run, tmp_path):
    """The tuning runs on a Dask LocalCluster (two worker processes on 127.0.0.1) through
    the command line: the same matrix bytes as the sequential run."""
    pytest.importorskip("distributed", reason="the Dask backend needs the 'dask' extra")
    from linterp.tuning import backends

    out = tmp_path / "dask"
    with backends.start_local_cluster(n_workers=2) as cluster:
        argv = [*ARGV, "--test-set", run["tests"], "--out", str(out), "--backend", "dask",
                "--scheduler", cluster.scheduler_address, "--chunk-size", "2"]  # fmt: skip
        res = runner.invoke(app, argv)
    assert res.exit_code == 0, res.output
    assert (out / "matrix.parquet").read_bytes() == (run["out"] / "matrix.parquet").read_bytes()


def test_dask_without_a_scheduler_is_one_line(tmp_path):
    res = runner.invoke(app, [*ARGV, "--test-set", "approach", "--out", str(tmp_path / "o"),
                              "--backend", "dask"])  # fmt: skip
    err = res.stderr.strip()
    assert res.exit_code == 2 and len(err.splitlines()) == 1 and "scheduler" in err, err
    assert not (tmp_path / "o").exists()


def test_the_window_cost_is_each_test_sets_own_window(tmp_path):
    """With --cost window, the tuning counts the training set's window and each test set
    is judged on its own (approach: from reach; mismatch: late 20-40 s)."""
    from linterp.scenario.sets import load_scenario_set

    out = tmp_path / "w"
    small = {**SMALL, "controllers": "li-p1"}
    facts = benchmark(train_set="robust", test_sets="approach,mismatch", out=out, jobs=1,
                      backend="sequential", cost="window", **small)  # fmt: skip
    for name in ("approach", "mismatch"):
        want = load_scenario_set(name).window
        assert facts["test_windows"][name] == want
        step = out / "steps" / "validate" / f"validate_validate-li-p1-{name}-analytic.json"
        assert json.loads(step.read_text())["window"] == want
    m = pd.read_parquet(out / "matrix.parquet")
    ok = m["status"] == "ok"
    np.testing.assert_array_equal(m.loc[ok, "cost"], m.loc[ok, "cost_window"])
    late = m[(m["test_set"] == "mismatch") & ok]
    assert (late["cost_window"] != late["cost_reach"]).any()  # a late window, not the reach one


def _argv(run, out: Path) -> list[str]:
    return [*ARGV, "--test-set", run["tests"], "--out", str(out), "--jobs", "1",
            "--backend", "sequential"]  # fmt: skip


def test_resume_after_kill_equals_uninterrupted(run, tmp_path):
    """SIGKILL once the first steps are recorded; the re-run gives the same bytes."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "linterp", *_argv(run, out)[:]]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = out / "steps" / "validate-li-p1-approach-analytic.done.json"
    deadline = time.monotonic() + 120
    while not first.is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the run finished before it was killed"
    assert not (out / "matrix.parquet").exists()
    done_before = sorted(p.name for p in (out / "steps").glob("*.done.json"))
    assert 2 <= len(done_before) < 6
    res = runner.invoke(app, _argv(run, out))
    assert res.exit_code == 0, res.output
    for name in ("matrix.parquet",):
        assert (out / name).read_bytes() == (run["out"] / name).read_bytes()
    ta = pd.read_parquet(run["out"] / "tuning.parquet").drop(columns="tune_wall_s")
    tb = pd.read_parquet(out / "tuning.parquet").drop(columns="tune_wall_s")
    pd.testing.assert_frame_equal(ta, tb)


def test_finished_rerun_rewrites_only_the_leaderboard(run, tmp_path):
    out = tmp_path / "again"
    assert runner.invoke(app, _argv(run, out)).exit_code == 0
    stamps = {f: (out / f).stat().st_mtime_ns for f in ("matrix.parquet", "tuning.parquet",
                                                         "benchmark.json", "leaderboard.md")}  # fmt: skip
    time.sleep(0.05)
    res = runner.invoke(app, _argv(run, out))
    assert res.exit_code == 0, res.output
    for f in ("matrix.parquet", "tuning.parquet", "benchmark.json"):
        assert (out / f).stat().st_mtime_ns == stamps[f], f
    assert (out / "leaderboard.md").stat().st_mtime_ns > stamps["leaderboard.md"]


def test_other_spec_refused_unless_overwrite(run, tmp_path):
    out = tmp_path / "spec"
    assert runner.invoke(app, _argv(run, out)).exit_code == 0
    before = sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*"))
    argv = [*_argv(run, out), "--budget", "5"]
    res = runner.invoke(app, argv)
    err = res.stderr.strip()
    assert res.exit_code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith("error: --out") and "another spec" in err and "--overwrite" in err
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*")) == before
    res = runner.invoke(app, [*argv, "--overwrite"])
    assert res.exit_code == 0, res.output
    assert (pd.read_parquet(out / "tuning.parquet")["n_candidates"] == 5).all()


PLUGIN = """
import numpy as np

from linterp.core.controllers import LinearInterpolation
from linterp.core.families import FAMILIES, ControllerFamily


def _columns(p):
    return ["k"]


def _sample(rng, n, p, ranges):
    lo, hi = ranges["k"]
    return rng.uniform(lo, hi, size=(n, 1))


def _build(draws, p, Ts, options):
    # the p = 0 LI law with k drawn directly: a user's own family
    return LinearInterpolation(k=draws[:, 0], K=np.zeros((len(draws), 0)), Ts=Ts,
                               v_law=options["v_law"])


FAMILIES["toy-k"] = ControllerFamily(name="toy-k", description="k ~ U(0.5, 0.9)",
                                     draw_columns=_columns, sample=_sample, build=_build,
                                     ranges={"k": (0.5, 0.9)}, stream=11)
"""


@pytest.fixture
def restore_families():
    saved = dict(FAMILIES)
    yield
    FAMILIES.clear()
    FAMILIES.update(saved)


def test_user_family_through_plugin(tmp_path, restore_families, monkeypatch):
    """--plugin imports a module that registers a family; --controllers then names it."""
    monkeypatch.setattr(sys, "path", list(sys.path))  # the plugin's directory goes on it
    plugin = tmp_path / "toy_plugin.py"
    plugin.write_text(PLUGIN)
    out = tmp_path / "toy"
    argv = [*ARGV[:3], "--test-set", "approach", "--controllers", "toy-k,li-p0",
            *ARGV[5:], "--plugin", str(plugin), "--out", str(out), "--jobs", "1",
            "--backend", "sequential"]  # fmt: skip
    res = runner.invoke(app, argv)
    assert res.exit_code == 0, (res.output, res.exception)
    t = pd.read_parquet(out / "tuning.parquet")
    assert list(t["controller"]) == ["toy-k", "li-p0"]
    assert t.loc[0, "family"] == "toy-k"
    assert 0.5 <= json.loads(t.loc[0, "gains"])["k"] <= 0.9
    m = pd.read_parquet(out / "matrix.parquet")
    assert set(m["controller"]) == {"toy-k", "li-p0"}


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [
        (["--controllers", "li-p0-conditional"], "li-p0 has no integrator"),
        (["--controllers", "li-p1,li-p1"], "given twice"),
        (["--controllers", "nope"], "--controllers"),
        (["--test-set", "approach,approach"], "given twice"),
        (["--test-set", "nosuch"], "--test-set"),
        (["--train-set", "nosuch"], "--train-set"),
        (["--plugin", "no_such_module_xyz"], "--plugin"),
        (["--physics-option", "timestep"], "--physics-option"),
        (["--validation-seed", "-1"], "--validation-seed"),
        (["--budget", "0"], "--budget"),
    ],
)
def test_bad_input_one_line_nothing_created(tmp_path, extra, fragment):
    out = tmp_path / "bad"
    argv = [*ARGV, "--test-set", "approach", "--out", str(out), *extra]
    res = runner.invoke(app, argv)
    err = res.stderr.strip()
    assert res.exit_code == 2, (res.output, res.exception)
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    assert fragment in err, err
    assert not out.exists()


def test_physics_mujoco_validates_on_the_same_scenarios(tmp_path):
    """--physics mujoco: every entry also on the MuJoCo plant, on the same scenarios."""
    pytest.importorskip("mujoco")
    out = tmp_path / "mj"
    argv = [*ARGV[:3], "--test-set", "approach", "--controllers", "li-p1", *ARGV[5:],
            "--n-validation", "2", "--physics", "mujoco", "--physics-option", "nthread=1",
            "--out", str(out), "--jobs", "1", "--backend", "sequential"]  # fmt: skip
    res = runner.invoke(app, argv)
    assert res.exit_code == 0, (res.output, res.exception)
    m = pd.read_parquet(out / "matrix.parquet")
    assert sorted(set(m["plant"])) == ["analytic", "mujoco"]
    a = m[m["plant"] == "analytic"][["scenario", *DESCRIPTORS]].reset_index(drop=True)
    b = m[m["plant"] == "mujoco"][["scenario", *DESCRIPTORS]].reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)
    assert m.loc[m["plant"] == "mujoco", "friction"].notna().all()


def test_margin_of_each_optimum(tmp_path):
    """--margin: the worst objective in the ball is no better than the optimum's own, and
    each draw axis has its distance to the nearest cliff (NaN: none within the steps)."""
    out = tmp_path / "margin"
    small = {**SMALL, "controllers": "li-p1", "margin": True}
    benchmark(train_set="robust", test_sets="approach", out=out, jobs=1, backend="sequential",
              **small)  # fmt: skip
    t = pd.read_parquet(out / "tuning.parquet")
    row = t.iloc[0]
    assert row["margin_worst"] >= row["objective_value"]
    dist = json.loads(row["margin_distance"])
    assert sorted(dist) == ["r1", "r2"]
    assert all(np.isnan(d) or 0 < d <= 0.2 for d in dist.values())
    flagged = row["margin_worst"] > 10 * row["objective_value"]  # the margin module's rule
    assert bool(row["margin_cliff"]) == flagged
