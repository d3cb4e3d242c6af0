"""Monte Carlo gain tuning (paper Sec. 4.1): draw parameters, simulate, cost every run.

Every random number comes from ``SeedSequence(seed, spawn_key=(p,))`` — one independent
stream per p, so the draws for p = 2 do not depend on whether p = 0 ran first — in fixed
blocks of :data:`DRAW_BLOCK` rows (block 0 from that stream, block b from its child
``(p, …, b)``). Each chunk of the run's :class:`~linterp.tuning.plan.ChunkPlan` draws its
own rows, in the worker (:func:`run_rows`), and is simulated by :func:`run_chunk`, a
module-level pure function, on the chosen backend. Every simulation
of a batch is independent of the others (the engine is vectorised over the batch), so
the results are identical, bit for bit, for any number of workers, any chunk size and
any backend.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.cost import METRICS
from ..errors import LinterpError
from .checkpoints import CheckpointRequest, Collect, run_planned
from .plan import MAX_DEFAULT_CHUNK, check_table_memory
from .spec import MAX_P, RunSpec, resolve_run
from .summary import RunningSummary, TuneSummary

__all__ = [
    "DRAW_BLOCK",
    "TuneResult",
    "draw",
    "draw_rows",
    "parse_p",
    "run_chunk",
    "run_rows",
    "run_tune",
    "run_tune_chunks",
    "table_columns",
    "seed_sequence",
    "tune",
]


def seed_sequence(seed: int, p: int, stream: int = 0) -> np.random.SeedSequence:
    """The stream for one (controller family, p): child ``(p,)`` (or ``(p, stream)``) of
    ``SeedSequence(seed)``, identical to ``SeedSequence(seed).spawn(p + 1)[p]`` for li."""
    key = (p,) if stream == 0 else (p, stream)
    return np.random.SeedSequence(seed, spawn_key=key)


# The draws come in fixed blocks of DRAW_BLOCK rows, block b from its own stream, so any
# chunk can draw its own rows (a worker draws its chunk; the parent holds no n × (p+1)
# array) and the rows are the same for every chunking. Block 0 is today's stream, drawn
# min(n, DRAW_BLOCK) rows at a time: every run of n <= DRAW_BLOCK sims (the Table 1 runs)
# draws exactly what one draw of n rows gives.
DRAW_BLOCK = MAX_DEFAULT_CHUNK
_BLOCK_TAG = 0x626C6B  # "blk": block b >= 1 is child (..., _BLOCK_TAG, b) of the p stream


def _block(spec: RunSpec, b: int) -> np.ndarray:
    base = seed_sequence(spec.seed, spec.p, spec.family.stream)
    ss = (
        base
        if b == 0
        else np.random.SeedSequence(spec.seed, spawn_key=(*base.spawn_key, _BLOCK_TAG, b))
    )
    size = min(spec.n, DRAW_BLOCK)
    return spec.family.sample(np.random.default_rng(ss), size, spec.p, spec.ranges)


def draw_rows(spec: RunSpec, lo: int, hi: int) -> np.ndarray:
    """Rows ``[lo, hi)`` of the run's parameter draws, drawing only the blocks they touch."""
    size = min(spec.n, DRAW_BLOCK)
    blocks = range(lo // size, (hi - 1) // size + 1) if hi > lo else range(0)
    out = [_block(spec, b)[max(lo - b * size, 0) : min(hi - b * size, size)] for b in blocks]
    width = len(spec.draw_columns)
    return np.concatenate(out) if out else np.empty((0, width))


def draw(spec: RunSpec) -> np.ndarray:
    """All n parameter draws of a run (for a small run; workers draw their own rows)."""
    return draw_rows(spec, 0, spec.n)


def run_chunk(
    spec: RunSpec, draws: np.ndarray, threads: int = 1, report: Callable | None = None
) -> dict[str, np.ndarray]:
    """Simulate one chunk in costs-only mode; returns gain columns, metrics, diverged_at.

    Module-level and pure: it receives everything as arguments, so any backend
    (processes, threads, a Dask cluster) can run it. The compiled closed loop
    (:mod:`linterp.native.loop`, on ``threads`` threads) runs the chunk when it covers
    the controller, plant and reference; otherwise the numpy engine does (the same
    numbers to round-off, tests/native). ``report`` is the numpy engine's ``on_step``
    (progress; it changes no result).
    """
    ctrl = spec.family.build(np.asarray(draws, dtype=float), spec.p, spec.Ts, spec.options)
    res = None
    if kernel_enabled():
        from ..native import loop

        res = loop.run_costs(spec.scenario, ctrl, threads=threads)
    if res is None:
        sim = spec.scenario.run(ctrl, record=False, on_step=report)
        res = sim.metrics()  # arrays, also for a chunk of one run
        res["diverged_at"] = sim.diverged_at
    out = {name: np.asarray(v, dtype=float).copy() for name, v in ctrl.params().items()}
    for m in METRICS:
        out[m] = res[m]
    out["diverged_at"] = res["diverged_at"]
    return out


def run_rows(
    spec: RunSpec, lo: int, hi: int, threads: int = 1, report: Callable | None = None
) -> dict[str, np.ndarray]:
    """Draw sims ``[lo, hi)`` here (in the worker) and simulate them: the draw columns
    followed by :func:`run_chunk`'s."""
    draws = draw_rows(spec, lo, hi)
    out = {name: draws[:, j].copy() for j, name in enumerate(spec.draw_columns)}
    return out | run_chunk(spec, draws, threads=threads, report=report)


def kernel_enabled() -> bool:
    """The compiled closed loop's switch in tuning: on when the extension loaded (off with
    the environment variable LINTERP_NATIVE=0); when off, says so once on stderr."""
    from .. import native

    native.notice_fallback()
    return native.available()


def _kernel_covers(spec: RunSpec, draws: np.ndarray) -> bool:
    """True when the compiled loop runs this spec's chunks (checked on one draw)."""
    if not kernel_enabled():
        return False
    from ..native import loop

    ctrl = spec.family.build(np.asarray(draws[:1], dtype=float), spec.p, spec.Ts, spec.options)
    scen = spec.scenario
    return loop.unsupported(ctrl, scen.run_plant(), scen.reference) is None


def _kernel_threads(spec: RunSpec, draws: np.ndarray) -> int | None:
    """Threads for a local run that the compiled loop covers (checked on one draw), else
    None: then such a run uses one process of ``jobs`` threads instead of ``jobs``
    worker processes (the same numbers: every member is computed on its own)."""
    if spec.backend not in ("loky", "threads") or not _kernel_covers(spec, draws):
        return None
    return spec.jobs


# blocks per thread in one progress piece: two keep every thread busy to the end of a
# piece (measured on the Table 1 workload: the same sims/s as whole chunks, docs/cli.md)
PIECE_BLOCKS = 2


def _piece_size(threads: int) -> int:
    """Sims per progress piece of the in-process compiled path."""
    from ..native.loop import BLOCK

    return PIECE_BLOCKS * BLOCK * threads


@dataclass
class TuneResult:
    """One tuning run for one p: the spec, its draws, and the gains and metrics per run."""

    spec: RunSpec
    draws: np.ndarray
    columns: dict[str, np.ndarray]  # gains (k, K1..), metrics, diverged_at
    wall_time: float
    extra: dict = field(default_factory=dict)

    # the spec's fields under the names results files and summaries use
    controller = property(lambda self: self.spec.controller)
    p = property(lambda self: self.spec.p)
    n = property(lambda self: self.spec.n)
    seed = property(lambda self: self.spec.seed)
    v_law = property(lambda self: self.spec.v_law)
    config = property(lambda self: self.spec.config.data)
    draw_columns = property(lambda self: self.spec.draw_columns)
    chunk_size = property(lambda self: self.spec.plan.chunk_size)
    jobs = property(lambda self: self.spec.jobs)
    backend = property(lambda self: self.spec.backend)
    scenario = property(lambda self: self.spec.scenario.name)

    @property
    def cost(self) -> np.ndarray:
        return self.columns["cost"]

    @property
    def diverged(self) -> np.ndarray:
        return self.columns["diverged_at"] >= 0

    @property
    def param_columns(self) -> list[str]:
        skip = set(METRICS) | {"diverged_at"}
        return [c for c in self.columns if c not in skip]

    def best(self) -> int:
        """Index of the minimum-cost run (first one on ties; diverged runs cost +inf)."""
        return int(np.argmin(self.cost))

    def table_columns(self) -> dict[str, np.ndarray]:
        """The results table column by column, as the Parquet file holds it: sim, the
        draws, the gains, the metrics, status, diverged_at, and the run's identity (p,
        v_law, controller, scenario) on every row, so concatenated tables stay meaningful."""
        part = {name: self.draws[:, j] for j, name in enumerate(self.draw_columns)}
        return table_columns(self.spec, 0, part | self.columns)

    def summary(self) -> TuneSummary:
        """Best run, median cost and divergences (:class:`~linterp.tuning.summary.TuneSummary`)."""
        stats = RunningSummary(self.spec.draw_columns)
        part = {name: self.draws[:, j] for j, name in enumerate(self.draw_columns)}
        stats.add(0, part | self.columns)
        return stats.finish(self.spec, self.extra, self.wall_time, float(np.median(self.cost)))

    def to_pandas(self):
        """The results table as a pandas DataFrame (the columns of the Parquet file)."""
        import pandas as pd

        return pd.DataFrame(self.table_columns())

    def __repr__(self) -> str:
        fin = self.cost[np.isfinite(self.cost)]
        best = f"{fin.min():.6g}" if fin.size else "inf"
        return (
            f"TuneResult(controller={self.controller!r}, p={self.p}, n={self.n}, "
            f"seed={self.seed}, v_law={self.v_law!r}, scenario={self.scenario!r}, "
            f"best cost={best}, diverged={int(self.diverged.sum())}/{self.n})"
        )


def table_columns(spec: RunSpec, lo: int, part: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The results-table columns of sims ``[lo, lo + rows)`` from a chunk's output ``part``
    (:func:`run_rows`: draws, gains, metrics, diverged_at), in the file's column order."""
    rows = len(part["cost"])
    skip = set(spec.draw_columns) | set(METRICS) | {"diverged_at"}
    cols: dict[str, np.ndarray] = {"sim": np.arange(lo, lo + rows, dtype=np.int64)}
    for name in spec.draw_columns:
        cols[name] = part[name]
    for name in (c for c in part if c not in skip):
        cols[name] = part[name]
    for m in METRICS:
        cols[m] = part[m]
    div = np.asarray(part["diverged_at"]).astype(np.int64)
    cols["status"] = np.where(div >= 0, "diverged", "ok")
    cols["diverged_at"] = div
    cols["p"] = np.full(rows, spec.p, dtype=np.int64)
    identity = {"v_law": spec.v_law, "controller": spec.controller, "scenario": spec.scenario.name}
    for name, value in identity.items():
        cols[name] = np.full(rows, str(value), dtype=object)
    return cols


def _dispatch(spec: RunSpec, progress) -> tuple[Callable, RunSpec, dict, int | None]:
    """(chunk function, the spec to dispatch with, extra metadata, progress piece size or
    None): a local run that the compiled loop covers runs in this process on ``jobs``
    threads; with ``progress``, the compiled loop in this process gets each chunk in
    pieces, counted as they finish (:mod:`linterp.tuning.progress`)."""
    first = draw_rows(spec, 0, 1)
    threads = _kernel_threads(spec, first)
    fn, dispatch, extra = run_rows, spec, {}
    if threads is not None:
        fn = functools.partial(run_rows, threads=threads)
        dispatch, extra = replace(spec, backend="sequential"), {"kernel_threads": threads}
    piece = None
    if progress is not None and dispatch.backend == "sequential":
        # the compiled loop reports nothing until it returns: count pieces
        if threads is not None or _kernel_covers(spec, first):
            piece = _piece_size(threads or 1)
    return fn, dispatch, extra, piece


class _Started:
    """Adapts a sink of :func:`run_tune_chunks` to :func:`run_planned`'s: ``start(plan)``
    becomes ``start(spec with that plan, extra)``."""

    def __init__(self, sink, spec: RunSpec, extra: dict):
        self.sink, self.spec, self.extra = sink, spec, extra

    def start(self, plan) -> None:
        self.spec = replace(self.spec, plan=plan)
        self.sink.start(self.spec, self.extra)

    def add(self, index: int, part: dict) -> None:
        self.sink.add(index, part)


def run_tune_chunks(
    spec: RunSpec,
    sink,
    *,
    progress: Callable[[int], None] | None = None,
    checkpoint: CheckpointRequest | None = None,
) -> tuple[RunSpec, dict, float]:
    """Run a resolved spec and hand each chunk's columns to ``sink``, in sim order.

    ``sink.start(spec, extra)`` is called once, with the spec carrying the run's final
    chunk plan (a resume keeps the interrupted run's) and the extra metadata; then
    ``sink.add(index, part)`` for chunk 0, 1, … with the output of :func:`run_rows`.
    Nothing else keeps the chunks, so memory stays that of a chunk whatever n is (this is
    what ``linterp tune`` writes its table with). ``progress`` and ``checkpoint`` are
    :func:`run_tune`'s (the count moves inside chunks too; a chunk run in pieces is
    passed on whole). Returns (spec, extra, wall time in s).
    """
    t0 = time.perf_counter()
    expected = functools.partial(draw_rows, spec)  # the rows a resumed part must hold
    fn, dispatch, extra, piece = _dispatch(spec, progress)
    started = _Started(sink, spec, extra)
    run_planned(
        fn,
        dispatch,
        expected,
        checkpoint=checkpoint,
        progress=progress,
        sink=started,
        piece=piece,
    )
    return started.spec, extra, time.perf_counter() - t0


def run_tune(
    spec: RunSpec,
    *,
    progress: Callable[[int], None] | None = None,
    checkpoint: CheckpointRequest | None = None,
) -> TuneResult:
    """Run a resolved spec: draw, dispatch the chunks, assemble the columns in sim order.

    ``checkpoint`` writes every finished chunk to a part file and, with ``resume``,
    reuses the verified parts of an interrupted run (the table is the same bit for bit).
    ``progress(k)`` is called with the number of simulations finished, also while a chunk
    computes, possibly from a helper thread, never from two at once
    (:mod:`linterp.tuning.progress`; the results are the same without it). The whole
    table is held in memory (a run whose table cannot fit is refused before any work);
    :func:`run_tune_chunks` streams the chunks instead.
    """
    check_table_memory(spec.n, 2 * len(spec.draw_columns) + 6)
    sink = Collect()
    spec, extra, wall = run_tune_chunks(spec, _Keep(sink), progress=progress, checkpoint=checkpoint)
    parts = sink.parts
    columns = {}
    for k in list(parts[0]):  # one column at a time, each freed from the parts at once
        columns[k] = np.concatenate([q.pop(k) for q in parts])
    draws = np.column_stack([columns.pop(c) for c in spec.draw_columns])
    return TuneResult(spec, draws, columns, wall, extra=extra)


class _Keep:
    """A :func:`run_tune_chunks` sink that keeps every chunk (in a :class:`Collect`)."""

    def __init__(self, collect: Collect):
        self.collect = collect

    def start(self, spec: RunSpec, extra: dict) -> None:
        self.collect.start(spec.plan)

    def add(self, index: int, part: dict) -> None:
        self.collect.add(index, part)


def tune(
    cfg,
    p: int,
    *,
    progress: Callable[[int], None] | None = None,
    checkpoint: CheckpointRequest | None = None,
    **overrides,
) -> TuneResult:
    """Monte Carlo tuning of one controller family for one p (paper Sec. 4.1).

    ``overrides`` are those of :func:`~linterp.tuning.spec.resolve_run` (``n``, ``seed``,
    ``v_law``, ``controller`` — a name or a :class:`~linterp.core.families.
    ControllerFamily` —, ``jobs``, ``chunk_size``, ``backend``, ``scheduler``); absent
    ones come from the config.
    """
    spec = resolve_run(cfg, p, **overrides)
    return run_tune(spec, progress=progress, checkpoint=checkpoint)


def parse_p(text: str, max_p: int = MAX_P) -> list[int]:
    """``"2"``, ``"0,1,2"`` or ``"all"`` (= 0, 1, 2) → sorted unique list of p."""
    text = str(text).strip()
    if text.lower() == "all":
        return [0, 1, 2]
    out = []
    for part in text.split(","):
        try:
            v = int(part.strip())
        except ValueError:
            raise LinterpError(
                f"p must be integers in [0, {max_p}] separated by commas, or 'all'; got {text!r}",
                param="p",
            ) from None
        if not 0 <= v <= max_p:
            raise LinterpError(f"p must be integers in [0, {max_p}], or 'all'; got {v}", param="p")
        out.append(v)
    return sorted(set(out))
