"""Monte Carlo draws and the chunk function every backend runs, and the kernel policy.

Every random number comes from ``SeedSequence(seed, spawn_key=(p,))`` — one independent
stream per p, so the draws for p = 2 do not depend on whether p = 0 ran first — in fixed
blocks of :data:`DRAW_BLOCK` rows (block 0 from that stream, block b from its child
``(p, …, b)``). Each chunk of the run's :class:`~linterp.io.checkpoints.ChunkPlan` draws
its own rows, in the worker (:func:`run_rows`), and is simulated by :func:`run_chunk`, a
module-level pure function, on the chosen backend. Every simulation of a batch is
independent of the others (the engine is vectorised over the batch), so the results are
identical, bit for bit, for any number of workers, any chunk size and any backend.

Whether a chunk runs on the compiled closed loop (:mod:`linterp.native`) or on the numpy
engine is decided in one place, :func:`use_kernel` (the kernel policy); :func:`dispatch` derives from it how a
run's chunks are dispatched. The run itself is :mod:`linterp.tuning.montecarlo`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from ..core.cost import METRICS
from .plan import MAX_DEFAULT_CHUNK
from .spec import RunSpec

__all__ = [
    "DRAW_BLOCK",
    "dispatch",
    "draw",
    "draw_rows",
    "run_chunk",
    "run_rows",
    "seed_sequence",
    "use_kernel",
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
    (:mod:`linterp.native.loop`, on ``threads`` threads) runs the chunk when
    :func:`use_kernel` says so; otherwise the numpy engine does (the same numbers to
    round-off, tests/native). ``report`` is the numpy engine's ``on_step`` (progress; it
    changes no result).
    """
    ctrl = spec.family.build(np.asarray(draws, dtype=float), spec.p, spec.Ts, spec.options)
    res = None
    if use_kernel(spec, ctrl):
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


def use_kernel(spec: RunSpec, ctrl=None) -> bool:
    """The kernel policy: True when the compiled closed loop runs ``ctrl``'s chunks on
    the spec's scenario, False when the numpy engine does. ``ctrl`` defaults to the
    controller of the run's first draw (the loop covers a family, plant and reference,
    whatever the gains).

    The compiled loop runs when its extension loaded (else the numpy engine runs, and
    says so once on stderr), the environment does not ask for numpy (LINTERP_NATIVE=0)
    and it covers the controller, the plant and the reference
    (:func:`linterp.native.loop.unsupported`).
    """
    from .. import native

    native.notice_fallback()
    if not native.available():
        return False
    from ..native import loop

    if ctrl is None:
        first = np.asarray(draw_rows(spec, 0, 1), dtype=float)
        ctrl = spec.family.build(first, spec.p, spec.Ts, spec.options)
    scen = spec.scenario
    return loop.unsupported(ctrl, scen.run_plant(), scen.reference) is None


def _kernel_threads(spec: RunSpec) -> int | None:
    """Threads for a local run that the compiled loop covers, else None: then such a run
    uses one process of ``jobs`` threads instead of ``jobs`` worker processes (the same
    numbers: every member is computed on its own)."""
    if spec.backend not in ("loky", "threads") or not use_kernel(spec):
        return None
    return spec.jobs


# blocks per thread in one progress piece: two keep every thread busy to the end of a
# piece (measured on the Table 1 workload: the same sims/s as whole chunks, docs/cli.md)
PIECE_BLOCKS = 2


def _piece_size(threads: int) -> int:
    """Sims per progress piece of the in-process compiled path."""
    from ..native.loop import BLOCK

    return PIECE_BLOCKS * BLOCK * threads


def dispatch(spec: RunSpec, progress=None) -> tuple[Callable, str | None, dict, int | None]:
    """(chunk function, the backend to dispatch on or None for the spec's, extra metadata,
    progress piece size or None): a local run that the compiled loop covers runs in this
    process on ``jobs`` threads; with ``progress``, the compiled loop in this process
    gets each chunk in pieces, counted as they finish (:mod:`linterp.tuning.progress`)."""
    threads = _kernel_threads(spec)
    fn, backend, extra = run_rows, None, {}
    if threads is not None:
        fn = functools.partial(run_rows, threads=threads)
        backend, extra = "sequential", {"kernel_threads": threads}
    piece = None
    if progress is not None and (backend or spec.backend) == "sequential":
        # the compiled loop reports nothing until it returns: count pieces
        if threads is not None or use_kernel(spec):
            piece = _piece_size(threads or 1)
    return fn, backend, extra, piece
