"""A search method (:mod:`linterp.tuning.optimize`) run on the tuning's own evaluations.

:func:`search_single` evaluates candidates on the run's scenario (the Table 1 run), as
``linterp tune`` does; :func:`search_set` on S scenarios of a scenario set with a robust
objective, as ``linterp robust --scenario-set`` does. Both return the run's usual result
(a :class:`~linterp.tuning.montecarlo.TuneResult` or a
:class:`~linterp.tuning.robust.RobustResult`, with one row per candidate, in the order
evaluated) and the search's :class:`~linterp.tuning.optimize.Trace`, from which
:func:`history_columns` makes the history table every method writes.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from .._files import staged_dir
from ..io.names import history_path
from ..io.results import write_history, write_tune
from ..io.tables import stream_history
from .montecarlo import TuneResult
from .objectives import cost_column, parse_objective, robust_objective
from .optimize import Trace, method_seed, optimise, search_space
from .plan import ChunkPlan
from .robust import RobustResult, evaluate
from .sampling import _kernel_threads, draw_rows, run_chunk
from .spec import RunSpec

__all__ = [
    "SetEvaluator",
    "concat_robust",
    "history_columns",
    "history_meta",
    "search_set",
    "search_single",
    "search_tables",
    "write_random_history",
]


def _sized(spec: RunSpec, budget: int) -> RunSpec:
    return dataclasses.replace(spec, n=budget, plan=ChunkPlan(budget, max(budget, 1)))


def search_single(
    spec: RunSpec, method: str, budget: int, population: int | None = None, progress=None
) -> tuple[TuneResult, Trace]:
    """``budget`` candidates of ``method`` on the run's scenario; cost C^Φ (eq. 25).
    ``progress(k)`` hears the candidates evaluated so far, after each batch."""
    t0 = time.perf_counter()
    spec = _sized(spec, budget)
    threads = _kernel_threads(spec) or 1

    def evaluate_single(draws: np.ndarray) -> dict:
        return run_chunk(spec, draws, threads=threads)

    trace = optimise(
        method, search_space(spec.family, spec.p, spec.ranges), evaluate_single, budget,
        method_seed(spec.seed, spec.p, spec.family.stream, method),
        rows=lambda lo, hi: draw_rows(spec, lo, hi), population=population, progress=progress,
    )  # fmt: skip
    extra = {"method": method, "kernel_threads": threads} if threads > 1 else {"method": method}
    res = TuneResult(spec, trace.draws, trace.columns, time.perf_counter() - t0, extra=extra)
    return res, trace


class SetEvaluator:
    """Candidates × the first S scenarios of a set; the objective of each candidate."""

    def __init__(self, sset, spec: RunSpec, *, n_scenarios: int, objective: str, cost: str,
                 reach_distance: float = 0.05, options: dict | None = None,
                 max_saturated_share: float | None = None, progress=None,
                 chunk_size: int | None = None, max_reversing_share: float | None = None,
                 window=None):  # fmt: skip
        self.sset, self.spec, self.S = sset, spec, n_scenarios
        self.obj, self.cost = parse_objective(objective), cost
        self.kw = dict(reach_distance=reach_distance, options=options or {}, chunk_size=chunk_size,
                       window=window)  # fmt: skip
        self.max_sat, self.results = max_saturated_share, []
        self.max_rev = max_reversing_share
        # ``progress(k)``: candidates done so far, over all batches, as blocks finish
        self.progress, self.done = progress, 0
        cost_column(cost)

    def __call__(self, draws: np.ndarray) -> dict:
        spec, done = self.spec, self.done
        tell = None if self.progress is None else (lambda k: self.progress(done + k))
        res = evaluate(
            self.sset, spec.family, spec.p, draws, spec.config, n_scenarios=self.S,
            seed=spec.seed, jobs=spec.jobs, backend=spec.backend, v_law=spec.v_law,
            draw_columns=spec.draw_columns, progress=tell, scheduler=spec.scheduler, **self.kw,
        )  # fmt: skip
        self.done += res.n
        self.results.append(res)
        C = res.matrix(cost_column(self.cost))
        out = {g: res.matrix(g)[:, 0] for g in res.gain_columns}
        feasible = res.feasible(self.cost, self.max_sat, self.max_rev)
        out["cost"] = robust_objective(C, self.obj, feasible)
        fam = self.sset.families
        if fam.stratify and res.labels is not None:  # the set's families decide
            from .strata import stratified_objective

            comb, _ = stratified_objective(
                C, res.labels, self.obj, fam, res.matrix("diverged_at") >= 0
            )
            out["cost"] = np.where(res.constraints_met(self.max_sat, self.max_rev), comb, np.inf)
        # how infeasible: the search ranks infeasible candidates by it (optimize.told)
        out["infeasible_share"] = (~np.isfinite(C)).mean(axis=1)
        return out


def concat_robust(parts: list[RobustResult], wall_time: float = 0.0) -> RobustResult:
    """One result of several evaluations of the same scenarios (candidates renumbered)."""
    first, offset, sims = parts[0], 0, []
    for r in parts:
        sims.append(np.asarray(r.columns["sim"]) + offset)
        offset += r.n
    cols = {k: np.concatenate([np.asarray(r.columns[k]) for r in parts]) for k in first.columns}
    cols["sim"] = np.concatenate(sims)
    return dataclasses.replace(
        first, n=offset, draws=np.concatenate([r.draws for r in parts]), columns=cols,
        wall_time=wall_time,
    )  # fmt: skip


def search_set(sset, spec: RunSpec, method: str, budget: int, *, population: int | None = None,
               **evaluator) -> tuple[RobustResult, Trace]:  # fmt: skip
    """``budget`` candidates of ``method``, each on S scenarios of ``sset``; the
    objective (``evaluator``: n_scenarios, objective, cost, …) is what the search minimises."""
    t0 = time.perf_counter()
    spec = _sized(spec, budget)
    ev = SetEvaluator(sset, spec, **evaluator)
    trace = optimise(
        method, search_space(spec.family, spec.p, spec.ranges), ev, budget,
        method_seed(spec.seed, spec.p, spec.family.stream, method),
        rows=lambda lo, hi: draw_rows(spec, lo, hi), population=population,
    )  # fmt: skip
    return concat_robust(ev.results, time.perf_counter() - t0), trace


def history_columns(trace: Trace, draw_columns: list[str], *, seed: int,
                    sims_per_candidate: int = 1, gain_columns: list[str] | None = None) -> dict:  # fmt: skip
    """The history table, the same for every method: method, seed, candidate, batch,
    simulations used so far, the draws, the gains, the cost and the best cost so far."""
    B = trace.draws.shape[0]
    cand = np.arange(B, dtype=np.int64)
    cols: dict = {
        "method": np.full(B, trace.method, dtype=object),
        "seed": np.full(B, seed, dtype=np.int64),
        "candidate": cand,
        "batch": np.asarray(trace.batch, dtype=np.int64),
        "n_sims": (cand + 1) * sims_per_candidate,
    }
    for j, c in enumerate(draw_columns):
        cols[c] = trace.draws[:, j]
    for g in gain_columns or []:
        cols[g] = np.asarray(trace.columns[g], dtype=float)
    cols["cost"] = np.asarray(trace.cost, dtype=float)
    cols["best_so_far"] = trace.best_so_far
    return cols


def history_meta(spec: RunSpec, method: str, budget: int, **more) -> dict:
    """What a history's metadata records: the run, the method, the box and the budget."""
    return {
        "controller": spec.controller, "p": spec.p, "v_law": spec.v_law, "seed": spec.seed,
        "method": method, "budget": budget, "draw_columns": spec.draw_columns,
        "ranges": {k: list(v) for k, v in spec.ranges.items()}, "config": spec.config.data,
        "scenario": spec.scenario.name, **more,
    }  # fmt: skip


