"""``linterp robust`` (gains tuned on a scenario set) and ``linterp validate`` (held-out).

Robust tuning draws the same candidate gains as ``linterp tune`` (same seed, same
streams), or lets ``--method`` propose them, and simulates each of them on S scenarios of
a scenario set; three tables per p go to ``OUT/tune_{set}_{controller}_p{p}[_{antiwindup}]
[_{method}][_pair]_{matrix,candidates,history}.parquet``. Validation runs one gain vector
on fresh scenarios of the set's validation stream (never used in tuning) and reports the
cost distribution, the divergences and a Clopper–Pearson bound on the probability that
the cost exceeds a threshold. docs/robust-tuning.md.

Thin commands over :func:`linterp.api.robust_tune` and :func:`linterp.api.validate`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt
from ._options import (
    Backend,
    ChunkOpt,
    ControllerOpt,
    EvalBackendOpt,
    JobsOpt,
    Method,
    OverwriteOpt,
    PairOpt,
    POpt,
    QuietOpt,
    RootsOpt,
    SchedulerOpt,
    SeedOpt,
    VLawOpt,
    value,
)
from .tune import bars, echo_early, run_guard, wall_time_line

__all__ = ["robust", "validate"]


def _fmt_gains(row, cols) -> str:
    return ", ".join(f"{c}={row[c]:.5g}" for c in cols)


def robust_header(spec, scenario_set: str, n_scenarios: int, cost: str, objective: str,
                  antiwindup: str | None) -> str:  # fmt: skip
    """The run's line, printed as it starts: controller, p, set, n × S, seed, cost."""
    return (
        f"robust {spec.controller} p={spec.p} on scenario set '{scenario_set}': n={spec.n} × "
        f"S={n_scenarios} (seed {spec.seed}), cost {cost}, objective {objective}, anti-windup "
        f"{antiwindup or 'none'}, jobs={spec.jobs} ({spec.backend})"
    )


def _family_lines(agg, meta) -> list[str]:
    """The best candidate's objective per family, when the set stratifies (unpassable
    families marked: they never enter the objective)."""
    import numpy as np

    cols = [c for c in agg.columns if str(c).startswith("family:")]
    obj = agg["objective"].to_numpy()
    if not cols or not np.isfinite(obj).any():
        return []
    b = int(np.argmin(obj))
    unpass = set((meta.get("families") or {}).get("unpassable", []))
    out = [
        f"  families    {meta['families']['aggregate']} of the per-family values (best, sim {b}):"
    ]
    for c in cols:
        name = c.split(":", 1)[1]
        mark = "  (unpassable)" if name in unpass else ""
        out.append(f"    {name:<28} {agg[c].iloc[b]:.6g}{mark}")
    return out


def robust_summary(run) -> str:
    """The lines printed for a finished p of robust tuning."""
    import numpy as np

    res, agg, meta, objective = run.result, run.candidates, run.meta, run.objective
    lines = [f"  feasible    {int(agg['feasible'].sum())}/{res.n}"]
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
    lines += _family_lines(agg, meta)
    mem = meta["peak_memory_mb"]
    lines.append(wall_time_line(res.wall_time))
    lines.append(f"  peak memory {mem['self']:.0f} MB (workers {mem['children']:.0f} MB)")
    lines.append(f"  wrote       {run.path} (and _matrix.parquet, _history.parquet)")
    return "\n".join(lines)


_Set = Annotated[
    str,
    typer.Option(
        "--scenario-set",
        help="Every candidate on --n-scenarios scenarios of this set (a packaged set: nominal, "
        "offset, robust, approach, mismatch, limits, noise-delay, robust-v1; or a TOML file; "
        "docs/scenario-sets.md).",
    ),
]
_N = Annotated[
    int | None,
    typer.Option(min=1, help="Candidates per p, the budget of --method (config: tuning.n)."),
]
_NScenarios = Annotated[int, typer.Option(min=1, help="Scenarios S per candidate.")]
_Objective = Annotated[str, typer.Option(help="mean, max, quantile:q or cvar:a.")]
_Cost = Annotated[
    str, typer.Option(help="Per-scenario cost: reach, whole, iae or window (--window).")
]
_Reach = Annotated[float, typer.Option(help="Reach distance of the 'reach' cost, m.")]
_Antiwindup = Annotated[
    str | None,
    typer.Option(help="LI anti-windup: none, conditional[:gate], clamp:b, backcalc[:K_aw]."),
]
_MaxSat = Annotated[float | None, typer.Option(help="Bound on the mean saturated share.")]
_MaxRev = Annotated[
    float | None,
    typer.Option(min=0.0, max=1.0, help="Bound on each scenario's share of samples with V < 0."),
]
_Window = Annotated[
    str | None,
    typer.Option(
        help="Named window of --cost window: reach, whole or late:t1:t2 (default: the set's)."
    ),
]
_Method = Annotated[
    Method,
    typer.Option(help="Search method: the paper's random draws, sobol, cmaes or tpe."),
]
_Out = Annotated[Path, typer.Option(help="Directory for the three tables per p.")]


