"""``linterp tune --scenario-set …`` (robust tuning) and ``linterp validate`` (held-out).

Robust tuning draws the same candidate gains as ``linterp tune`` (same seed, same
streams) and simulates each of them on S scenarios of a scenario set; the tables go to
``OUT/tune_{set}_{controller}_p{p}[_{antiwindup}]_{matrix,candidates}.parquet``.
Validation runs one gain vector on fresh scenarios of the set's validation stream (never
used in tuning) and reports the cost distribution, the divergences and a Clopper–Pearson
bound on the probability that the cost exceeds a threshold. docs/robust-tuning.md.

The library parts are :mod:`linterp.scenario.sets`, :mod:`linterp.tuning.robust` and
:mod:`linterp.tuning.validation`; this module only parses, runs and prints.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from ..errors import LinterpError
from ._progress import progress_bar

__all__ = [
    "robust_tune",
    "validate",
    "peak_memory_mb",
    "ScenarioSetOpt",
    "NScenariosOpt",
    "ObjectiveOpt",
    "CostOpt",
    "ReachOpt",
    "AntiwindupOpt",
    "MaxSatOpt",
]

# the robust-tuning options of `tune`, declared once (cli/tune.py imports them)
ScenarioSetOpt = Annotated[
    str | None,
    typer.Option(
        "--scenario-set",
        help="Robust tuning: every candidate on --n-scenarios scenarios of this set "
        "(nominal, offset, robust or a TOML file; docs/robust-tuning.md).",
    ),
]
NScenariosOpt = Annotated[int, typer.Option(min=1, help="With --scenario-set: scenarios S.")]
ObjectiveOpt = Annotated[
    str, typer.Option(help="With --scenario-set: mean, max, quantile:q or cvar:a.")
]
CostOpt = Annotated[str, typer.Option(help="With --scenario-set: reach, whole or iae.")]
ReachOpt = Annotated[
    float, typer.Option(help="With --scenario-set: reach distance of the 'reach' cost, m.")
]
AntiwindupOpt = Annotated[
    str | None,
    typer.Option(help="With --scenario-set: none, conditional[:gate], clamp:b, backcalc[:K_aw]."),
]
MaxSatOpt = Annotated[
    float | None, typer.Option(help="With --scenario-set: bound on the mean saturated share.")
]


def peak_memory_mb() -> dict:
    """Peak resident memory (MB) of this process, and the largest of its worker processes:
    finished ones (rusage) and, on Linux, running ones (loky keeps its workers alive, and
    rusage counts a child only once it has been waited for)."""
    import resource  # POSIX only: imported on call, so the CLI itself imports anywhere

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


def _fmt_gains(row, cols) -> str:
    return ", ".join(f"{c}={row[c]:.5g}" for c in cols)


def _check_robust_run(overrides: dict, resume: bool, n_scenarios: int) -> None:
    from ..tuning.plan import check_count

    check_count("n_scenarios", n_scenarios)
    if resume or overrides.get("backend") == "dask":
        raise LinterpError(
            "scenario_set runs on loky, threads or sequential, without `resume`",
            param="scenario_set",
        )


def robust_tune(ps, cfg, overrides: dict, *, scenario_set, resume, n_scenarios, objective, cost,
                reach_distance, antiwindup, max_saturated_share, out, method="random",
                pair=False, overwrite=False, show=False):  # fmt: skip
    """The ``tune --scenario-set`` path: candidates × scenarios per p, three tables per p.

    ``overrides`` are ``tune``'s run options (n, seed, v_law, controller, jobs,
    chunk_size, backend), resolved per p by :func:`~linterp.tuning.spec.resolve_run`;
    n is the search's budget of candidates (``method``: docs/optimisers.md).
    """
    from .._files import ensure_writable_dir
    from ..scenario.sets import load_scenario_set
    from ..tuning.robust import (
        check_run,
        check_scenario_memory,
        cost_column,
        parse_antiwindup,
        parse_objective,
    )
    from ..tuning.spec import resolve_run

    _check_robust_run(overrides, resume, n_scenarios)
    sset = load_scenario_set(scenario_set)
    obj = parse_objective(objective)
    cost_column(cost)
    options, tag = parse_antiwindup(antiwindup)
    specs = [resolve_run(cfg, p, **overrides) for p in ps]
    check_run(specs[0].jobs, specs[0].backend, overrides.get("chunk_size"), reach_distance)
    if options and specs[0].controller != "li":
        raise LinterpError(
            f"antiwindup applies to the li controller only; got `controller` {specs[0].controller}",
            param="antiwindup",
        )
    for spec in specs:  # before the output directory is made (evaluate checks it again)
        check_scenario_memory(sset, spec.n, n_scenarios)
    out_dir = ensure_writable_dir(out)
    evaluator = dict(n_scenarios=n_scenarios, objective=objective, cost=cost,
                     reach_distance=reach_distance, options=options,
                     max_saturated_share=max_saturated_share,
                     chunk_size=overrides.get("chunk_size"))  # fmt: skip
    from ..io.results import check_new_files

    stems = [out_dir / _robust_stem(sset, spec, method, pair, tag) for spec in specs]
    check_new_files([f"{s}_{x}.parquet" for s in stems for x in ("matrix", "candidates", "history")],
                    overwrite=overwrite)  # fmt: skip
    for spec, stem in zip(specs, stems, strict=True):
        with progress_bar(show, f"p={spec.p} {method}", spec.n, "candidates") as bar:
            _robust_one(sset, spec, method, pair, evaluator | {"progress": bar}, obj,
                        antiwindup, stem)  # fmt: skip


def _robust_stem(sset, spec, method: str, pair: bool, tag: str) -> Path:
    suffix = ("" if method == "random" else f"_{method}") + ("_pair" if pair else "")
    return Path(f"tune_{sset.name}_{spec.controller}_p{spec.p}{tag}{suffix}")


def _robust_one(sset, spec, method, pair, evaluator, obj, antiwindup, stem: Path) -> None:
    from ..tuning.search import history_columns, search_set
    from .search import history_meta

    res, trace = search_set(sset, spec, method, spec.n, **evaluator)
    meta = {
        "controller": spec.controller, "p": spec.p, "v_law": spec.v_law, "config": spec.config.data,
        "seed": spec.seed, "n": spec.n, "n_scenarios": res.n_scenarios, "scenario_set": sset.name,
        "set_source": sset.source, "stream": res.stream, "objective": obj.label,
        "cost": evaluator["cost"], "reach_distance": evaluator["reach_distance"],
        "antiwindup": antiwindup or "none", "antiwindup_options": evaluator["options"],
        "max_saturated_share": evaluator["max_saturated_share"], "method": method,
        "wall_time_s": round(res.wall_time, 3), "peak_memory_mb": peak_memory_mb(),
        "jobs": spec.jobs, "backend": spec.backend, "draw_columns": res.draw_columns,
        "gain_columns": res.gain_columns,
    }  # fmt: skip
    _write_tables(res, obj, meta, stem)
    hist = history_columns(trace, spec.draw_columns, seed=spec.seed,
                           sims_per_candidate=res.n_scenarios, gain_columns=res.gain_columns)  # fmt: skip
    from ..io.results import write_history

    hmeta = history_meta(spec, method, spec.n, scenario_set=sset.name, objective=obj.label,
                         cost=evaluator["cost"], n_scenarios=res.n_scenarios)  # fmt: skip
    write_history(hist, hmeta, stem.with_name(stem.name + "_history.parquet"))


def _write_tables(res, obj, meta: dict, stem: Path) -> None:
    from ..io.results import write_frame
    from ..tuning.robust import cost_column, robust_objective

    agg = res.aggregates(meta["cost"], meta["max_saturated_share"])
    if obj.label in agg:
        agg["objective"] = agg[obj.label]
    else:
        C = res.matrix(cost_column(meta["cost"]))
        agg["objective"] = robust_objective(C, obj, agg["feasible"].to_numpy())
    write_frame(res.long_frame(), meta, stem.with_name(stem.name + "_matrix.parquet"))
    path = write_frame(agg, meta, stem.with_name(stem.name + "_candidates.parquet"))
    typer.echo(_tune_summary(res, agg, obj.label, meta, path))


def _tune_summary(res, agg, objective, meta, path) -> str:
    lines = [
        f"tune {res.controller} p={res.p} on scenario set '{res.set_name}': n={res.n} × S={res.n_scenarios} "
        f"(seed {res.seed}), cost {meta['cost']}, objective {objective}, anti-windup {meta['antiwindup']}",
        f"  feasible    {int(agg['feasible'].sum())}/{res.n}",
    ]
    for name in dict.fromkeys([objective, "mean", "cvar:0.9", "max"]):
        col = agg["objective"] if name == objective else agg[name]
        if not np.isfinite(col).any():
            lines.append(f"  best {name:<10} none feasible")
            continue
        b = int(np.argmin(col.to_numpy()))
        row = agg.iloc[b]
        lines.append(
            f"  best {name:<10} {col.iloc[b]:.6g}  (sim {b}; {_fmt_gains(row, res.gain_columns)})"
        )
    mem = meta["peak_memory_mb"]
    lines.append(
        f"  wall time   {res.wall_time:.1f} s; peak memory {mem['self']:.0f} MB (workers {mem['children']:.0f} MB)"
    )
    lines.append(f"  wrote       {path} (and _matrix.parquet)")
    return "\n".join(lines)


def _check_validate(sim, best, seed, cost, confidence, threshold) -> None:
    """Every option of ``validate`` checked before any work or file."""
    from ..tuning.robust import cost_column, exceedance_bound

    if sim is not None and best:
        raise LinterpError("give either `sim` N or `best`, not both", param="sim")
    if seed < 0:
        raise LinterpError(f"seed must be an integer >= 0; got {seed}", param="seed")
    cost_column(cost)
    exceedance_bound(0, 1, confidence)  # checks the range
    if not np.isfinite(threshold) or threshold < 0:
        raise LinterpError(f"threshold must be a number >= 0; got {threshold}", param="threshold")


def _validate_text(s: dict, path: Path) -> str:
    return (
        f"validate {s['label']} ({s['controller']} p={s['p']}, {s['row']}; "
        f"{', '.join(f'{k}={v:.5g}' for k, v in s['gains'].items())})\n"
        f"  {s['n_scenarios']} fresh scenarios of '{s['scenario_set']}' (seed {s['seed']}, validation stream), cost {s['cost']}\n"
        f"  diverged {s['diverged']}   infinite cost {s['infinite_cost']}   median {s['median']:.4g}   "
        f"95th percentile {s['p95']:.4g}   max {s['max']:.4g}\n"
        f"  P(cost > {s['threshold']:g}): {s['exceedances']}/{s['n_scenarios']} = {s['exceedance_rate']:.4g}, "
        f"upper bound {s['exceedance_upper_bound']:.4g} at confidence {s['confidence']:g} (Clopper-Pearson)\n"
        f"  wrote {path} and .parquet"
    )  # fmt: skip


def validate(
    gains: Annotated[
        Path,
        typer.Option(
            help="A tuning table: tune_li_lsq_p*.parquet or a robust *_candidates.parquet."
        ),
    ],
    scenario_set: Annotated[
        str, typer.Option("--scenario-set", help="nominal, offset, robust or a TOML file.")
    ],
    sim: Annotated[
        int | None, typer.Option(help="Row (sim) of the gains file; default --best.")
    ] = None,
    best: Annotated[bool, typer.Option("--best", help="The best row (default).")] = False,
    n_scenarios: Annotated[
        int, typer.Option(min=1, help="Fresh scenarios (validation stream).")
    ] = 1000,
    seed: Annotated[int, typer.Option(help="Seed of the validation scenarios.")] = 0,
    cost: Annotated[str, typer.Option(help="Per-scenario cost: reach, whole or iae.")] = "reach",
    reach_distance: Annotated[
        float, typer.Option(help="Reach distance of the 'reach' cost, m.")
    ] = 0.05,
    threshold: Annotated[float, typer.Option(help="Cost threshold of the exceedance bound.")] = 0.5,
    confidence: Annotated[
        float, typer.Option(help="Confidence of the one-sided bound, in (0.5, 1).")
    ] = 0.95,
    label: Annotated[str | None, typer.Option(help="Name of the output files.")] = None,
    out: Annotated[Path, typer.Option(help="Directory for validate_{label}.parquet/.json.")] = Path(
        "results/robust"
    ),
):
    """Held-out validation of tuned gains on fresh scenarios of a scenario set."""
    from ..io.results import write_validation
    from ..tuning.validation import validate_gains

    _check_validate(sim, best, seed, cost, confidence, threshold)
    summary, table = validate_gains(gains, sim, scenario_set, n_scenarios, seed, cost,
                                    reach_distance, threshold, confidence, label, out)  # fmt: skip
    typer.echo(_validate_text(summary, write_validation(summary, table, out)))
