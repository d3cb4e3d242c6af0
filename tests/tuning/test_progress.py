"""Progress inside chunks: the count moves while a chunk computes, and no result changes.

No timing here: a fake ``progress`` callback records the counts, the step reports'
minimum interval is set to 0, and the tests check the sequence (several counts inside one
chunk, increasing, ending at n) and that the table is the same, byte for byte, without it.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
from helpers import ROOT, small_config

import linterp.tuning.progress as progress_mod
from linterp import native
from linterp.io.checkpoints import CheckpointRequest
from linterp.tuning.montecarlo import run_tune
from linterp.tuning.progress import StepReport, Tally
from linterp.tuning.sampling import draw_rows, run_rows
from linterp.tuning.scheduler import run_planned
from linterp.tuning.spec import resolve_run

N = 600  # one chunk of 600 sims: every count before the last is inside that chunk


def _run(spec, **kw):
    counts = []
    res = run_tune(spec, progress=counts.append, **kw)
    return res, counts


def _same_table(a, b) -> None:
    ta, tb = a.table_columns(), b.table_columns()
    assert list(ta) == list(tb)
    for name in ta:
        x, y = ta[name], tb[name]
        assert x.dtype == y.dtype, name
        same = x.tolist() == y.tolist() if x.dtype == object else x.tobytes() == y.tobytes()
        assert same, name


def _moves_inside_the_chunk(counts, n=N) -> None:
    assert counts[-1] == n
    assert counts == sorted(set(counts)), counts
    inside = [k for k in counts if 0 < k < n]
    assert len(inside) >= 3, counts  # several updates before the only chunk finished


@pytest.mark.skipif(not native.available(), reason="needs the compiled loop")
@pytest.mark.parametrize("backend,jobs", [("sequential", 1), ("threads", 1)])
def test_kernel_pieces_count_inside_a_chunk(backend, jobs):
    spec = resolve_run(small_config(), 2, n=N, jobs=jobs, backend=backend, chunk_size=N)
    res, counts = _run(spec)
    _moves_inside_the_chunk(counts)
    _same_table(res, run_tune(spec))


@pytest.mark.skipif(not native.available(), reason="needs the compiled loop")
def test_pieces_keep_one_part_file_per_chunk(tmp_path):
    spec = resolve_run(small_config(), 1, n=N, jobs=1, backend="sequential", chunk_size=250)
    res, counts = _run(spec, checkpoint=CheckpointRequest(tmp_path / "ck"))
    assert sorted(p.name for p in (tmp_path / "ck").glob("part-*.parquet")) == [
        "part-00000.parquet",
        "part-00001.parquet",
        "part-00002.parquet",
    ]
    assert len(counts) > spec.plan.n_chunks and counts[-1] == N
    # a resume finds every chunk done: one count, the whole run, and the same table
    again, counts2 = _run(spec, checkpoint=CheckpointRequest(tmp_path / "ck", resume=True))
    assert counts2 == [N]
    _same_table(res, again)
    _same_table(res, run_tune(spec))


@pytest.mark.parametrize("backend", ["sequential", "threads"])
def test_numpy_engine_step_reports_count_inside_a_chunk(monkeypatch, backend):
    monkeypatch.setenv("LINTERP_NATIVE", "0")
    monkeypatch.setattr(progress_mod, "REPORT_INTERVAL", 0.0)
    spec = resolve_run(small_config(), 2, n=N, jobs=1, backend=backend, chunk_size=N)
    res, counts = _run(spec)
    _moves_inside_the_chunk(counts)
    _same_table(res, run_tune(spec))


_LOKY = """
import json, sys
sys.path.insert(0, {tests!r})
from helpers import small_config
import linterp.tuning.progress as P
from linterp.tuning.montecarlo import run_tune
from linterp.tuning.spec import resolve_run
P.REPORT_INTERVAL = 0.0
spec = resolve_run(small_config(), 2, n=800, jobs=2, backend="loky", chunk_size=400)
counts = []
res = run_tune(spec, progress=counts.append)
plain = run_tune(spec)
same = all(res.columns[c].tobytes() == plain.columns[c].tobytes() for c in res.columns)
print(json.dumps({{"counts": counts, "same": same, "extra": res.extra}}))
"""


def test_loky_workers_report_through_the_manager_queue():
    # a fresh interpreter with the kernel off: the numpy engine in loky worker processes
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), LINTERP_NATIVE="0")
    code = _LOKY.format(tests=str(ROOT / "tests"))
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["extra"] == {} and got["same"]
    counts = got["counts"]
    assert counts[-1] == 800 and counts == sorted(set(counts)), counts
    assert len([k for k in counts if k < 400]) >= 3, counts  # before the first chunk ended


def test_tally_is_monotone_and_ignores_late_reports():
    seen = []
    t = Tally(seen.append)
    t.partial(0, 10.6)
    t.partial(1, 5.0)
    t.partial(0, 3.0)  # an older report of chunk 0: never lowers the count
    t.count(0, 100, chunk_done=True)
    t.partial(0, 50.0)  # arrives after chunk 0 finished: ignored
    t.count(1, 100, chunk_done=True)
    assert seen == [10, 15, 105, 200]
    resumed = []
    Tally(resumed.append, done=300).count(3, 100, chunk_done=True)
    assert resumed == [300, 400]


def test_step_report_survives_a_closed_channel_and_pickles_fresh():
    import pickle

    calls = []

    def sink(index, sims):
        calls.append((index, sims))
        if len(calls) == 2:
            raise BrokenPipeError("manager gone")

    rep = StepReport(sink, 4, 200, interval=0.0)
    for n in range(1, 5):
        rep(n, 4)  # the third call finds the sink disabled: no exception reaches the engine
    assert calls == [(4, 50.0), (4, 100.0)]
    copy = pickle.loads(pickle.dumps(StepReport(print, 1, 10, interval=5.0)))
    assert copy._next == 0.0 and copy.interval == 5.0 and copy.size == 10


def test_progress_calls_never_overlap():
    active, overlaps, seen = [0], [], []
    lock = threading.Lock()

    def progress(k):
        with lock:
            active[0] += 1
            overlaps.append(active[0])
        seen.append(k)
        with lock:
            active[0] -= 1

    t = Tally(progress)
    threads = [
        threading.Thread(target=lambda i=i: [t.partial(i, s) for s in range(1, 200)])
        for i in range(4)
    ]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert max(overlaps) == 1
    assert seen == sorted(set(seen)) and seen[-1] == 4 * 199


class _Sink:
    def __init__(self):
        self.plan, self.got = None, []

    def start(self, spec, extra):
        self.plan = spec.plan

    def add(self, index, part):
        self.got.append((index, part))


def test_pieces_reach_a_sink_joined_into_whole_chunks_in_sim_order(tmp_path, monkeypatch):
    # chunk 1's pieces finish before chunk 0's first one: chunk 1 waits (on disk) for its
    # turn, and the sink gets each chunk once, whole, as run_rows gives it in one piece
    monkeypatch.setenv("LINTERP_NATIVE", "0")
    spec = resolve_run(small_config(), 1, n=40, jobs=2, backend="threads", chunk_size=20)
    last, finished = threading.Event(), []

    def fn(spec, lo, hi):
        if lo == 0:
            last.wait(timeout=120)
        out = run_rows(spec, lo, hi)
        finished.append(lo)
        if lo == 30:
            last.set()
        return out

    sink, counts = _Sink(), []
    expected = functools.partial(draw_rows, spec)
    kept, plan = run_planned(
        fn,
        spec,
        expected,
        checkpoint=CheckpointRequest(tmp_path / "ck"),
        progress=counts.append,
        sink=sink,
        piece=10,
    )
    assert kept == [] and plan == spec.plan and sink.plan == spec.plan
    assert finished[-1] == 0 and finished.index(30) < finished.index(0)
    assert [i for i, _ in sink.got] == [0, 1]
    assert counts == [10, 20, 30, 40]  # each piece counted as it finished
    for i, part in sink.got:
        want = run_rows(spec, *spec.plan.bounds(i))
        assert list(part) == list(want)
        assert all(np.asarray(part[k]).tobytes() == want[k].tobytes() for k in want), i
    assert len(list((tmp_path / "ck").glob("part-*.parquet"))) == 2  # one per chunk
