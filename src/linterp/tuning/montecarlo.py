"""Monte Carlo gain tuning (paper Sec. 4.1): a run's draws simulated and costed, in order.

:func:`run_tune` runs a resolved :class:`~linterp.tuning.spec.RunSpec` chunk by chunk
(the draws and the chunk function are :mod:`linterp.tuning.sampling`'s, the dispatch
:mod:`linterp.tuning.scheduler`'s) and assembles a :class:`TuneResult` in memory;
:func:`run_tune_chunks` hands the chunks to a :class:`~linterp.tuning.sinks.Sink`
instead (``linterp tune`` streams its table that way, :mod:`linterp.tuning.stream`).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.cost import METRICS
from ..errors import LinterpError
from ..io.checkpoints import CheckpointRequest
from .plan import check_table_memory
from .sampling import dispatch, draw_rows
from .scheduler import run_planned
from .sinks import Collect, Sink
from .spec import MAX_P, RunSpec, resolve_run
from .summary import RunningSummary, TuneSummary

__all__ = ["TuneResult", "parse_p", "run_tune", "run_tune_chunks", "table_columns", "tune"]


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


def run_tune_chunks(
    spec: RunSpec,
    sink: Sink,
    *,
    progress: Callable[[int], None] | None = None,
    checkpoint: CheckpointRequest | None = None,
) -> tuple[RunSpec, dict, float]:
    """Run a resolved spec and hand each chunk's columns to ``sink``, in sim order.

    ``sink.start(spec, extra)`` is called once, with the spec carrying the run's final
    chunk plan (a resume keeps the interrupted run's) and the extra metadata; then
    ``sink.add(index, part)`` for chunk 0, 1, … with the output of
    :func:`~linterp.tuning.sampling.run_rows`. Nothing else keeps the chunks, so memory
    stays that of a chunk whatever n is (this is what ``linterp tune`` writes its table
    with). ``progress`` and ``checkpoint`` are :func:`run_tune`'s (the count moves inside
    chunks too; a chunk run in pieces is passed on whole). Returns (spec, extra, wall
    time in s).
    """
    t0 = time.perf_counter()
    expected = functools.partial(draw_rows, spec)  # the rows a resumed part must hold
    fn, backend, extra, piece = dispatch(spec, progress)
    _, plan = run_planned(
        fn,
        spec,
        expected,
        sink=sink,
        extra=extra,
        backend=backend,
        checkpoint=checkpoint,
        progress=progress,
        piece=piece,
    )
    return replace(spec, plan=plan), extra, time.perf_counter() - t0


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
    spec, extra, wall = run_tune_chunks(spec, sink, progress=progress, checkpoint=checkpoint)
    parts = sink.parts
    columns = {}
    for k in list(parts[0]):  # one column at a time, each freed from the parts at once
        columns[k] = np.concatenate([q.pop(k) for q in parts])
    draws = np.column_stack([columns.pop(c) for c in spec.draw_columns])
    return TuneResult(spec, draws, columns, wall, extra=extra)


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