def write_random_history(spec: RunSpec, table_path) -> Path:
    """The random search's history, from its finished results table (row group by row
    group: memory does not grow with n), beside it (:func:`~linterp.io.names.history_path`)."""
    gains = ["k", *(f"K{j + 1}" for j in range(spec.p))] if spec.controller == "li" else []
    return stream_history(
        table_path, spec.draw_columns, gains, history_meta(spec, "random", spec.n),
        history_path(table_path),
    )  # fmt: skip


def search_tables(spec: RunSpec, method: str, stem: Path, *, population: int | None = None,
                  progress=None) -> tuple[TuneResult, Trace, Path]:  # fmt: skip
    """Run ``method`` with the spec's n as the budget and write its two tables,
    ``{stem}.parquet`` (the candidates, as ``linterp tune`` writes them) and its history;
    returns the result, the trace and the table's path."""
    res, trace = search_single(spec, method, spec.n, population, progress=progress)
    res.extra.update(draw_columns=spec.draw_columns, draws=f"method {method}")
    hist = history_columns(trace, spec.draw_columns, seed=spec.seed,
                           gain_columns=res.param_columns)  # fmt: skip
    with staged_dir(stem.parent) as stage:  # both tables, or neither (a full disk)
        write_tune(res, stage, stem.name + ".parquet")
        write_history(hist, history_meta(spec, method, spec.n), history_path(stage / stem.name))
    return res, trace, stem.with_name(stem.name + ".parquet")
