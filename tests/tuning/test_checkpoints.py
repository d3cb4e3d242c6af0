"""Checkpoints: chunk plan, manifest identity, part verification, kill / Ctrl-C / resume."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import ROOT, SHORT, TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.errors import LinterpError
from linterp.io.checkpoints import Checkpoint, config_hash
from linterp.scenario.config import load_config
from linterp.tuning.plan import ChunkPlan, default_chunk_size

runner = CliRunner()

CONFIG = {
    "Ts": 0.1,
    "plant": {"kind": "pioneer", "parameters": "p3dx-laser"},
    "roots": [0.88, 0.99],
}


# ---- chunk plan ---------------------------------------------------------------------
@pytest.mark.parametrize("n,size", [(1, 1), (10, 3), (10, 10), (10, 20), (1000, 250), (1001, 250)])
def test_plan_covers_every_sim_once_in_order(n, size):
    plan = ChunkPlan(n, size)
    sims = np.concatenate([np.arange(lo, hi) for lo, hi in plan])
    assert np.array_equal(sims, np.arange(n))
    assert plan.n_chunks == len(list(plan))
    assert all(0 < hi - lo <= size for lo, hi in plan)
    assert ChunkPlan.from_json(plan.to_json()) == plan


def test_plan_rejects_bad_sizes():
    with pytest.raises(LinterpError, match="chunk_size"):
        ChunkPlan(10, 0)
    with pytest.raises(LinterpError, match="n must"):
        ChunkPlan(0, 5)


def test_default_chunk_size_gives_every_worker_work_and_stays_bounded():
    assert default_chunk_size(1000, 2) == 500  # one chunk per worker
    assert default_chunk_size(1000, 1) == 1000
    assert default_chunk_size(3, 2) == 2
    assert default_chunk_size(10**6, 2) == 2500


def test_config_hash_ignores_key_order_but_not_values():
    a = {"x": 1, "y": {"a": 1.0, "b": "s"}}
    b = {"y": {"b": "s", "a": 1.0}, "x": 1}
    assert config_hash(a) == config_hash(b)
    assert config_hash(a) != config_hash({**a, "x": 2})


# ---- manifest and parts ---------------------------------------------------------------
PLAN = ChunkPlan(10, 4)


def _open(tmp_path, resume=False, plan=PLAN, chunk_size_explicit=False, **over):
    identity = dict(config=CONFIG, seed=0, p=1, n=10, v_law="lsq", controller="li") | over
    return Checkpoint.open(
        tmp_path / "tune_li_lsq_p1",
        identity,
        plan,
        resume=resume,
        chunk_size_explicit=chunk_size_explicit,
    )


def _rows(lo, hi, roots):
    import pyarrow as pa

    sim = np.arange(lo, hi)
    return pa.table(
        {"sim": sim, "r1": roots[lo:hi, 0], "r2": roots[lo:hi, 1], "cost": 0.5 + 0 * sim}
    )


ROOTS = np.random.default_rng(0).uniform(0.88, 0.99, (10, 2))


def test_fresh_start_refuses_an_unfinished_run(tmp_path):
    _open(tmp_path)
    with pytest.raises(LinterpError, match="resume") as err:
        _open(tmp_path)
    assert err.value.param == "resume"


@pytest.mark.parametrize(
    "change,named",
    [
        ({"seed": 1}, "seed (checkpoint 0, now 1)"),
        ({"n": 12, "plan": ChunkPlan(12, 4)}, "n (checkpoint 10, now 12)"),
        ({"v_law": "arc"}, "v_law"),
        ({"config": {**CONFIG, "Ts": 0.05}}, "config (Ts)"),
        (
            {"config": {**CONFIG, "plant": {"kind": "pioneer", "parameters": "p2"}}},
            "config (plant.parameters)",
        ),
    ],
)
def test_resume_of_a_different_run_is_refused_naming_what_differs(tmp_path, change, named):
    _open(tmp_path)
    with pytest.raises(LinterpError) as err:
        _open(tmp_path, resume=True, **change)
    msg = str(err.value)
    assert named in msg and "cannot resume" in msg and "\n" not in msg


def test_resume_keeps_the_stored_plan_unless_a_different_chunk_size_is_explicit(tmp_path):
    _open(tmp_path)
    ck = _open(tmp_path, resume=True, plan=ChunkPlan(10, 5))
    assert ck.plan == ChunkPlan(10, 4)
    with pytest.raises(LinterpError, match="chunk_size"):
        _open(tmp_path, resume=True, plan=ChunkPlan(10, 5), chunk_size_explicit=True)


def test_parts_verify_assemble_and_reject_tampering(tmp_path):
    ck = _open(tmp_path)
    for i in (0, 2):
        lo, hi = ck.plan.bounds(i)
        ck.write_part(i, _rows(lo, hi, ROOTS))
    done, rejected = ck.scan(ROOTS)
    assert done == [0, 2] and rejected == {}
    ck.write_part(1, _rows(4, 8, ROOTS))
    done, _ = ck.scan(ROOTS)
    assert done == [0, 1, 2]
    parts = [ck.read_part(i, skip=[]) for i in done]
    assert np.array_equal(np.concatenate([q["sim"] for q in parts]), np.arange(10))
    assert np.array_equal(np.concatenate([np.c_[q["r1"], q["r2"]] for q in parts]), ROOTS)

    # Roots drawn from another seed, or a part of another chunk, are rejected and deleted.
    other = np.random.default_rng(1).uniform(0.88, 0.99, (10, 2))
    assert ck.verify_part(0, other) == "roots differ from the seed's"
    ck.part_path(1).write_bytes(ck.part_path(2).read_bytes())
    assert ck.verify_part(1, ROOTS) == "chunk bounds differ"
    ck.part_path(2).write_bytes(b"not parquet")
    (ck.directory / ".part-00000.parquet.x.tmp").write_bytes(b"half")
    done, rejected = ck.scan(ROOTS)
    assert done == [0] and set(rejected) == {1, 2}
    assert not ck.part_path(1).exists() and not list(ck.directory.glob(".*.tmp"))


def test_write_part_refuses_a_short_chunk(tmp_path):
    ck = _open(tmp_path)
    with pytest.raises(LinterpError, match="3 rows, expected 4"):
        ck.write_part(0, _rows(0, 3, ROOTS))
    assert not ck.part_path(0).exists()


def test_manifest_records_the_run(tmp_path):
    ck = _open(tmp_path)
    m = json.loads((ck.directory / "manifest.json").read_text())
    assert m["seed"] == 0 and m["p"] == 1 and m["n"] == 10 and m["v_law"] == "lsq"
    assert m["config_hash"] == config_hash(CONFIG)
    assert m["chunk_plan"] == {"n": 10, "chunk_size": 4, "n_chunks": 3}


# ---- as a user meets it: a real `linterp tune` killed, interrupted, resumed -----------
# 40 chunks of 3 sims of a 15 s scenario: the compiled loop runs a chunk in a few ms and
# writing its part takes longer, so a run lasts about a second after start-up — 38 chunks
# left after the second part is long enough to stop it, short enough for the budget.
N, CHUNK = 120, 3
N_CHUNKS = N // CHUNK
STEPS = "--set=simulation.n_steps=150"
TUNE = ["tune", "--p", "1", "--n", str(N), "--chunk-size", str(CHUNK), "--quiet", STEPS]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _start(out: Path, *extra: str) -> subprocess.Popen:
    # own session: the test can clean up the run's whole process group if it fails
    return subprocess.Popen(
        [sys.executable, "-m", "linterp", *TUNE, "--out", str(out), *extra],
        cwd=ROOT,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _parts(directory: Path) -> list[Path]:
    return sorted(directory.glob("part-*.parquet"))


def _wait_for_parts(proc, directory: Path, k: int, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    while len(_parts(directory)) < k:
        if proc.poll() is not None:
            pytest.fail(f"tune exited ({proc.returncode}) before {k} chunks: {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            os.killpg(proc.pid, signal.SIGKILL)
            pytest.fail(f"fewer than {k} chunks after {timeout} s")
        time.sleep(0.01)


def _table(path: Path):
    import pyarrow.parquet as pq

    tab = pq.read_table(path)
    return tab.replace_schema_metadata(None), json.loads(tab.schema.metadata[b"linterp"])


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The same run, uninterrupted, with another backend and another chunking."""
    out = tmp_path_factory.mktemp("reference")
    res = runner.invoke(
        app,
        [
            "tune",
            "--p",
            "1",
            "--n",
            str(N),
            "--backend",
            "sequential",
            "--quiet",
            "--out",
            str(out),
            STEPS,
        ],
    )
    assert res.exit_code == 0, res.output
    return _table(out / "tune_li_lsq_p1.parquet")


