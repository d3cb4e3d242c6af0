"""The robust tuning workflow: candidates × scenarios per p, and its three tables.

Robust tuning draws the same candidate gains as ``linterp tune`` (same seed, same
streams) or lets a search method propose them (:mod:`linterp.tuning.optimize`), and
simulates each of them on S scenarios of a scenario set (:mod:`linterp.tuning.robust`).
Per p it writes, under the stem of :func:`~linterp.io.names.robust_stem`:

* ``…_matrix.parquet`` — one row per candidate and scenario (the per-scenario costs);
* ``…_candidates.parquet`` — one row per candidate: gains, feasibility, the objectives;
* ``…_history.parquet`` — the search's history, as every search method writes it.

All three carry the run's metadata (:func:`robust_meta`). docs/robust-tuning.md.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import staged_dir
from .._version import __version__
from ..io.names import robust_table
from ..io.results import write_frame, write_history
from .objectives import Objective, cost_column, robust_objective
from .search import history_columns, history_meta, search_set
from .spec import RunSpec

__all__ = ["RobustRun", "check_robust_run", "peak_memory_mb", "robust_meta", "run_robust"]


def peak_memory_mb() -> dict:
    """Peak resident memory (MB) of this process, and the largest of its worker processes:
    finished ones (rusage) and, on Linux, running ones (loky keeps its workers alive, and
    rusage counts a child only once it has been waited for)."""
    import resource  # POSIX only: imported on call, so the package imports anywhere

    scale = 1 / 1024 if sys.platform != "darwin" else 1 / 2**20
    finished = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * scale
    return {
        "self": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale, 1),
        "children": round(max(finished, _running_children_peak_mb()), 1),
    }


def _running_children_peak_mb() -> float:
    peak = 0.0
    for task in Path("/proc/self/task").glob("*"):  # absent off Linux: 0
        try:
            kids = (task / "children").read_text().split()
        except OSError:
            continue
        for pid in kids:
            try:
                status = Path(f"/proc/{pid}/status").read_text()
            except OSError:  # it ended meanwhile
                continue
            for line in status.splitlines():
                if line.startswith("VmHWM:"):
                    peak = max(peak, int(line.split()[1]) / 1024)
    return peak


def check_robust_run(backend: str, n_scenarios: int, scheduler: str | None = None) -> None:
    """The scenarios per candidate; ``dask`` needs a ``scheduler`` (a robust run has no
    checkpoints: a stopped run starts again)."""
    from .plan import check_count
    from .robust import check_run

    check_count("n_scenarios", n_scenarios)
    if backend == "dask":
        check_run(1, backend, None, 1.0, scheduler)


@dataclass
class RobustRun:
    """One p of a robust tuning run: the result, its candidates table and what was written."""

    result: object  # a RobustResult
    candidates: object  # the per-candidate DataFrame
    meta: dict
    objective: str
    path: Path  # the candidates table; its _matrix and _history beside it


def robust_meta(sset, spec: RunSpec, res, obj: Objective, evaluator: dict, antiwindup,
                method: str) -> dict:  # fmt: skip
    """The metadata of a robust run's tables: the run, the set, the objective, how it ran."""
    return {
        "controller": spec.controller, "p": spec.p, "v_law": spec.v_law, "config": spec.config.data,
        "seed": spec.seed, "n": spec.n, "n_scenarios": res.n_scenarios, "scenario_set": sset.name,
        "set_source": sset.source, "stream": res.stream, "objective": obj.label,
        "cost": evaluator["cost"], "reach_distance": evaluator["reach_distance"],
        "antiwindup": antiwindup or "none", "antiwindup_options": evaluator["options"],
        "max_saturated_share": evaluator["max_saturated_share"], "method": method,
        "max_reversing_share": evaluator.get("max_reversing_share"),
        "window": res.meta.get("window", "reach"),
        "wall_time_s": round(res.wall_time, 3), "peak_memory_mb": peak_memory_mb(),
        "jobs": spec.jobs, "backend": spec.backend, "draw_columns": res.draw_columns,
        "gain_columns": res.gain_columns, "version": __version__,
    }  # fmt: skip


def _candidates(res, obj: Objective, meta: dict, families=None):
    """The per-candidate table with the run's objective as its ``objective`` column;
    with ``families`` that stratify (:mod:`linterp.tuning.strata`), the objective is the
    stratified one and every family's value is a column ``family:NAME``."""
    max_rev = meta.get("max_reversing_share")
    agg = res.aggregates(meta["cost"], meta["max_saturated_share"], max_rev)
    if families is not None and families.stratify and res.labels is not None:
        from .strata import stratified_objective

        C = res.matrix(cost_column(meta["cost"]))
        div = res.matrix("diverged_at") >= 0
        comb, per = stratified_objective(C, res.labels, obj, families, div)
        ok = res.constraints_met(
            meta["max_saturated_share"], max_rev
        )  # the families decide finiteness
        agg["objective"] = np.where(ok, comb, np.inf)
        agg["feasible"] = np.isfinite(agg["objective"].to_numpy())
        for f, v in per.items():
            agg[f"family:{f}"] = v
    elif obj.label in agg:
        agg["objective"] = agg[obj.label]
    else:
        C = res.matrix(cost_column(meta["cost"]))
        agg["objective"] = robust_objective(C, obj, agg["feasible"].to_numpy())
    return agg


def _families_meta(sset, res) -> dict:
    """The set's families as the tables' metadata records them."""
    fam = sset.families
    labels = [] if res.labels is None else [str(x) for x in res.labels]
    return {"by": fam.by, "aggregate": fam.aggregate, "weights": dict(fam.weights),
            "unpassable": list(fam.unpassable), "stratify": fam.stratify,
            "labels": labels}  # fmt: skip


def run_robust(sset, spec: RunSpec, method: str, evaluator: dict, obj: Objective, antiwindup,
               stem: Path) -> RobustRun:  # fmt: skip
    """``method`` with the spec's n as the budget, every candidate on the set's first
    ``n_scenarios`` scenarios (``evaluator``: :class:`~linterp.tuning.search.
    SetEvaluator`'s options); writes the three tables of ``stem``."""
    res, trace = search_set(sset, spec, method, spec.n, **evaluator)
    meta = robust_meta(sset, spec, res, obj, evaluator, antiwindup, method)
    meta["families"] = _families_meta(sset, res)
    agg = _candidates(res, obj, meta, sset.families)
    hist = history_columns(trace, spec.draw_columns, seed=spec.seed,
                           sims_per_candidate=res.n_scenarios, gain_columns=res.gain_columns)  # fmt: skip
    hmeta = history_meta(spec, method, spec.n, scenario_set=sset.name, objective=obj.label,
                         cost=evaluator["cost"], n_scenarios=res.n_scenarios)  # fmt: skip
    with staged_dir(stem.parent) as stage:  # the three tables, or none of them
        staged = stage / stem.name
        write_frame(res.long_frame(), meta, robust_table(staged, "matrix"))
        write_frame(agg, meta, robust_table(staged, "candidates"))
        write_history(hist, hmeta, robust_table(staged, "history"))
    return RobustRun(res, agg, meta, obj.label, robust_table(stem, "candidates"))
