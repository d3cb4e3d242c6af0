"""``linterp benchmark``: every controller tuned on one scenario set and validated on the
same fresh scenarios of each test set; the paired matrix, the tuning table and the
leaderboard in ``--out``. A re-run with the same options resumes. docs/benchmark.md.

A thin command over :func:`linterp.api.benchmark.benchmark`, which it hands
:func:`linterp.report.leaderboard.write_leaderboard` (a layer above the api).
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ._app import DEFAULT_CONFIG, ConfigOpt
from ._options import (
    Backend,
    ChunkOpt,
    EvalBackendOpt,
    JobsOpt,
    Method,
    OverwriteOpt,
    QuietOpt,
    SchedulerOpt,
    SeedOpt,
)
from .tune import bars, run_guard, wall_time_line

__all__ = ["benchmark"]

Physics = Enum("Physics", {"none": "none", "mujoco": "mujoco"}, type=str)

_Train = Annotated[
    str,
    typer.Option("--train-set", help="Tune every controller on this set (name or TOML file)."),
]
_Test = Annotated[
    str,
    typer.Option(
        "--test-set", help="Validate on these sets, comma-separated (names or TOML files)."
    ),
]
_Controllers = Annotated[
    str,
    typer.Option(
        help="'all' or ids, comma-separated: li-pP[-ANTIWINDUP] (li-p0, li-p1-conditional …), "
        "vfo, kanayama, ramsete, ltvlqr, stanley, pursuit, rpp, ltvmpc, or a --plugin's family."
    ),
]
_Plugin = Annotated[
    list[str] | None,
    typer.Option(
        help="A Python module (name or .py file) imported first; it may register families in "
        "linterp.core.families.FAMILIES (repeatable)."
    ),
]
_Budget = Annotated[int, typer.Option(min=1, help="Candidates per controller (--method's budget).")]
_NScen = Annotated[int, typer.Option(min=1, help="Training scenarios S per candidate.")]
_NVal = Annotated[int, typer.Option(min=1, help="Fresh scenarios per test set (validation).")]
_VSeed = Annotated[
    int, typer.Option(min=0, help="Seed of the validation scenarios (the same for all).")
]
_Physics = Annotated[
    Physics, typer.Option(help="Validate on the MuJoCo plant as well (docs/mujoco.md).")
]
_PhysOpt = Annotated[
    list[str] | None,
    typer.Option(help="A MuJoCo plant parameter KEY=VALUE, e.g. timestep=0.005 (repeatable)."),
]
_Margin = Annotated[
    bool,
    typer.Option(
        "--margin/--no-margin",
        help="Probe each optimum's margin: up to 81 + 24·d candidates × S more (docs/benchmark.md).",
    ),
]
_Out = Annotated[Path, typer.Option(help="Directory of the benchmark (resumable).")]


def _physics_options(items: list[str] | None) -> dict:
    from ..errors import LinterpError
    from .robust import _plant_options

    try:
        return _plant_options(items)
    except LinterpError as exc:
        raise LinterpError(
            str(exc).replace("--plant-option", "--physics-option"), param="physics_option"
        ) from None


def benchmark(
    train_set: _Train,
    test_set: _Test,
    controllers: _Controllers = "all",
    plugin: _Plugin = None,
    method: Annotated[Method, typer.Option(help="Search method of every tuning.")] = Method.cmaes,
    budget: _Budget = 32,
    n_scenarios: _NScen = 16,
    n_validation: _NVal = 64,
    seed: SeedOpt = None,
    validation_seed: _VSeed = 0,
    objective: Annotated[str, typer.Option(help="mean, max, quantile:q or cvar:a.")] = "cvar:0.9",
    cost: Annotated[
        str,
        typer.Option(
            help="Per-scenario cost: reach, whole, iae, or window (the training set's window "
            "in tuning, each test set's own window in validation)."
        ),
    ] = "reach",
    reach_distance: Annotated[float, typer.Option(help="Reach distance, m.")] = 0.05,
    threshold: Annotated[float, typer.Option(help="Cost threshold of the bound.")] = 0.5,
    confidence: Annotated[float, typer.Option(help="Confidence of the bound.")] = 0.95,
    physics: _Physics = Physics.none,
    physics_option: _PhysOpt = None,
    margin: _Margin = False,
    config: ConfigOpt = DEFAULT_CONFIG,
    jobs: JobsOpt = 2,
    chunk_size: ChunkOpt = None,
    backend: EvalBackendOpt = Backend.loky,
    scheduler: SchedulerOpt = None,
    out: _Out = Path("results/benchmark"),
    overwrite: OverwriteOpt = False,
    quiet: QuietOpt = False,
):
    """Benchmark: every controller tuned alike, validated on the same fresh scenarios."""
    from ..api.benchmark import benchmark as run
    from ..report.leaderboard import write_leaderboard

    with run_guard():
        facts = run(train_set=train_set, test_sets=test_set, controllers=controllers,
                    plugins=plugin or (), method=method.value, budget=budget,
                    n_scenarios=n_scenarios, n_validation=n_validation, seed=seed,
                    validation_seed=validation_seed, objective=objective, cost=cost,
                    reach_distance=reach_distance, threshold=threshold, confidence=confidence,
                    physics=physics.value, physics_options=_physics_options(physics_option),
                    margin=margin, config=config, jobs=jobs, chunk_size=chunk_size,
                    backend=backend.value, scheduler=scheduler, out=out, overwrite=overwrite, progress=bars(quiet),
                    log=lambda s: typer.echo(s, err=True), leaderboard=write_leaderboard)  # fmt: skip
    typer.echo(_summary(facts))


def _lowest_median(g) -> tuple[str, float]:
    """The label with the lowest median cost (the 'higher' quantile: a cost of the sample)."""
    import numpy as np

    med = g.groupby("label")["cost"].apply(
        lambda c: float(np.quantile(c.to_numpy(dtype=float), 0.5, method="higher"))
    )
    med = med.sort_values(kind="stable")
    return str(med.index[0]), float(med.iloc[0])


def _summary(facts: dict) -> str:
    """The lowest median per test set and plant, the run's time and memory, the files."""
    lines = [
        f"benchmark: {len(facts['controllers'])} controllers trained on "
        f"'{facts['train_set']}', validated on {', '.join(facts['test_sets'])}"
    ]
    for (t, pl), g in facts["matrix"].groupby(["test_set", "plant"], sort=True):
        label, med = _lowest_median(g)
        lines.append(f"  {t} ({pl}): lowest median {label} {med:.4g}")
    lines.append(wall_time_line(facts["wall_time_s"]))
    mem = facts["peak_memory_mb"]
    lines.append(f"  peak memory {mem['self']:.0f} MB (workers {mem['children']:.0f} MB)")
    lines += [f"  wrote       {f}" for f in facts["files"]]
    return "\n".join(lines)
