"""``robust_tune`` (gains tuned on a scenario set) and ``validate`` (held-out scenarios)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from ._common import DEFAULT_CONFIG, bar, config_of, ps_of
from .tuning import pair_family, root_box

__all__ = ["robust_tune", "validate"]


def robust_tune(
    *,
    p,
    scenario_set: str,
    n: int | None = None,
    n_scenarios: int = 32,
    objective: str = "cvar:0.9",
    cost: str = "reach",
    reach_distance: float = 0.05,
    antiwindup: str | None = None,
    max_saturated_share: float | None = None,
    max_reversing_share: float | None = None,
    window: str | None = None,
    method: str = "random",
    roots: str | None = None,
    complex_pair: bool = False,
    seed: int | None = None,
    config=DEFAULT_CONFIG,
    sets: Sequence[str] = (),
    out: str | Path = "results/robust",
    v_law: str | None = None,
    controller=None,
    jobs: int = 2,
    chunk_size: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    overwrite: bool = False,
    progress=None,
    on_result: Callable | None = None,
    on_start: Callable | None = None,
) -> list:
    """Robust tuning (docs/robust-tuning.md): n candidates per p (``method``'s budget;
    :func:`~linterp.api.tune`'s draws for ``random``) on the first ``n_scenarios`` of
    ``scenario_set``, ranked by ``objective`` (mean, max, quantile:q, cvar:a) of the
    per-scenario ``cost`` (reach, whole, iae, window: on ``window``, default the set's);
    the other options as for ``linterp robust``. Three tables per p in ``out``
    (:func:`~linterp.io.names.robust_stem`); one RobustRun per p is returned;
    ``on_start(spec)`` hears each p's run before it starts; ``backend`` ``dask`` runs the
    candidates' blocks on the cluster whose scheduler is ``scheduler`` (tcp://HOST:PORT),
    with the same results as on the local backends."""
    ps = ps_of(p)
    _check_share(max_saturated_share)
    cfg = config_of(config, sets, root_box(roots))
    sset, obj, options = _checked_set(scenario_set, objective, cost, antiwindup, n_scenarios,
                                      backend, scheduler)  # fmt: skip
    specs = _robust_specs(cfg, ps, sset, n_scenarios, n=n, seed=seed, v_law=v_law, jobs=jobs,
                          backend=backend, scheduler=scheduler,
                          controller=pair_family(controller, complex_pair), chunk_size=chunk_size,
                          reach_distance=reach_distance, options=options)  # fmt: skip
    evaluator = dict(n_scenarios=n_scenarios, objective=objective, cost=cost,
                     reach_distance=reach_distance, options=options,
                     window=tuning_window(window or sset.window), chunk_size=chunk_size,
                     max_saturated_share=max_saturated_share,
                     max_reversing_share=max_reversing_share)  # fmt: skip
    return _in_out(out, sset, specs, (method, evaluator, obj, antiwindup, complex_pair),
                   overwrite, progress, on_result, on_start)  # fmt: skip


def _in_out(out, sset, specs, run, overwrite, progress, on_result, on_start) -> list:
    """Every p's run into ``out``, created for it (and removed again if a run that fails
    at once leaves it empty), under one lock from the check of existing tables to the
    last write."""
    from .._files import ensure_writable_dir, locked_dir, removed_if_left_empty

    method, evaluator, obj, antiwindup, complex_pair = run
    with removed_if_left_empty(out):
        out_dir = ensure_writable_dir(out)
        with locked_dir(out_dir, "out", "another 'linterp robust'"):
            stems = _stems(out_dir, sset, specs, antiwindup, method, complex_pair, overwrite)
            return _run_each(sset, specs, stems, method, evaluator, obj, antiwindup, progress,
                             on_result, on_start)  # fmt: skip


def _run_each(sset, specs, stems, method, evaluator, obj, antiwindup, progress, on_result,
              on_start):  # fmt: skip
    """:func:`~linterp.tuning.robust_tune.run_robust` for each p, one progress bar each."""
    from ..tuning.robust_tune import run_robust

    runs = []
    for spec, stem in zip(specs, stems, strict=True):
        _ = on_start is not None and on_start(spec)  # the run's line, before its work
        with bar(progress, f"p={spec.p} {method}", spec.n, "candidates") as update:
            ev = evaluator | {"progress": update}
            runs.append(run_robust(sset, spec, method, ev, obj, antiwindup, stem))
        if on_result is not None:
            on_result(runs[-1])
    return runs


def tuning_window(text: str):
    """The named window of a tuning run: reach, whole or late:t1:t2 (common needs a
    comparison of controllers, so it is for evaluation only)."""
    from ..errors import LinterpError
    from ..scenario.windows import parse_window

    w = parse_window(text)
    if w.kind == "common":
        raise LinterpError(
            "window must be reach, whole or late:t1:t2 for tuning; common needs a comparison "
            "of controllers (linterp.api.evaluation)",
            param="window",
        )
    return w


def _check_share(share) -> None:
    """``max_saturated_share`` is a share of the samples: a number in [0, 1] (NaN fails
    the range test), or None."""
    from ..errors import LinterpError

    if share is None:
        return
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0 <= share <= 1:
        raise LinterpError(
            f"max_saturated_share must be a number in [0, 1]; got {share!r}",
            param="max_saturated_share",
        )


def _stems(out_dir, sset, specs, antiwindup, method, pair, overwrite) -> list[Path]:
    """The stems of every p's three tables, none of which may exist without ``overwrite``."""
    from ..io.names import ROBUST_TABLES, robust_stem, robust_table
    from ..io.results import check_new_files

    stems = [out_dir / robust_stem(sset.name, s.controller, s.p, antiwindup, method, pair)
             for s in specs]  # fmt: skip
    check_new_files([robust_table(s, t) for s in stems for t in ROBUST_TABLES], overwrite=overwrite)
    return stems


def _checked_set(scenario_set, objective, cost, antiwindup, n_scenarios, backend,
                 scheduler=None):  # fmt: skip
    """(scenario set, objective, anti-windup options), each checked before any work."""
    from ..scenario.sets import load_scenario_set
    from ..tuning.objectives import cost_column, parse_objective
    from ..tuning.robust import antiwindup_for_set
    from ..tuning.robust_tune import check_robust_run

    check_robust_run(backend, n_scenarios, scheduler)
    sset = load_scenario_set(scenario_set)
    obj = parse_objective(objective)
    cost_column(cost)
    options, _ = antiwindup_for_set(sset, antiwindup)
    return sset, obj, options


def _robust_specs(cfg, ps, sset, n_scenarios, *, reach_distance, options, **over):
    """The run specs of robust tuning, with its split, anti-windup and memory checked."""
    from ..errors import LinterpError
    from ..tuning.robust import check_run, check_scenario_memory
    from ..tuning.spec import resolve_run

    specs = [resolve_run(cfg, p, **over) for p in ps]
    check_run(specs[0].jobs, specs[0].backend, over.get("chunk_size"), reach_distance,
              specs[0].scheduler)  # fmt: skip
    if options and specs[0].controller != "li":
        raise LinterpError(
            f"antiwindup applies to the li controller only; got `controller` {specs[0].controller}",
            param="antiwindup",
        )
    for spec in specs:  # before the output directory is made (evaluate checks it again)
        check_scenario_memory(sset, spec.n, n_scenarios)
    return specs


def validate(
    *,
    gains: str | Path,
    scenario_set: str,
    sim: int | None = None,
    best: bool = False,
    n_scenarios: int = 1000,
    seed: int = 0,
    cost: str = "reach",
    reach_distance: float = 0.05,
    threshold: float = 0.5,
    confidence: float = 0.95,
    label: str | None = None,
    out: str | Path = "results/robust",
    plant: str = "pioneer",
    plant_options: dict | None = None,
    window: str | None = None,
) -> tuple[dict, Path]:
    """Held-out validation of one row of a tuning table (``sim``, default the best) on
    ``n_scenarios`` fresh scenarios of the set's validation stream (never used in
    tuning): the cost distribution, the divergences and a Clopper–Pearson bound on
    P(cost > threshold). Writes ``validate_{label}.parquet`` and ``.json`` in ``out``;
    returns the summary and the JSON's path. ``plant = "mujoco"`` validates on the MuJoCo
    P3-AT (``plant_options``: its parameters, e.g. ``timestep``, ``nthread``) with the
    set's plant spread mapped onto it (:mod:`linterp.tuning.mujoco_eval`). ``window``
    (reach, whole, late:t1:t2) is the window of the ``window`` cost: default the one the
    gains were tuned on, else the set's."""
    from ..io.results import write_validation
    from ..tuning.validation import validate_gains

    _check_validate(sim, best, seed, cost, confidence, threshold)
    mujoco = _mujoco_options(plant, plant_options)
    summary, table = validate_gains(gains, sim, scenario_set, n_scenarios, seed, cost,
                                    reach_distance, threshold, confidence, label, out,
                                    mujoco=mujoco, window=window)  # fmt: skip
    return summary, write_validation(summary, table, out)


# the last four fix a parameter the scenario set otherwise spreads (docs/mujoco.md)
_MUJOCO_OPTIONS = ("kv", "ki", "torque_limit", "armature", "timestep", "cone", "effective_track",
                   "v_max", "w_max", "accel", "rot_accel", "nthread", "friction", "mass",
                   "wheel_radius", "track")  # fmt: skip


def _mujoco_options(plant: str, options: dict | None) -> dict | None:
    """The MuJoCo plant's options for validation (None: the set's Pioneer), checked by
    building the plant once, before any work or file."""
    from ..errors import LinterpError

    if plant not in ("pioneer", "mujoco"):
        raise LinterpError(f"plant must be 'pioneer' or 'mujoco'; got {plant!r}", param="plant")
    options = dict(options or {})
    if plant == "pioneer":
        if options:
            raise LinterpError("plant options apply to --plant mujoco only", param="plant-option")
        return None
    bad = sorted(set(options) - set(_MUJOCO_OPTIONS))
    if bad:
        raise LinterpError(
            f"plant option {bad[0]!r} is not one of {', '.join(_MUJOCO_OPTIONS)}",
            param="plant-option",
        )
    try:
        from ..plants.mujoco_rollout import MujocoBatch
    except ImportError:
        raise LinterpError(
            "plant 'mujoco' needs the optional extra: pip install 'linterp[mujoco]'"
        ) from None
    MujocoBatch(**options)
    return options


def _check_validate(sim, best, seed, cost, confidence, threshold) -> None:
    """Every option of ``validate`` checked before any work or file."""
    import numpy as np

    from ..errors import LinterpError
    from ..tuning.objectives import cost_column
    from ..tuning.statistics import exceedance_bound

    if sim is not None and best:
        raise LinterpError("give either `sim` N or `best`, not both", param="sim")
    if seed < 0:
        raise LinterpError(f"seed must be an integer >= 0; got {seed}", param="seed")
    cost_column(cost)
    exceedance_bound(0, 1, confidence)  # checks the range
    if not np.isfinite(threshold) or threshold < 0:
        raise LinterpError(f"threshold must be a number >= 0; got {threshold}", param="threshold")
