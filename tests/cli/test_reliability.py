"""Reliability promises of the command line: file modes, links, locks, pipes, full disks.

Each test states one promise of docs/reliability.md and tries to break it.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import ROOT, TABLE1, alive
from typer.testing import CliRunner

from linterp._files import atomic_path, locked_dir
from linterp.cli import app

runner = CliRunner()
SMALL = ["--set", "simulation.n_steps=20", "--config", str(TABLE1), "--quiet"]


def tune_args(out, *extra, p="1", n="4"):
    return ["tune", "--p", p, "--n", n, *SMALL, "--out", str(out), *extra]


def cli(*argv, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    return subprocess.run(
        [sys.executable, "-m", "linterp", *map(str, argv)],
        capture_output=True,
        text=True,
        env=env,
        **kw,
    )


# ---- small ones --------------------------------------------------------------------


def test_outputs_get_0666_less_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        res = runner.invoke(app, tune_args(tmp_path / "o"))
        assert res.exit_code == 0, res.output
        table = tmp_path / "o" / "tune_li_lsq_p1.parquet"
        assert oct(table.stat().st_mode & 0o777) == oct(0o644)
        os.umask(0o027)
        with atomic_path(tmp_path / "x.txt") as tmp:
            tmp.write_text("x")
        assert oct((tmp_path / "x.txt").stat().st_mode & 0o777) == oct(0o640)
    finally:
        os.umask(old)


def test_an_output_that_is_a_symlink_stays_a_link(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    with atomic_path(link) as tmp:
        tmp.write_text("new")
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text() == "new"


def test_resume_names_chunk_size_only_when_it_differs(tmp_path):
    from linterp.io.checkpoints import Checkpoint
    from linterp.scenario.config import load_config
    from linterp.tuning.spec import resolve_run

    # an unfinished run of n = 4 in chunks of 2 (its manifest, no part yet)
    spec = resolve_run(load_config(TABLE1, ["simulation.n_steps=20"]), 1, n=4, chunk_size=2)
    out = tmp_path / "o"
    Checkpoint.open(out / "tune_li_lsq_p1", spec.identity(), spec.plan, resume=False)
    res = runner.invoke(app, tune_args(out, "--resume", "--chunk-size", "3"))
    assert res.exit_code == 2
    assert "chunk_size (checkpoint 2, now 3) differs" in res.stderr
    res = runner.invoke(app, tune_args(out, "--resume", "--n", "5", "--chunk-size", "2"))
    assert res.exit_code == 2 and "n (checkpoint 4, now 5) differs" in res.stderr
    assert "chunk_size (" not in res.stderr  # the same size is not named


def test_jobs_are_capped_at_the_cores_and_the_run_says_so(tmp_path):
    from linterp.tuning.backends import cores_available

    res = runner.invoke(app, tune_args(tmp_path / "o", "--jobs", "1000"))
    assert res.exit_code == 0, res.output
    note = f"note: --jobs 1000 capped at {cores_available()}, the cores available"
    assert res.stderr.count(note) == 1
    meta = pq.read_schema(tmp_path / "o" / "tune_li_lsq_p1.parquet").metadata[b"linterp"]
    assert f'"jobs": {cores_available()}'.encode() in meta


# ---- the lock ----------------------------------------------------------------------


def test_a_second_run_on_a_locked_output_is_refused(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    with locked_dir(out):  # as a running `tune` holds it
        res = runner.invoke(app, tune_args(out, "--resume"))
    assert res.exit_code == 2, res.output
    err = res.stderr.strip()
    assert len(err.splitlines()) == 1 and "in use by another 'linterp tune'" in err
    assert "--out" in err
    assert list(out.iterdir()) == []  # nothing written, no lock file
    res = runner.invoke(app, tune_args(out))  # released: it runs
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "tune_li_lsq_p1.parquet",
        "tune_li_lsq_p1_history.parquet",
    ]


def test_the_lock_is_held_across_processes(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    with locked_dir(out):
        r = cli(*tune_args(out))
    assert r.returncode == 2 and "in use by" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


# ---- stdout that refuses output ----------------------------------------------------


def test_stdout_on_dev_full_is_one_line_and_the_table_is_whole(tmp_path):
    out = tmp_path / "o"
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            [sys.executable, "-m", "linterp", *tune_args(out)],
            stdout=full,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, PYTHONPATH=str(ROOT / "src")),
        )
    assert r.returncode == 1, r.stderr
    assert r.stderr.strip() == "error: cannot write to stdout: No space left on device"
    assert pq.read_table(out / "tune_li_lsq_p1.parquet").num_rows == 4


def test_a_closed_pipe_gives_no_traceback(tmp_path):
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "linterp", *tune_args(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    proc.stdout.close()  # the reader went away before the summary (`… | head -0`)
    err = proc.stderr.read().decode()
    proc.wait()
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert proc.returncode in (1, 141)
    assert pq.read_table(out / "tune_li_lsq_p1.parquet").num_rows == 4


def test_head_dash_1_reads_the_first_line(tmp_path):
    out = tmp_path / "o"
    cmd = " ".join([sys.executable, "-m", "linterp", *map(str, tune_args(out))])
    r = subprocess.run(
        f"{cmd} | head -1",
        shell=True,
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT / "src")),
    )
    assert r.stdout.startswith("tune li p=1"), r.stdout
    assert "Traceback" not in r.stderr, r.stderr


def _fill(fs, keep_free: int) -> None:
    """Fill the file system ``fs`` but for ``keep_free`` bytes."""
    reserve = fs / "reserve"
    reserve.write_bytes(b"\0" * keep_free)
    with open(fs / "filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError:
            pass
    reserve.unlink()


@pytest.mark.parametrize(("where", "free"), [("start", 0), ("parts", 20_000)])
def test_disk_full_is_one_line_with_the_resume_command(tmp_path, where, free):
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mnt)])
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root and a kernel that allows it)")
    try:
        out = mnt / "o"
        out.mkdir()
        _fill(mnt, free)
        args = tune_args(out, "--chunk-size", "1", n="8")
        r = cli(*args)
        assert r.returncode == 2, (r.returncode, r.stderr)  # as every refused write
        err = [line for line in r.stderr.splitlines() if line.startswith("error:")]
        assert "Traceback" not in r.stderr and len(err) == 1, r.stderr
        assert "No space left on device" in err[0] and "resume with: linterp tune" in err[0]
        assert err[0].endswith("--resume")
        ck = out / "tune_li_lsq_p1"
        kept = len(list(ck.glob("part-*.parquet"))) if ck.exists() else 0
        if where == "start":  # failed before any part: no empty checkpoint left behind
            assert not ck.exists(), list(ck.iterdir())
        else:
            assert 0 < kept < 8, kept
            assert f"{kept} of 8 chunks kept" in err[0]
        (mnt / "filler").unlink()
        r = cli(*args, "--resume")
        assert r.returncode == 0, r.stderr
        assert pq.read_table(out / "tune_li_lsq_p1.parquet").num_rows == 8
        assert not ck.exists()
        whole = cli(*tune_args(tmp_path / "whole", "--chunk-size", "1", n="8"))
        assert whole.returncode == 0
        a = pq.read_table(out / "tune_li_lsq_p1.parquet").drop(["sim"])
        b = pq.read_table(tmp_path / "whole" / "tune_li_lsq_p1.parquet").drop(["sim"])
        assert a.equals(b)  # nothing lost, nothing different
    finally:
        if subprocess.run(["umount", str(mnt)]).returncode != 0:
            subprocess.run(["umount", "-l", str(mnt)])  # busy: detach it anyway


_FULL_FROM_THE_START = {
    "tune": ["tune", "--p", "1", "--n", "8"],
    "search-sobol": ["search", "--p", "1", "--method", "sobol", "--budget", "8"],
    "search-cmaes": ["search", "--p", "0,1", "--method", "cmaes", "--budget", "8"],
    "robust": [
        "robust",
        "--p",
        "1",
        "--scenario-set",
        "approach",
        "--n",
        "4",
        "--n-scenarios",
        "4",
    ],
}


@pytest.fixture
def full_disk(tmp_path):
    """A 256 KiB tmpfs filled to the last byte (skipped where it cannot be mounted)."""
    mnt = tmp_path / "full"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)]).returncode:
        pytest.skip("cannot mount a small tmpfs here (needs root and a kernel that allows it)")
    try:
        _fill(mnt, 0)
        yield mnt
    finally:
        if subprocess.run(["umount", str(mnt)]).returncode != 0:
            subprocess.run(["umount", "-l", str(mnt)])


@pytest.mark.parametrize("command", sorted(_FULL_FROM_THE_START))
def test_a_disk_full_from_the_start_leaves_no_out_and_exits_2(full_disk, command):
    """A full disk is a refused write like any other: one line, exit 2, and the --out the
    command created is removed again (it had been left behind empty)."""
    out = full_disk / "o"
    r = cli(*_FULL_FROM_THE_START[command], *SMALL, "--out", out)
    err = [line for line in r.stderr.splitlines() if line.startswith("error:")]
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and len(err) == 1, r.stderr
    assert "No space left on device" in err[0], err[0]
    assert sorted(p.name for p in full_disk.iterdir()) == ["filler"]


# ---- a scheduler address where no Dask scheduler listens -------------------------


@pytest.fixture
def silent_listener():
    """A TCP server on 127.0.0.1 that accepts and never says a word."""
    import socket

    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    yield f"tcp://127.0.0.1:{s.getsockname()[1]}"
    s.close()


@pytest.fixture
def http_server():
    """An HTTP server on 127.0.0.1 (it answers, but not as Dask does)."""
    import http.server
    import threading

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    yield f"tcp://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()


@pytest.mark.parametrize("server", ["silent_listener", "http_server"])
def test_a_non_dask_server_fails_within_the_timeout_and_leaves_nothing(tmp_path, request, server):
    pytest.importorskip("distributed")
    address = request.getfixturevalue(server)
    out = tmp_path / "o"
    args = tune_args(out, "--backend", "dask", "--scheduler", address)
    r = cli(*args, "--connect-timeout", "1", timeout=120)  # hung for minutes before
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: --scheduler "), err
    assert address in err and "Traceback" not in err
    # no manifest (the next plain run is not blocked), and no --out left behind empty
    assert not out.exists()
    r = cli(*tune_args(out))
    assert r.returncode == 0, r.stderr


def test_the_connect_timeout_is_checked():
    res = runner.invoke(app, tune_args("unused", "--connect-timeout", "0"))
    assert res.exit_code == 2 and "--connect-timeout" in res.stderr


# ---- signals -------------------------------------------------------------------------

LONG_RUN = ["--set", "simulation.n_steps=200", "--config", str(TABLE1), "--quiet"]


def _long_tune(out, *extra):
    return [
        "tune",
        "--p",
        "1",
        "--n",
        "6000",
        "--chunk-size",
        "100",
        *LONG_RUN,
        "--out",
        str(out),
        *extra,
    ]


def _children(pid: int) -> set[int]:
    kids = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(OSError):
            kids |= {int(k) for k in (task / "children").read_text().split()}
    return kids


def _start(args, kernel="0", **kw):
    # LINTERP_NATIVE=0: the numpy engine in loky worker processes; "1": the compiled
    # loop, in this one process, where it covers the run
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), LINTERP_NATIVE=kernel)
    return subprocess.Popen(
        [sys.executable, "-m", "linterp", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        **kw,
    )


def _wait_for(predicate, limit_s: float = 120.0):
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def _parts(out) -> int:
    return len(list((out / "tune_li_lsq_p1").glob("part-*.parquet")))


def test_a_killed_run_leaves_no_orphaned_workers(tmp_path):
    out = tmp_path / "o"
    proc = _start(_long_tune(out, "--jobs", "2"))
    try:
        assert _wait_for(lambda: _parts(out) >= 1), proc.stderr.read() if proc.poll() else ""
        workers = _children(proc.pid)
        assert workers, "no worker processes found"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert _wait_for(lambda: not any(alive(w) for w in workers), 30), [
            w for w in workers if alive(w)
        ]
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.parametrize("kernel", ["0", "1"])
def test_ctrl_c_to_the_process_group_is_one_line_and_resumes_identically(
    tmp_path, kernel, monkeypatch
):
    # the resumed and the uninterrupted runs use the same engine as the interrupted one
    monkeypatch.setenv("LINTERP_NATIVE", kernel)
    out = tmp_path / "o"
    proc = _start(_long_tune(out, "--jobs", "2"), kernel=kernel, start_new_session=True)
    assert _wait_for(lambda: _parts(out) >= 2)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "resume with: linterp tune" in lines[0], err
    kept = _parts(out)
    assert 0 < kept < 60
    r = cli(*_long_tune(out, "--jobs", "2", "--resume"))
    assert r.returncode == 0, r.stderr
    assert f"{kept} of 60 chunks verified and kept" in r.stderr
    whole = cli(*_long_tune(tmp_path / "whole", "--jobs", "2"))
    assert whole.returncode == 0, whole.stderr
    a = pq.read_table(out / "tune_li_lsq_p1.parquet")
    b = pq.read_table(tmp_path / "whole" / "tune_li_lsq_p1.parquet")
    assert a.num_rows == b.num_rows == 6000
    assert a.drop(["sim"]).equals(b.drop(["sim"])) and a.column("sim").equals(b.column("sim"))


def test_an_interrupt_inside_compiled_code_is_an_interrupt():
    from linterp.tuning.backends import _call_chunk

    def kernel():
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("<kernel> returned a result with an exception set") from exc

    with pytest.raises(KeyboardInterrupt):
        _call_chunk(kernel, 0, "sims 0..9", ())