def robust(
    p: POpt,
    scenario_set: _Set,
    n: _N = None,
    n_scenarios: _NScenarios = 32,
    objective: _Objective = "cvar:0.9",
    cost: _Cost = "reach",
    reach_distance: _Reach = 0.05,
    antiwindup: _Antiwindup = None,
    max_saturated_share: _MaxSat = None,
    max_reversing_share: _MaxRev = None,
    window: _Window = None,
    method: _Method = Method.random,
    roots: RootsOpt = None,
    complex_pair: PairOpt = False,
    seed: SeedOpt = None,
    jobs: JobsOpt = 2,
    config: ConfigOpt = DEFAULT_CONFIG,
    out: _Out = Path("results/robust"),
    v_law: VLawOpt = None,
    chunk_size: ChunkOpt = None,
    backend: EvalBackendOpt = Backend.loky,
    scheduler: SchedulerOpt = None,
    controller: ControllerOpt = None,
    sets: SetOpt = None,
    quiet: QuietOpt = False,
    overwrite: OverwriteOpt = False,
):
    """Robust tuning: every candidate on S scenarios of a scenario set, three tables per p."""
    from ..api import robust_tune

    with run_guard():  # a failed chunk: one line, as in tune
        robust_tune(p=p, scenario_set=scenario_set, n=n, n_scenarios=n_scenarios,
                    objective=objective, cost=cost, reach_distance=reach_distance,
                    antiwindup=antiwindup, max_saturated_share=max_saturated_share,
                    max_reversing_share=max_reversing_share, window=window,
                    method=method.value, roots=value(roots), complex_pair=complex_pair,
                    seed=seed, config=config, sets=sets or (), out=out, v_law=value(v_law),
                    controller=value(controller), jobs=jobs, chunk_size=chunk_size,
                    backend=backend.value, scheduler=scheduler, overwrite=overwrite, progress=bars(quiet),
                    on_result=lambda r: typer.echo(robust_summary(r)),
                    on_start=lambda spec: echo_early(robust_header(
                        spec, scenario_set, n_scenarios, cost, objective, antiwindup)))  # fmt: skip


def _plant_options(items: list[str] | None) -> dict:
    """KEY=VALUE pairs: numbers, except the cone's name; nthread an integer."""
    from ..errors import LinterpError

    out: dict = {}
    for item in items or []:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise LinterpError(
                f"--plant-option must be KEY=VALUE; got {item!r}", param="plant-option"
            )
        try:
            out[key] = text if key == "cone" else int(text) if key == "nthread" else float(text)
        except ValueError:
            raise LinterpError(
                f"--plant-option {key} must be a number; got {text!r}", param="plant-option"
            ) from None
    return out


def _validate_text(s: dict, path: Path) -> str:
    return (
        f"validate {s['label']} ({s['controller']} p={s['p']}, {s['row']}; "
        f"{', '.join(f'{k}={v:.5g}' for k, v in s['gains'].items())})\n"
        f"  {s['n_scenarios']} fresh scenarios of '{s['scenario_set']}' (seed {s['seed']}, validation stream), cost {s['cost']}"
        f"{', plant mujoco' if s.get('plant') == 'mujoco' else ''}\n"
        f"  diverged {s['diverged']}   infinite cost {s['infinite_cost']}   median {s['median']:.4g}   "
        f"95th percentile {s['p95']:.4g}   max {s['max']:.4g}\n"
        f"  P(cost > {s['threshold']:g}): {s['exceedances']}/{s['n_scenarios']} = {s['exceedance_rate']:.4g}, "
        f"upper bound {s['exceedance_upper_bound']:.4g} at confidence {s['confidence']:g} (Clopper-Pearson)\n"
        f"{_validate_families(s)}"
        f"  wrote {path} and .parquet"
    )  # fmt: skip


def _validate_families(s: dict) -> str:
    """One line per family: n, median, CVaR_0.9, never finite (unpassable marked)."""
    rows = s.get("families") or []
    if len(rows) < 2:
        return ""
    out = ["  per family (median / cvar:0.9 / never finite):"]
    for r in rows:
        mark = "  (unpassable)" if r["unpassable"] else ""
        out.append(
            f"    {r['family']:<28} n={r['n']:<4} {r['quantile:0.5']:.4g} / {r['cvar:0.9']:.4g} / {r['infinite']}{mark}"
        )
    return "\n".join(out) + "\n"


# validate's options for its figure and its plant, declared once here
WorstOption = Annotated[
    int | None, typer.Option(min=1, help="With --plot: how many worst scenarios (default 6).")
]
PlotOption = Annotated[
    Path | None,
    typer.Option(help="Draw the --worst scenarios: path, family, start, plant (.png/.svg/.pdf)."),
]
PlantOption = Annotated[
    str, typer.Option(help="Validation plant: pioneer (the set's) or mujoco (docs/mujoco.md).")
]
PlantOptionOption = Annotated[
    list[str] | None,
    typer.Option(help="A MuJoCo plant parameter KEY=VALUE, e.g. timestep=0.005 (repeatable)."),
]


def validate(
    gains: Annotated[
        Path,
        typer.Option(
            help="A tuning table: tune_li_lsq_p*.parquet or a robust *_candidates.parquet."
        ),
    ],
    scenario_set: Annotated[
        str,
        typer.Option(
            "--scenario-set", help="A packaged set (nominal, offset, robust, …) or a TOML file."
        ),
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
    worst: WorstOption = None,
    plot: PlotOption = None,
    plant: PlantOption = "pioneer",
    plant_option: PlantOptionOption = None,
):
    """Held-out validation of tuned gains on fresh scenarios of a scenario set."""
    from ..api import validate as run

    if worst is not None or plot is not None:
        from .replay import check_worst

        check_worst(worst, plot)
    summary, path = run(gains=gains, scenario_set=scenario_set, sim=sim, best=best,
                        n_scenarios=n_scenarios, seed=seed, cost=cost,
                        reach_distance=reach_distance, threshold=threshold,
                        confidence=confidence, label=label, out=out, plant=plant,
                        plant_options=_plant_options(plant_option))  # fmt: skip
    typer.echo(_validate_text(summary, path))
    if plot is not None:
        from .replay import plot_worst

        plot_worst(summary, scenario_set, path.with_suffix(".parquet"), worst or 6, plot)
