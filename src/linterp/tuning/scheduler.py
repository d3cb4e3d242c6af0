"""The scheduler of a tuning run: its chunks dispatched, checkpointed and passed on in order.

:func:`run_planned` is the one place where a run's chunks go out to a backend
(:func:`~linterp.tuning.backends.map_chunks`) and come back: each finished chunk is
written as a checkpoint part (:mod:`linterp.io.checkpoints`) the moment it is whole, and
handed to a :class:`~linterp.tuning.sinks.Sink` in sim order, whatever order the workers
finish in. A resume reads the verified parts back instead of computing them again.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from .. import _arrow
from ..errors import LinterpError
from ..io.checkpoints import Checkpoint, CheckpointRequest, ChunkPlan
from .backends import map_chunks
from .progress import Tally, step_reports
from .sinks import Collect, Sink

__all__ = ["run_planned"]


class _InOrder:
    """Hands chunks to a sink in sim order, whatever order they finish in.

    A chunk that arrives before its turn waits here; with a checkpoint it waits on disk
    only (its part file is re-read when its turn comes), so the parent holds the columns
    of one chunk at a time, whatever n is. Verified parts of a resumed run are read the
    same way, one at a time, when their turn comes.
    """

    def __init__(self, sink, ck: Checkpoint | None):
        self.sink, self.ck = sink, ck
        self.next = 0
        self.waiting: dict[int, dict | None] = {}  # None: read it from its part file

    def add(self, index: int, part: dict | None) -> None:
        keep = part if self.ck is None or index == self.next else None
        self.waiting[index] = keep
        while self.next in self.waiting:
            part = self.waiting.pop(self.next)
            if part is None:
                part = self.ck.read_part(self.next, skip=["sim"])
            self.sink.add(self.next, part)
            self.next += 1


def _open(spec, expected, checkpoint: CheckpointRequest | None):
    """(checkpoint or None, the run's plan, the verified chunks a resume keeps)."""
    if checkpoint is None:
        return None, spec.plan, []
    ck = Checkpoint.open(
        checkpoint.directory,
        spec.identity(),
        spec.plan,
        resume=checkpoint.resume,
        chunk_size_explicit=spec.chunk_size_explicit,
    )
    # Import the writer now: a first part write that stalls on imports would let
    # finished chunks pile up unwritten, all lost to a Ctrl-C or a kill.
    import pyarrow.parquet  # noqa: F401

    done, _ = ck.scan(expected, spec.draw_columns)
    return ck, ck.plan, done  # a resume keeps the interrupted run's chunks


def run_planned(
    fn: Callable,
    spec,
    expected: Callable[[int, int], np.ndarray],
    *,
    sink: Sink | None = None,
    extra: dict | None = None,
    backend: str | None = None,
    checkpoint: CheckpointRequest | None = None,
    progress: Callable[[int], None] | None = None,
    piece: int | None = None,
) -> tuple[list[dict[str, np.ndarray]], ChunkPlan]:
    """The chunk outputs of ``fn(spec, lo, hi)`` in sim order, and the plan.

    ``fn`` is the module-level chunk function (:func:`linterp.tuning.sampling.run_rows`):
    it draws its own rows and returns the draw columns first. ``expected(lo, hi)`` gives
    the draws of sims ``[lo, hi)``, against which a resumed part's roots are verified.
    ``backend`` replaces ``spec.backend`` for the dispatch (and in the spec ``fn`` gets).

    The plan is the spec's, or on resume the interrupted run's. With a checkpoint every
    finished chunk is written as a part file the moment it is whole, so an interruption
    keeps every chunk received; a resume reuses the verified parts, computes the rest.

    ``sink`` (a :class:`~linterp.tuning.sinks.Sink`, default a ``Collect`` that keeps
    them all) gets the chunks in sim order, each once, after ``sink.start(spec with the
    final plan, extra)``; with a sink given, the list returned is empty.

    ``progress(k)`` gets the number of simulations done so far, also while chunks compute
    (:mod:`linterp.tuning.progress`): with ``piece``, each chunk goes out as tasks of
    ``piece`` sims, each counted when it finishes (the chunk is joined, written and passed
    on once whole); without, ``fn`` gets ``report=`` the chunk's step reporter (the numpy
    engine's ``on_step``). Neither changes a bit of the outputs.
    """
    dispatch = spec if backend is None else replace(spec, backend=backend)
    ck, plan, done = _open(dispatch, expected, checkpoint)
    out = Collect() if sink is None else sink
    try:
        out.start(replace(spec, plan=plan), extra or {})
        ordered = _InOrder(out, ck)
        count = sum(plan.bounds(i)[1] - plan.bounds(i)[0] for i in done)
        tally = Tally(progress, count) if progress else None
        for i in done:  # read one at a time, when its turn comes
            ordered.add(i, None)
        with step_reports(tally if piece is None else None, dispatch.backend) as report:
            chunks = map_chunks(
                _run_piece,
                _tasks(fn, dispatch, plan, set(done), piece, report),
                backend=dispatch.backend,
                jobs=dispatch.jobs,
                scheduler=dispatch.scheduler,
                timeout=getattr(dispatch, "connect_timeout", 10.0),
            )
            _collect(chunks, plan, ck, ordered, tally)
    except BaseException:
        if ck is not None:  # failed before its first part (no cluster, disk full): no trace
            ck.discard_if_empty()
        raise
    if ordered.next != plan.n_chunks:  # pragma: no cover - every chunk is dispatched once
        raise LinterpError(f"{plan.n_chunks - ordered.next} chunks never arrived")
    return (out.parts if sink is None else []), plan


def _tasks(fn, spec, plan: ChunkPlan, done: set, piece: int | None, report) -> list:
    """``(chunk index, label, args)`` of every task: the missing chunks, each whole or in
    pieces of ``piece`` sims, with the chunk's step reporter when there is one."""
    todo = []
    for i, (lo, hi) in enumerate(plan):
        if i in done:
            continue
        step = hi - lo if piece is None else piece
        for a in range(lo, hi, step):
            b = min(hi, a + step)
            rep = None if report is None else report(i, hi - lo)
            todo.append((i, f"sims {a}..{b - 1}", (fn, spec, a, b, rep)))
    return todo


def _run_piece(fn: Callable, spec, lo: int, hi: int, report) -> tuple[int, int, dict]:
    """One task: ``fn`` on sims ``[lo, hi)`` (a whole chunk or a piece of one)."""
    out = fn(spec, lo, hi) if report is None else fn(spec, lo, hi, report=report)
    return lo, hi, out


def _collect(chunks, plan, ck, ordered: _InOrder, tally: Tally | None) -> None:
    """Take each finished task as it arrives: check it, count it, and once its chunk is
    whole, join its pieces, write the chunk's part and pass the chunk on (in sim order).
    Only the pieces of chunks not yet whole wait here."""
    pending: dict[int, dict[int, dict]] = {}
    for i, (a, b, part) in chunks:
        lo, hi = plan.bounds(i)
        if len(part["cost"]) != b - a:  # never let a short chunk through
            raise LinterpError(f"chunk {i} (sims {a}..{b - 1}) returned {len(part['cost'])} rows")
        got = pending.setdefault(i, {})
        got[a] = part
        whole = sum(len(q["cost"]) for q in got.values()) == hi - lo
        if whole:
            del pending[i]
            part = got[lo] if len(got) == 1 else _joined([got[k] for k in sorted(got)])
            if ck is not None:
                ck.write_part(i, _part_table(lo, hi, part))
            ordered.add(i, part)
        if tally is not None:
            tally.count(i, b - a, chunk_done=whole)


def _joined(pieces: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([q[k] for q in pieces]) for k in pieces[0]}


def _part_table(lo, hi, part):
    return _arrow.table({"sim": np.arange(lo, hi, dtype=np.int64), **part})
