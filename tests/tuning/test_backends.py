"""Backends: loky, threads, sequential and a Dask LocalCluster give the same bits.

The Dask tests start one LocalCluster (two single-thread worker processes on 127.0.0.1,
loopback only) for the whole module: a cluster takes seconds to start.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import ROOT, SHORT, TABLE1, small_config
from typer.testing import CliRunner

import linterp
import linterp._version
from linterp.cli import app
from linterp.errors import LinterpError
from linterp.tuning import backends, resolve_run, run_chunk, tune
from linterp.tuning.backends import ChunkFailed, check_backend, map_chunks

runner = CliRunner()
FAST = [f"--set={s}" for s in SHORT]
N = 24

try:
    import distributed
except ImportError:  # the loky / threads tests still run
    distributed = None
needs_dask = pytest.mark.skipif(
    distributed is None,
    reason="the Dask backend needs the optional extra: pip install 'linterp[dask]'",
)


@pytest.fixture(scope="module")
def cluster():
    if distributed is None:
        pytest.skip("the Dask backend needs the optional extra: pip install 'linterp[dask]'")
    with backends.start_local_cluster(n_workers=2) as c:
        assert c.scheduler_address.startswith("tcp://127.0.0.1:")
        yield c.scheduler_address


@pytest.fixture(scope="module")
def cfg():
    return small_config()


@pytest.fixture(scope="module")
def local(cfg):
    return tune(cfg, 2, n=N, seed=3, jobs=2, backend="loky", chunk_size=7)


def _same_bits(a, b):
    assert np.array_equal(a.draws, b.draws)
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = a.columns[name], b.columns[name]
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name


# ---- bit-for-bit equality ----------------------------------------------------------------
def test_dask_cluster_gives_the_local_bits(cfg, local, cluster):
    res = tune(cfg, 2, n=N, seed=3, backend="dask", scheduler=cluster, chunk_size=4)
    _same_bits(res, local)
    assert res.backend == "dask" and res.chunk_size == 4


@pytest.mark.parametrize(("backend", "jobs", "chunk"), [("threads", 2, 5), ("sequential", 1, N)])
def test_threads_and_sequential_give_the_local_bits(cfg, local, backend, jobs, chunk):
    _same_bits(tune(cfg, 2, n=N, seed=3, jobs=jobs, backend=backend, chunk_size=chunk), local)


def test_cli_dask_run_writes_the_same_table_as_loky(tmp_path, cluster):
    common = ["tune", "--p", "1", "--n", "20", "--quiet", *FAST]
    a = runner.invoke(app, [*common, "--out", str(tmp_path / "loky")])
    b = runner.invoke(
        app,
        [*common, "--out", str(tmp_path / "dask"), "--backend", "dask", "--scheduler", cluster,
         "--chunk-size", "3"],
    )  # fmt: skip
    assert a.exit_code == 0 and b.exit_code == 0, (a.output, b.output)
    assert "(dask, chunks of 3)" in b.stdout
    ta = pq.read_table(tmp_path / "loky" / "tune_li_lsq_p1.parquet")
    tb = pq.read_table(tmp_path / "dask" / "tune_li_lsq_p1.parquet")
    assert ta.replace_schema_metadata(None).equals(tb.replace_schema_metadata(None))
    assert not (tmp_path / "dask" / "tune_li_lsq_p1").exists()  # checkpoint removed once written


@pytest.mark.parametrize("backend", ["loky", "threads", "dask"])
def test_robust_evaluation_gives_the_same_bits_on_every_backend(backend, request):
    """Robust tuning's blocks go through map_chunks: its backends, Dask included, and
    the chunking change no bit of the cost matrix."""
    import dataclasses as dc

    from linterp.scenario.config import load_config
    from linterp.scenario.sets import load_scenario_set
    from linterp.tuning import draw
    from linterp.tuning.robust import evaluate

    cfg = load_config(TABLE1, [])
    sset = load_scenario_set("robust-v1")
    sset = dc.replace(sset, n_steps=int(round(3.0 / sset.Ts)))
    draws = draw(resolve_run(cfg, 1, n=5, seed=4))
    kw = dict(n_scenarios=3, seed=1)
    one = evaluate(sset, "li", 1, draws, cfg, backend="sequential", **kw)
    scheduler = request.getfixturevalue("cluster") if backend == "dask" else None
    many = evaluate(sset, "li", 1, draws, cfg, backend=backend, jobs=2, chunk_size=2,
                    scheduler=scheduler, **kw)  # fmt: skip
    assert list(one.columns) == list(many.columns)
    for name, col in one.columns.items():
        col, other = np.asarray(col), np.asarray(many.columns[name])
        assert col.dtype == other.dtype and col.tobytes() == other.tobytes(), name


# ---- failures --------------------------------------------------------------------------
@pytest.mark.parametrize("backend", ["loky", "threads", "dask"])
def test_a_raising_chunk_is_named_with_its_reason(cfg, request, backend):
    spec = resolve_run(cfg, 0, n=3, jobs=1)
    bad = dataclasses.replace(spec, v_law="bogus")  # past resolve_run's check, as a worker sees it
    chunks = [
        (i, f"sims {3 * i}..{3 * i + 2}", (s, np.full((3, 1), 0.9)))
        for i, s in enumerate([spec, bad, spec])
    ]
    scheduler = request.getfixturevalue("cluster") if backend == "dask" else None
    with pytest.raises(ChunkFailed) as err:
        list(map_chunks(run_chunk, chunks, backend=backend, jobs=2, scheduler=scheduler))
    msg = str(err.value)
    assert msg.startswith("chunk 1 (sims 3..5) failed: LinterpError: ") and "v_law" in msg


def test_chunk_failed_survives_pickling():
    e = pickle.loads(pickle.dumps(ChunkFailed("chunk 2 (sims 4..5) failed: OSError: gone")))
    assert isinstance(e, ChunkFailed) and str(e) == "chunk 2 (sims 4..5) failed: OSError: gone"


def test_a_relative_trajectory_path_works_on_the_cluster(tmp_path, cluster, monkeypatch):
    # The classic cluster mistake was a relative trajectory path that exists where the run
    # is started but not where the workers run. The scenario is now resolved once, in the
    # parent, and shipped to the workers with the run spec: the run succeeds and equals a
    # local one bit for bit.
    t = (np.arange(81) * 0.1).tolist()
    (tmp_path / "traj.csv").write_text("t,x,y\n" + "".join(f"{a!r},{0.2 * a!r},0.0\n" for a in t))
    text = TABLE1.read_text()
    head, rest = text.split("\n[trajectory]", 1)
    rest = rest[rest.index("\n[plant]") :]
    (tmp_path / "csv.toml").write_text(
        head + '\n[trajectory]\nkind = "csv"\npath = "traj.csv"\n' + rest
    )
    monkeypatch.chdir(tmp_path)
    common = ["tune", "--p", "0", "--n", "6", "--chunk-size", "2", "--quiet", "--config",
              "csv.toml", *FAST]  # fmt: skip
    res = runner.invoke(
        app, [*common, "--out", "dask", "--backend", "dask", "--scheduler", cluster]
    )
    assert res.exit_code == 0, res.output
    assert runner.invoke(app, [*common, "--out", "local", "--backend", "sequential"]).exit_code == 0
    a, b = (pq.read_table(tmp_path / d / "tune_li_lsq_p0.parquet") for d in ("dask", "local"))
    assert a.column("cost").to_numpy().tobytes() == b.column("cost").to_numpy().tobytes()


def test_workers_with_another_linterp_are_refused(cfg, cluster, monkeypatch):
    monkeypatch.setattr(linterp._version, "__version__", "0.0.0-elsewhere")
    with pytest.raises(LinterpError, match=r"worker tcp://127\.0\.0\.1:\d+ has linterp 0\.1\.0"):
        tune(cfg, 0, n=4, backend="dask", scheduler=cluster)


@pytest.mark.parametrize(
    ("backend", "scheduler", "fragment"),
    [
        ("dask", None, "scheduler must be given as tcp://HOST:PORT with backend 'dask'"),
        ("dask", "127.0.0.1:8786", "scheduler must be tcp://HOST:PORT"),
        ("dask", "tcp://127.0.0.1:99999", "PORT in [1, 65535]"),
        ("loky", "tcp://127.0.0.1:8786", "scheduler is only used with backend 'dask'"),
        ("mpi", None, "backend must be one of loky, threads, sequential, dask"),
    ],
)
def test_bad_backend_options(backend, scheduler, fragment):
    with pytest.raises(LinterpError) as err:
        check_backend(backend, 2, scheduler)
    assert fragment in str(err.value)
    args = ["tune", "--p", "0", "--n", "4", "--backend", backend]
    res = runner.invoke(app, args + (["--scheduler", scheduler] if scheduler else []))
    assert res.exit_code == 2 and res.stderr.startswith("error: "), res.output
    assert res.stderr.count("\n") == 1
    # the library names its parameter; the command line names the option
    assert res.stderr.startswith(("error: --scheduler ", "error: --backend ")), res.stderr


@needs_dask
def test_unreachable_scheduler_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setattr(backends, "CONNECT_TIMEOUT_S", 1)
    res = runner.invoke(
        app,
        ["tune", "--p", "0", "--n", "4", "--quiet", "--out", str(tmp_path), *FAST,
         "--backend", "dask", "--scheduler", "tcp://127.0.0.1:9"],
    )  # fmt: skip
    assert res.exit_code == 2, res.output
    assert "cannot reach the Dask scheduler" in res.stderr and res.stderr.count("\n") == 1
    assert not list(tmp_path.glob("*.parquet"))


# ---- cluster-demo ----------------------------------------------------------------------
@needs_dask
def test_cluster_demo_serves_two_workers_on_loopback_and_stops_on_ctrl_c():
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "linterp", "cluster-demo"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 60)
        assert ready, "cluster-demo printed nothing within 60 s"
        banner = [proc.stdout.readline() for _ in range(4)]  # printed at once, with a flush
        first = banner[0]
        assert first.startswith("Dask scheduler at tcp://127.0.0.1:"), first
        address = first.split()[3]
        with distributed.Client(address, timeout="10s") as client:
            client.wait_for_workers(2, timeout=30)
            workers = client.nthreads()
            assert len(workers) == 2 and all(w.startswith("tcp://127.0.0.1:") for w in workers)
            assert set(workers.values()) == {1}
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0
        assert f"--backend dask --scheduler {address}" in banner[2]
        assert "Ctrl-C stops the cluster" in banner[3] and "cluster stopped" in out
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@needs_dask
def test_demo_options_are_checked():
    with pytest.raises(LinterpError, match="n_workers"):
        backends.start_local_cluster(0)
    with pytest.raises(LinterpError, match="port"):
        backends.start_local_cluster(2, port=70000)


def test_ctrl_c_on_a_dask_run_then_resume_on_loky(tmp_path, cluster):
    # Interrupt a cluster run; finish it locally: the backend may change across a resume.
    args = ["tune", "--p", "1", "--n", "60", "--chunk-size", "3", "--quiet", *FAST]
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "linterp", *args, "--out", str(tmp_path / "a"),
         "--backend", "dask", "--scheduler", cluster],
        cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    ckdir = tmp_path / "a" / "tune_li_lsq_p1"
    try:
        t0 = time.monotonic()
        while len(list(ckdir.glob("part-*.parquet"))) < 2:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() - t0 < 60, "no chunk within 60 s"
            time.sleep(0.01)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    # Dask's client may log a line of its own (a closed comm, a rescheduled key) while the
    # cluster is torn down; linterp's own message is the one starting "interrupted: "
    ours = [line for line in err.splitlines() if line.startswith("interrupted: ")]
    assert proc.returncode == 130 and len(ours) == 1, err
    assert "--backend dask" in ours[0] and ours[0].rstrip().endswith("--resume"), err
    kept = len(list(ckdir.glob("part-*.parquet")))
    res = runner.invoke(app, [*args, "--out", str(tmp_path / "a"), "--resume"])  # loky
    assert res.exit_code == 0, res.output
    assert f"{kept} of 20 chunks verified and kept" in res.stderr
    ref = runner.invoke(app, [*args, "--out", str(tmp_path / "b"), "--backend", "sequential"])
    assert ref.exit_code == 0, ref.output
    ta = pq.read_table(tmp_path / "a" / "tune_li_lsq_p1.parquet").replace_schema_metadata(None)
    tb = pq.read_table(tmp_path / "b" / "tune_li_lsq_p1.parquet").replace_schema_metadata(None)
    assert ta.equals(tb)


_TRACKER_SCRIPT = """
import sys
if sys.argv[1] == "linterp":
    from linterp.tuning.backends import map_chunks
    print(sorted(map_chunks(abs, [(0, "a", (-1,)), (1, "b", (-2,))], backend="loky", jobs=2)))
else:
    from joblib.externals.loky import get_reusable_executor
    print(list(get_reusable_executor(max_workers=2).map(abs, [-1, -2])))
from joblib.externals.loky.backend import resource_tracker
resource_tracker.register("/loky-test-already-gone", "semlock")  # a lost UNREGISTER
"""


@pytest.mark.parametrize("via", ["linterp", "plain-loky"])
def test_loky_resource_tracker_notices_stay_off_stderr(via):
    # A Ctrl-C during loky's teardown can lose one UNREGISTER message; the tracker then
    # warns at exit about a semaphore that no longer exists. Reproduced here on purpose:
    # plain loky prints the two warnings, a run through map_chunks prints nothing.
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    r = subprocess.run(
        [sys.executable, "-c", _TRACKER_SCRIPT, via],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    if via == "linterp":
        assert r.stdout.strip() == "[(0, 1), (1, 2)]"
        assert r.stderr == ""
    else:  # the control: without the filter the notice reaches the user's terminal
        assert "leaked semlock" in r.stderr and "FileNotFoundError" in r.stderr