def _assert_same_table(path: Path, reference) -> None:
    table, meta = _table(path)
    ref_table, ref_meta = reference
    assert table.num_rows == N
    assert table.equals(ref_table)  # every row, every column, bit for bit
    for key in ("config", "seed", "p", "n", "v_law", "controller"):
        assert meta[key] == ref_meta[key], key


def test_sigkill_then_resume_gives_the_uninterrupted_table(tmp_path, uninterrupted):
    # one process (--jobs 1): the kill hits the process that holds the results
    proc = _start(tmp_path, "--jobs", "1")
    ckdir = tmp_path / "tune_li_lsq_p1"
    _wait_for_parts(proc, ckdir, 3)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)  # no clean-up of any kind
    proc.wait()
    proc.stdout.close()
    proc.stderr.close()
    kept = len(_parts(ckdir))
    assert 3 <= kept < N_CHUNKS
    assert not (tmp_path / "tune_li_lsq_p1.parquet").exists()

    # A fresh run over the unfinished one, or a resume of another run, is refused up front.
    res = runner.invoke(app, [*TUNE, "--out", str(tmp_path)])
    assert res.exit_code == 2 and "unfinished run; pass --resume" in res.stderr
    res = runner.invoke(app, [*TUNE, "--out", str(tmp_path), "--resume", "--seed", "1"])
    assert res.exit_code == 2, res.output
    assert "seed (checkpoint 0, now 1) differs" in res.stderr and res.stderr.count("\n") == 1
    res = runner.invoke(
        app, [*TUNE, "--out", str(tmp_path), "--resume", "--set=simulation.Ts=0.05"]
    )
    assert res.exit_code == 2 and "config (simulation.Ts)" in res.stderr, res.output
    assert len(_parts(ckdir)) == kept  # refusals touch nothing

    res = runner.invoke(app, [*TUNE, "--out", str(tmp_path), "--resume"])
    assert res.exit_code == 0, res.output
    assert f"{kept} of {N_CHUNKS} chunks verified and kept" in res.stderr
    _assert_same_table(tmp_path / "tune_li_lsq_p1.parquet", uninterrupted)
    assert not ckdir.exists()  # the parts are redundant once the table is written


