"""``run_experiments``: what ``linterp experiment`` does, as a keyword-only function.

It validates everything (experiment name, controller labels, config, plant, output
directory, gains) before any simulation, then runs, writes the Parquet files and the
figure, and rewrites ``summary.md`` from every experiment file present in ``out``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from .._choices import DEFAULT_EXPERIMENT_CONFIG
from ..errors import LinterpError

__all__ = ["DEFAULT_EXPERIMENT_CONFIG", "run_experiments"]


def _experiment_names(name: str) -> list[str]:
    from ..scenario.sec5 import EXPERIMENTS

    names = list(EXPERIMENTS) if name == "all" else [name]
    if names[0] not in EXPERIMENTS:
        raise LinterpError(
            f"experiment NAME must be one of {', '.join(EXPERIMENTS)} or all; got {name!r}"
        )
    return names


def _config_sets(sets: list[str], gains: str | None, runs: int | None) -> list[str]:
    """The user's --set overrides plus those of --runs and of a gains file."""
    sets = list(sets)
    if gains is not None and Path(gains).suffix == ".toml":  # a file of [gains.C*] tables
        from .gains import gains_file_overrides

        sets += gains_file_overrides(gains)
    if runs is not None:
        sets.append(f"experiments.disturbance.runs={runs}")
    return sets


def run_experiments(
    *,
    name: str = "all",
    controllers: str = "C1,C2,C3,C4,C5",
    config: str | Path = DEFAULT_EXPERIMENT_CONFIG,
    out: str | Path = "results/experiments",
    plant: str | None = None,
    results: str | Path | None = None,
    runs: int | None = None,
    sets: Sequence[str] = (),
    gains: str | None = None,
    separate_circles: bool = False,
    log: Callable[[str], None] = print,
) -> Path:
    """Sec. 5 experiments ``name`` (square, disturbance, circles or all) for the labels
    ``controllers`` (C1..C3 = LI p = 0..2, C4 = VFO, C5 = Kanayama): one run per
    controller, the Figs. 4–6 layout and the summary table in ``out``. ``gains``:
    ``table1`` (the tune files of ``results``), ``robust`` (the best cvar:0.9 gains of
    RESULTS/robust), a directory of tune files, or a FILE.toml of [gains.C1]..[gains.C5]
    tables. ``log`` receives the lines the command prints. Returns ``out``."""
    from .._files import ensure_writable_dir
    from ..report.experiments import write_summary
    from ..scenario.config import load_config
    from ..scenario.sec5 import experiment_scenario
    from . import parse_controllers, resolve_specs

    names = _experiment_names(name)
    labels = parse_controllers(controllers)
    cfg = load_config(config, _config_sets(sets or [], gains, runs))
    results = None if results is None else Path(results)
    scenarios = {n: experiment_scenario(n, cfg, plant) for n in names}
    _check_results(results)
    if Path(out).exists() and not Path(out).is_dir():  # before --gains robust writes its files
        raise LinterpError(f"out '{out}' exists and is not a directory", param="out")
    if gains is not None and Path(gains).suffix != ".toml":  # which tuning (docs/robust-tuning.md)
        from .gains import check_robust_labels, gains_directory, robust_gains_set

        gains_set = robust_gains_set(results)
        if gains == "robust":
            check_robust_labels(labels, results, gains_set)
        results = gains_directory(gains, results, gains_set)
    specs = resolve_specs(cfg, labels, results)
    out_dir = ensure_writable_dir(out)
    for spec in specs:
        log(f"{spec.describe()}  [gains: {spec.source}]")
    # what differs from the configured run, named in the figures' titles
    variant = ", ".join(([f"plant {plant}"] if plant else []) + list(sets or []))
    for n in names:
        if n == "circles" and separate_circles:
            _run_separate_circles(scenarios[n], cfg, specs, out_dir, variant, log)
        else:
            _run_and_print(scenarios[n], specs, out_dir, variant, log)
    if any(n != "circles" or not separate_circles for n in names):
        log(f"wrote {write_summary(out_dir)}")
    return out_dir


def _run_separate_circles(base, cfg, specs, out_dir: Path, variant: str, log) -> None:
    from ..io.names import single_circle_dir
    from ..report.experiments import write_summary
    from .windows import single_circle_scenarios

    for r, scen in single_circle_scenarios(base, cfg):
        d = out_dir / single_circle_dir(r)
        d.mkdir(parents=True, exist_ok=True)
        _run_and_print(scen, specs, d, variant, log)
        log(f"wrote {write_summary(d, experiments=('circles',))}")


def _check_results(results: Path | None) -> None:
    if results is not None and not results.exists():  # asked for, so it must be there
        raise LinterpError(
            f"results '{results}' does not exist; leave `results` out to use the "
            "config's gains where no tuning file is found",
            param="results",
        )


def _run_and_print(scen, specs, out_dir, variant: str, log) -> None:
    from . import run_experiment

    res = run_experiment(scen, specs, out_dir, variant)
    rep = res["representative"]
    head = f"experiment {scen.name}: {scen.reference.name}, plant {scen.plant.name}"
    if rep is not None:
        head += f", {scen.disturbance.runs} seeds (files: seed {rep}; figure: all seeds)"
    log(head)
    for lab, r in res["results"].items():
        div = int(r.diverged.sum())
        m = r.metrics()
        log(
            f"  {lab}: mean C^Φ = {m['cost'].mean():.6g}  IAE = {m['iae'].mean():.6g} m·s"
            + (f"  diverged {div}/{r.batch}" if div else "")
        )
    log(f"  wrote {len(res['files'])} Parquet files and {res['figure']}")
