"""The streamed results table of `linterp tune`: the in-memory table's columns and bytes,
in row groups, with flat memory in n, atomic, resumable, and without pandas."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import ROOT, TABLE1, small_config

from linterp.io import tables
from linterp.io.checkpoints import CheckpointRequest
from linterp.io.results import read_tune, tune_table, write_tune
from linterp.tuning import stream
from linterp.tuning.montecarlo import run_tune
from linterp.tuning.scheduler import _InOrder
from linterp.tuning.spec import resolve_run


def _spec(p=1, n=40, chunk_size=6, **over):
    return resolve_run(small_config(), p, n=n, chunk_size=chunk_size, **{"jobs": 1, **over})


@pytest.mark.parametrize("row_group", [7, 12, 1 << 14])
@pytest.mark.parametrize("backend", ["sequential", "threads"])
def test_streamed_table_equals_the_in_memory_one_column_for_column(
    tmp_path, monkeypatch, row_group, backend
):
    monkeypatch.setattr(stream, "ROW_GROUP", row_group)
    if backend == "threads":  # the numpy path on 2 threads: chunks finish out of order
        monkeypatch.setenv("LINTERP_NATIVE", "0")
    spec = _spec(backend=backend, jobs=2 if backend == "threads" else 1)
    res = run_tune(spec)
    ck = CheckpointRequest(tmp_path / "ck")
    path, summary = stream.stream_tune(spec, tmp_path, checkpoint=ck)
    df, meta = read_tune(path, exact_rows=True)
    want = res.to_pandas()
    assert list(df.columns) == list(want.columns)
    for c in want.columns:  # every column, bit for bit
        a, b = df[c].to_numpy(), want[c].to_numpy()
        assert a.dtype == b.dtype or c in ("status", "v_law", "controller", "scenario"), c
        assert a.tolist() == b.tolist(), c
    # the arrow tables, schema and linterp metadata included, are equal too
    assert pq.read_table(path).equals(tune_table(res), check_metadata=True)
    info = pq.ParquetFile(path).metadata
    assert info.num_row_groups == -(-spec.n // row_group)
    # the printed summary is the in-memory one
    full = res.summary()
    for key in ("best", "best_cost", "best_params", "best_draws", "median", "n_diverged"):
        assert getattr(summary, key) == getattr(full, key), key
    assert summary.finite_max == full.finite_max


def test_a_table_of_one_row_group_has_the_bytes_write_tune_gives(tmp_path):
    spec = _spec(p=2, n=25, chunk_size=4)
    a = write_tune(run_tune(spec), tmp_path / "memory")
    b, _ = stream.stream_tune(spec, tmp_path / "streamed")
    assert a.read_bytes() == b.read_bytes()


class _Recorder:
    """A sink that records what the writer would hold: the rows it is given, in order."""

    def __init__(self):
        self.order, self.sizes = [], []

    def add(self, index, part):
        self.order.append(index)
        self.sizes.append(len(part["cost"]))


class _Parts:
    def __init__(self):
        self.reads = []

    def read_part(self, index, skip):
        self.reads.append(index)
        return {"cost": np.zeros(3)}


def test_chunks_reach_the_writer_in_sim_order_and_wait_on_disk_only():
    sink, parts = _Recorder(), _Parts()
    ordered = _InOrder(sink, parts)
    for i in [2, 4, 0, 1, 3, 5]:  # the order workers finish in
        ordered.add(i, {"cost": np.ones(3)})
        assert all(v is None for v in ordered.waiting.values())  # nothing held in memory
    assert sink.order == [0, 1, 2, 3, 4, 5]
    assert parts.reads == [2, 4]  # the early ones were read back from their part files


def test_the_writer_never_holds_more_than_a_row_group_and_a_chunk(tmp_path, monkeypatch):
    monkeypatch.setattr(stream, "ROW_GROUP", 10)
    held = []
    original = stream.TuneTableWriter.add

    def add(self, index, part):
        original(self, index, part)
        held.append(self.rows)

    monkeypatch.setattr(stream.TuneTableWriter, "add", add)
    spec = _spec(n=95, chunk_size=7)
    path, _ = stream.stream_tune(spec, tmp_path)
    assert len(held) == spec.plan.n_chunks and max(held) < 10  # rows waiting for a group
    assert pq.ParquetFile(path).metadata.num_row_groups == 10


def test_a_failed_run_leaves_the_old_table_and_no_temporary_file(tmp_path, monkeypatch):
    spec = _spec()
    old = write_tune(run_tune(_spec(n=5)), tmp_path)
    before = old.read_bytes()
    calls = []

    def add(self, index, part):
        calls.append(index)
        if len(calls) == 3:
            raise KeyboardInterrupt  # a Ctrl-C in the middle of the run

    monkeypatch.setattr(stream.TuneTableWriter, "add", add)
    ck = CheckpointRequest(tmp_path / "tune_li_lsq_p1")
    with pytest.raises(KeyboardInterrupt):
        stream.stream_tune(spec, tmp_path, checkpoint=ck)
    assert old.read_bytes() == before
    assert not list(tmp_path.rglob("*.tmp"))
    assert len(list(ck.directory.glob("part-*.parquet"))) >= 3  # kept for a resume


def test_a_resumed_streamed_run_gives_the_uninterrupted_table(tmp_path, monkeypatch):
    spec = _spec(n=40, chunk_size=6)
    want = tune_table(run_tune(spec))
    ck = CheckpointRequest(tmp_path / "tune_li_lsq_p1")
    original = stream.TuneTableWriter.add

    def dies(self, index, part):
        if index == 4:
            raise KeyboardInterrupt
        original(self, index, part)

    monkeypatch.setattr(stream.TuneTableWriter, "add", dies)
    with pytest.raises(KeyboardInterrupt):
        stream.stream_tune(spec, tmp_path, checkpoint=ck)
    # a killed run's temporary table, left in the checkpoint directory, is cleared
    (ck.directory / ".tune_li_lsq_p1.parquet.stale.tmp").write_bytes(b"junk")
    monkeypatch.setattr(stream.TuneTableWriter, "add", original)
    path, _ = stream.stream_tune(spec, tmp_path, checkpoint=CheckpointRequest(ck.directory, True))
    assert pq.read_table(path).equals(want, check_metadata=True)
    assert not list(tmp_path.rglob("*.tmp"))


def test_the_disk_check_refuses_what_cannot_fit_with_its_size():
    spec = _spec(p=0, n=10**9)
    with pytest.raises(Exception, match=r"n = 1000000000 needs about 240 GB of disk"):
        stream.check_table_disk([spec], "out", free=10**10)
    assert stream.check_table_disk([spec], "out", free=10**12) == 240 * 10**9
    # a small run meets a full disk at once, with the resume command: not refused here
    assert stream.check_table_disk([_spec(p=0, n=1000)], "out", free=0) == 240_000


def _run(code: str, **env) -> subprocess.CompletedProcess:
    full = dict(os.environ, PYTHONPATH=str(ROOT / "src"), **env)
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        cwd=ROOT,
        env=full,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_tune_does_not_import_pandas(tmp_path):
    out = _run(
        f"""
        import sys
        from linterp.cli import app
        try:
            app(["tune", "--p", "0,2", "--n", "30", "--quiet", "--out", {str(tmp_path)!r},
                 "--config", {str(TABLE1)!r}, "--set", "simulation.n_steps=20"])
        except SystemExit as exc:
            assert not exc.code, exc.code
        print(sorted(m for m in sys.modules if m.split(".")[0] in ("pandas", "matplotlib")))
        """
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "tune_li_lsq_p2.parquet").exists()


def _peak_rss_mb(tmp_path, n: int) -> float:
    """Peak RSS of a fresh `linterp tune` process (with its workers) for a tiny scenario."""
    out = _run(
        f"""
        import os, subprocess, sys
        cmd = [sys.executable, "-m", "linterp", "tune", "--p", "0", "--n", "{n}", "--quiet",
               "--out", {str(tmp_path / str(n))!r}, "--config", {str(TABLE1)!r},
               "--set", "simulation.n_steps=2", "--chunk-size", "2500"]
        proc = subprocess.Popen(cmd)
        _, status, usage = os.wait4(proc.pid, 0)
        assert status == 0, status
        print(usage.ru_maxrss / 1024)
        """
    )
    assert out.returncode == 0, out.stderr
    return float(out.stdout.strip().splitlines()[-1])


def test_peak_memory_does_not_grow_with_n(tmp_path):
    # An in-memory table costs about 390 bytes a row at its peak (70 MB more for the
    # 180 000 extra rows here); the streamed one a row group, the same for both n.
    small, large = _peak_rss_mb(tmp_path, 20_000), _peak_rss_mb(tmp_path, 200_000)
    assert large - small < 25, (small, large)
    meta = json.loads(
        pq.read_schema(tmp_path / "200000" / "tune_li_lsq_p0.parquet").metadata[b"linterp"]
    )
    assert meta["n"] == 200_000


@pytest.mark.parametrize("row_group", [9, 1 << 14])
def test_the_streamed_history_is_the_whole_table_history(tmp_path, monkeypatch, row_group):
    from linterp.io.results import history_of_table, write_history

    monkeypatch.setattr(stream, "ROW_GROUP", row_group)
    spec = _spec(p=1, n=40, chunk_size=6)
    path, _ = stream.stream_tune(spec, tmp_path)
    gains, meta = ["k", "K1"], {"method": "random", "n": 40}
    whole = write_history(history_of_table(path, spec.draw_columns, gains), meta, tmp_path / "a")
    streamed = tables.stream_history(path, spec.draw_columns, gains, meta, tmp_path / "b")
    assert pq.read_table(streamed).equals(pq.read_table(whole), check_metadata=True)
    if row_group >= spec.n:  # one row group: the very bytes
        assert streamed.read_bytes() == whole.read_bytes()
    else:  # the running minimum carried across row groups
        assert pq.ParquetFile(streamed).metadata.num_row_groups == 5


@pytest.mark.parametrize("engine", ["kernel pieces", "numpy step reports"])
def test_a_streamed_run_counting_inside_chunks_writes_the_same_bytes(tmp_path, monkeypatch, engine):
    import linterp.tuning.progress as progress_mod
    from linterp import native

    if engine == "kernel pieces" and not native.available():
        pytest.skip("needs the compiled loop")
    if engine == "numpy step reports":
        monkeypatch.setenv("LINTERP_NATIVE", "0")
        monkeypatch.setattr(progress_mod, "REPORT_INTERVAL", 0.0)
    spec = _spec(p=2, n=600, chunk_size=300)
    counts = []
    ck = CheckpointRequest(tmp_path / "ck")
    a, with_bar = stream.stream_tune(spec, tmp_path / "bar", checkpoint=ck, progress=counts.append)
    b, plain = stream.stream_tune(spec, tmp_path / "plain")
    memory = write_tune(run_tune(spec), tmp_path / "memory")
    assert a.read_bytes() == b.read_bytes() == memory.read_bytes()
    assert (with_bar.best, with_bar.median) == (plain.best, plain.median)
    assert counts[-1] == spec.n and counts == sorted(set(counts)), counts
    assert len([k for k in counts if k % 300]) >= 3, counts  # counts between chunk ends
    assert len(list(ck.directory.glob("part-*.parquet"))) == 2  # parts stay per chunk