def test_ctrl_c_keeps_finished_chunks_and_says_how_to_resume(tmp_path, uninterrupted):
    proc = _start(tmp_path, "--jobs", "2")  # with loky workers to stop
    ckdir = tmp_path / "tune_li_lsq_p1"
    _wait_for_parts(proc, ckdir, 2)
    proc.send_signal(signal.SIGINT)  # what Ctrl-C sends to the foreground process
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err
    assert err.startswith("interrupted: ") and err.count("\n") == 1, err
    kept = len(_parts(ckdir))
    assert f"{kept} of {N_CHUNKS} chunks kept in {ckdir}" in err
    assert (ckdir / "manifest.json").exists() and not (tmp_path / "tune_li_lsq_p1.parquet").exists()
    assert not list(ckdir.glob(".*.tmp"))  # no half-written part left behind

    # Run exactly the command it printed (in this process: same arguments, faster start).
    command = shlex.split(err.split("resume with: ", 1)[1].strip())
    assert command[0] == "linterp" and command[-1] == "--resume"
    done = runner.invoke(app, command[1:])
    assert done.exit_code == 0, done.output
    assert f"{kept} of {N_CHUNKS} chunks verified and kept" in done.stderr
    _assert_same_table(tmp_path / "tune_li_lsq_p1.parquet", uninterrupted)


def test_a_failing_chunk_fails_the_run_and_writes_no_table(tmp_path, capsys):
    # sims 0..7 (chunks 0 and 1) succeed and are kept; chunk 2 raises on its worker
    import typer
    from custom_family import FAILS_LATE

    from linterp.api.tuning import _run_one
    from linterp.cli.tune import run_guard
    from linterp.tuning.runs import plan_run_files
    from linterp.tuning.spec import resolve_run

    cfg = load_config(TABLE1, SHORT)
    spec = resolve_run(cfg, 0, n=16, jobs=1, chunk_size=4, controller=FAILS_LATE)
    files = plan_run_files(spec, tmp_path, resume=False)
    with pytest.raises(typer.Exit) as exit_:
        with run_guard():  # what `linterp tune` does around each p's run
            _run_one(files, tmp_path, None, None)
    err = capsys.readouterr().err
    assert exit_.value.exit_code == 1
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert re.match(
        r"error: chunk 2 \(sims 8\.\.11\) failed: LinterpError: this family fails for sims >= 8; "
        r"no table written, 2 finished chunks kept in ",
        err,
    ), err
    assert not (tmp_path / "tune_fails-late_p0.parquet").exists()
    assert sorted(p.name for p in files.directory.glob("part-*")) == [
        "part-00000.parquet",
        "part-00001.parquet",
    ]


def test_resume_skips_the_p_already_complete_and_starts_the_missing_one(tmp_path):
    base = ["tune", "--n", "6", "--jobs", "1", "--quiet", "--out", str(tmp_path)]
    base += [f"--set={s}" for s in SHORT]
    assert runner.invoke(app, [*base, "--p", "0"]).exit_code == 0
    before = (tmp_path / "tune_li_lsq_p0.parquet").stat().st_mtime_ns
    res = runner.invoke(app, [*base, "--p", "0,1", "--resume"])
    assert res.exit_code == 0, res.output
    assert "p=0: " in res.stderr and "already complete for this run; kept" in res.stderr
    assert "p=1: no checkpoint in" in res.stderr and "starting from the beginning" in res.stderr
    assert (tmp_path / "tune_li_lsq_p0.parquet").stat().st_mtime_ns == before  # not recomputed
    assert (tmp_path / "tune_li_lsq_p1.parquet").exists()
    # a finished table of another run (here another n) is not "complete": it is refused
    # without --overwrite, and recomputed with it
    res = runner.invoke(app, [*base, "--p", "0", "--n", "5", "--resume"])
    assert res.exit_code == 2 and "pass --overwrite" in res.stderr, res.output
    assert (tmp_path / "tune_li_lsq_p0.parquet").stat().st_mtime_ns == before
    res = runner.invoke(app, [*base, "--p", "0", "--n", "5", "--resume", "--overwrite"])
    assert res.exit_code == 0 and "no checkpoint in" in res.stderr, res.output
    assert (tmp_path / "tune_li_lsq_p0.parquet").stat().st_mtime_ns != before
