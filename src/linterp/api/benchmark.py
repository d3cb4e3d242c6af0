"""``benchmark``: every controller tuned on one set, validated on the same fresh scenarios
of each test set (a paired design), resumable step by step (docs/benchmark.md).

The tuning of one controller is :func:`~linterp.api.robust_tune` (one method, budget,
objective and seed for all), its validation on one test set and plant is
:func:`~linterp.api.validate` (the same validation seed and stream for all). Each step
writes its files atomically into ``OUT/steps/`` and then its record
``OUT/steps/{step}.done.json``; a re-run with the same spec skips the recorded steps, so a
killed run resumes where it stopped. The spec is ``OUT/steps/spec.json``: another spec in
the same ``out`` is refused unless ``overwrite``.
"""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from ._common import DEFAULT_CONFIG, config_of, say

__all__ = ["benchmark"]

_OUTPUTS = ("matrix.parquet", "tuning.parquet", "benchmark.json")


def benchmark(
    *,
    train_set: str,
    test_sets: str | Sequence[str],
    controllers: str | None = None,
    plugins: Sequence[str] = (),
    method: str = "cmaes",
    budget: int = 32,
    n_scenarios: int = 16,
    n_validation: int = 64,
    seed: int | None = None,
    validation_seed: int = 0,
    objective: str = "cvar:0.9",
    cost: str = "reach",
    reach_distance: float = 0.05,
    threshold: float = 0.5,
    confidence: float = 0.95,
    physics: str | None = None,
    physics_options: dict | None = None,
    margin: bool = False,
    config=DEFAULT_CONFIG,
    jobs: int = 2,
    chunk_size: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    out: str | Path = "results/benchmark",
    overwrite: bool = False,
    progress=None,
    log: Callable[[str], None] | None = None,
    leaderboard: Callable | None = None,
) -> dict:
    """Tune every controller of ``controllers`` (ids of :mod:`linterp.tuning.benchmark`;
    default all) on ``n_scenarios`` of ``train_set`` with ``method`` and ``budget``
    candidates, then validate each on ``n_validation`` fresh scenarios of every test set
    (and on the MuJoCo plant with ``physics="mujoco"``); writes ``matrix.parquet``,
    ``tuning.parquet`` and ``benchmark.json`` in ``out`` and calls
    ``leaderboard(matrix, tuning, out, meta)`` (:func:`linterp.report.leaderboard.
    write_leaderboard`, which sits above this layer) on them. ``backend`` ``dask`` tunes on
    the cluster at ``scheduler`` (the results do not depend on the backend, so a run may
    resume on another one). Returns the run's facts."""
    from .._files import ensure_writable_dir, locked_dir

    t0 = time.perf_counter()
    plan = _plan(locals())
    out_dir = Path(out)
    _check_out(out_dir, plan["spec"], overwrite)
    ensure_writable_dir(out_dir)
    with locked_dir(out_dir, "out", "another 'linterp benchmark'"):
        steps = _open_steps(out_dir, plan["spec"], overwrite)
        finished = _all_recorded(plan, steps) and all((out_dir / f).is_file() for f in _OUTPUTS)
        if finished:  # nothing left to run: the tables stay as they are, the board is redrawn
            say(
                log, f"every step of this benchmark is done; redrawing the leaderboard in {out_dir}"
            )
            return _board_only(out_dir, leaderboard)
        done = _run_steps(plan, steps, progress, log)
        return _finish(plan, out_dir, done, time.perf_counter() - t0, leaderboard)


def _step_names(plan: dict) -> list[str]:
    from ..tuning.benchmark import step_name

    names = []
    for e in plan["entries"]:
        names.append(step_name("tune", e.id))
        names += [
            step_name("validate", e.id, s.name, p) for s in plan["tests"] for p in plan["plants"]
        ]
    return names


def _all_recorded(plan: dict, steps: Path) -> bool:
    return all((steps / f"{n}.done.json").is_file() for n in _step_names(plan))


def _board_only(out: Path, leaderboard) -> dict:
    """A finished benchmark's tables as written; only the leaderboard is written again."""
    from ..io.results import read_frame

    matrix, _ = read_frame(out / "matrix.parquet")
    tuning, _ = read_frame(out / "tuning.parquet")
    facts = json.loads((out / "benchmark.json").read_text())
    files = [out / f for f in _OUTPUTS]
    if leaderboard is not None:
        files += list(leaderboard(matrix, tuning, out, facts))
    return {**facts, "files": [str(f) for f in files], "matrix": matrix, "tuning": tuning,
            "resumed_finished": True}  # fmt: skip


def _plan(args: dict) -> dict:
    """Every input checked and resolved before any file: the entries, the sets, the spec."""
    from ..errors import LinterpError
    from ..tuning.benchmark import parse_entries
    from .robust import _check_validate, _mujoco_options, _robust_specs, tuning_window

    _load_plugins(args["plugins"])
    entries = parse_entries(args["controllers"])
    cfg = config_of(args["config"])
    train, tests = _sets(args["train_set"], args["test_sets"], cfg)
    if args["physics"] not in (None, "none", "mujoco"):
        raise LinterpError(
            f"physics must be mujoco (or none); got {args['physics']!r}", param="physics"
        )
    mujoco = args["physics"] == "mujoco"
    if args["physics_options"] and not mujoco:
        raise LinterpError(
            "physics_option applies to `physics` mujoco only", param="physics_option"
        )
    with _named({"plant-option": "physics_option", "plant": "physics"}):
        plant_opts = _mujoco_options("mujoco" if mujoco else "pioneer", args["physics_options"])
    with _named({"seed": "validation_seed"}):
        _check_validate(None, True, args["validation_seed"], args["cost"], args["confidence"],
                        args["threshold"])  # fmt: skip
    specs = {}
    for e in entries:
        with _named({"n": "budget", "scenario_set": "train_set"}):
            options = _set_checks(train, args, e.antiwindup)
            specs[e.id] = _robust_specs(cfg, [e.p], train, args["n_scenarios"], n=args["budget"],
                                        seed=args["seed"], v_law=None, jobs=args["jobs"],
                                        backend=args["backend"], scheduler=args["scheduler"],
                                        controller=e.family,
                                        chunk_size=args["chunk_size"],
                                        reach_distance=args["reach_distance"], options=options)[0]  # fmt: skip
    plants = ["analytic", "mujoco"] if mujoco else ["analytic"]
    spec = _spec(args, entries, train, tests, plants, plant_opts, specs)
    window = tuning_window(train.window)
    return dict(args=args, entries=entries, cfg=cfg, train=train, tests=tests, plants=plants,
                plant_options=plant_opts, specs=specs, spec=spec, window=window)  # fmt: skip


def _load_plugins(plugins: Sequence[str]) -> None:
    """Import each plugin (a module name, or a .py file whose directory goes on the path,
    so that worker processes import it too); a plugin registers its families by adding
    them to :data:`linterp.core.families.FAMILIES`."""
    import importlib
    import sys

    from ..errors import LinterpError

    for name in plugins:
        path = Path(name)
        module = name
        if path.suffix == ".py":
            if not path.is_file():
                raise LinterpError(f"plugin '{name}' is not a file", param="plugin")
            sys.path.insert(0, str(path.resolve().parent))
            module = path.stem
        try:
            importlib.import_module(module)
        except Exception as exc:  # a user's module: any failure is one line naming it
            raise LinterpError(
                f"plugin {name!r} cannot be imported: {type(exc).__name__}: {exc}",
                param="plugin",
            ) from None


def _set_checks(train, args: dict, antiwindup) -> dict:
    """robust_tune's own checks of the set, objective, cost and anti-windup; its options."""
    from .robust import _checked_set

    return _checked_set(train.source, args["objective"], args["cost"], antiwindup,
                        args["n_scenarios"], args["backend"], args["scheduler"])[2]  # fmt: skip


def _sets(train_set: str, test_sets, cfg):
    """The training set and the test sets (names or TOML files), all at the config's Ts."""
    from ..errors import LinterpError
    from ..scenario.sets import load_scenario_set

    if isinstance(test_sets, str):
        test_sets = [t.strip() for t in test_sets.split(",")]
    if not test_sets or any(not t for t in test_sets):
        raise LinterpError(
            f"test_set must be a comma-separated list of sets; got {test_sets!r}", param="test_set"
        )
    with _named({"scenario_set": "train_set"}):
        train = load_scenario_set(train_set)
    tests = []
    for t in test_sets:
        with _named({"scenario_set": "test_set"}):
            tests.append(load_scenario_set(t))
    names = [s.name for s in tests]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise LinterpError(f"test_set {dup[0]!r} is given twice", param="test_set")
    Ts = cfg.get("simulation.Ts")
    for s in [train, *tests]:
        if abs(s.Ts - Ts) > 1e-12:
            raise LinterpError(
                f"test_set: scenario set '{s.name}' has Ts={s.Ts}, the config Ts={Ts}; "
                "every set of a benchmark runs at the config's Ts",
                param="test_set",
            )
    return train, tests


def _spec(args, entries, train, tests, plants, plant_opts, specs) -> dict:
    """What makes two benchmarks the same (``OUT/steps/spec.json``): no path, no clock."""
    from .._version import __version__

    keep = ("method", "budget", "n_scenarios", "n_validation", "validation_seed", "objective",
            "cost", "reach_distance", "threshold", "confidence", "margin")  # fmt: skip
    first = next(iter(specs.values()))
    return {
        **{k: args[k] for k in keep},
        "seed": first.seed,
        "controllers": [e.spec() for e in entries],
        "train_set": {"name": train.name, "source": _source(train)},
        "test_sets": [{"name": s.name, "source": _source(s)} for s in tests],
        "plants": plants,
        "physics_options": plant_opts or {},
        "config": first.config.data,
        "version": __version__,
    }


def _source(sset) -> str:
    """A packaged set by name; a user's TOML file by its text's digest (paths differ)."""
    import hashlib

    from ..scenario.sets import SETS_DIR

    path = Path(sset.source)
    if path.parent.resolve() == Path(SETS_DIR).resolve():
        return f"packaged:{path.stem}"
    return "sha256:" + hashlib.sha256(path.read_bytes()).hexdigest()


def _check_out(out: Path, spec: dict, overwrite: bool) -> None:
    """``out`` new, empty, or a benchmark of this same spec (resumed); else refused."""
    from .._files import ensure_writable_dir
    from ..errors import LinterpError

    if not (out.exists() or out.is_symlink()):
        return
    ensure_writable_dir(out)
    saved = out / "steps" / "spec.json"
    if overwrite or not any(out.iterdir()):
        return
    if not saved.is_file():
        raise LinterpError(
            f"out '{out}' exists and holds no benchmark; choose another `out` or give `overwrite`",
            param="out",
        )
    try:
        old = json.loads(saved.read_text())
    except (OSError, ValueError):
        old = None
    if old != json.loads(json.dumps(spec, default=str)):
        raise LinterpError(
            f"out '{out}' holds a benchmark of another spec; give `overwrite` to replace it, "
            "or another `out`",
            param="out",
        )


def _open_steps(out: Path, spec: dict, overwrite: bool) -> Path:
    """``OUT/steps`` with the spec written (cleared first with ``overwrite``)."""
    import shutil

    from .._files import atomic_path

    steps = out / "steps"
    if overwrite and steps.is_dir():
        shutil.rmtree(steps)
    steps.mkdir(exist_ok=True)
    if not (steps / "spec.json").is_file():
        with atomic_path(steps / "spec.json") as tmp:
            tmp.write_text(json.dumps(spec, indent=1, sort_keys=True, default=str) + "\n")
    return steps


def _record(steps: Path, name: str, facts: dict) -> dict:
    """The step's record, written once its files are: the step is done."""
    from .._files import atomic_path

    with atomic_path(steps / f"{name}.done.json") as tmp:
        tmp.write_text(json.dumps(facts, indent=1, sort_keys=True) + "\n")
    return facts


def _recorded(steps: Path, name: str) -> dict | None:
    path = steps / f"{name}.done.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _run_steps(plan: dict, steps: Path, progress, log) -> dict:
    """Each entry's tuning, then its validation on every test set and plant; steps
    already recorded are skipped. Returns {step name: record}."""
    from ..tuning.benchmark import step_name

    done = {}
    for e in plan["entries"]:
        name = step_name("tune", e.id)
        rec = _recorded(steps, name)
        if rec is None:
            say(log, f"tune {e.id} on '{plan['train'].name}'")
            rec = _record(steps, name, _tune_step(plan, e, steps / name, progress))
        done[name] = rec
        for sset in plan["tests"]:
            for plant in plan["plants"]:
                vname = step_name("validate", e.id, sset.name, plant)
                vrec = _recorded(steps, vname)
                if vrec is None:
                    say(log, f"validate {e.id} on '{sset.name}' ({plant})")
                    vrec = _record(steps, vname, _validate_step(plan, sset, plant, rec, vname,
                                                                steps))  # fmt: skip
                done[vname] = vrec
    return done


def _tune_step(plan: dict, e, step_dir: Path, progress) -> dict:
    """:func:`~linterp.api.robust_tune` of one entry (and the margin of its optimum)."""
    from ..tuning.robust_tune import peak_memory_mb
    from .robust import robust_tune

    a = plan["args"]
    t0 = time.perf_counter()
    run = robust_tune(p=e.p, scenario_set=plan["train"].source, n=a["budget"],
                      n_scenarios=a["n_scenarios"], objective=a["objective"], cost=a["cost"],
                      reach_distance=a["reach_distance"], antiwindup=e.antiwindup,
                      method=a["method"], seed=a["seed"], config=plan["cfg"], out=step_dir,
                      controller=e.family, jobs=a["jobs"], chunk_size=a["chunk_size"],
                      backend=a["backend"], scheduler=a["scheduler"], overwrite=True,
                      progress=progress)[0]  # fmt: skip
    wall = time.perf_counter() - t0
    margin = _margin(plan, e, run) if a["margin"] else None
    return {
        "candidates": str(run.path.relative_to(step_dir.parent)),
        "tune_wall_s": round(wall, 3),
        "margin": margin,
        "margin_wall_s": round(time.perf_counter() - t0 - wall, 3),
        "peak_memory_mb": peak_memory_mb(),
    }


# relative steps of the benchmark's margin probe: 12 per direction (the margin module's
# default has 34; a benchmark probes every controller, so it takes a coarser ladder)
_MARGIN_STEPS = (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 3e-2, 5e-2, 7e-2, 0.1, 0.13, 0.16, 0.2)


def _margin(plan: dict, e, run) -> dict | None:
    """The margin of the tuned optimum under its robust objective (none if infeasible)."""
    import numpy as np

    from ..tuning.benchmark import margin_of

    obj = run.candidates["objective"].to_numpy(dtype=float)
    if not np.isfinite(obj).any():
        return None
    b = int(np.argmin(obj))
    spec = plan["specs"][e.id]
    point = run.candidates[spec.draw_columns].to_numpy(dtype=float)[b]
    a = plan["args"]
    ev = {"n_scenarios": a["n_scenarios"], "objective": a["objective"], "cost": a["cost"],
          "reach_distance": a["reach_distance"], "options": run.meta["antiwindup_options"],
          "window": plan["window"]}  # fmt: skip
    return margin_of(plan["train"], spec, ev, point, np.array(_MARGIN_STEPS))


def _validate_step(plan: dict, sset, plant: str, tuned: dict, name: str, steps: Path) -> dict:
    """:func:`~linterp.api.validate` of an entry's tuned candidate on one test set
    (:func:`~linterp.tuning.benchmark.pick_row`: the best, or the least bad of none feasible)."""
    from ..io.results import read_frame
    from ..tuning.benchmark import pick_row
    from .robust import validate

    a = plan["args"]
    t0 = time.perf_counter()
    cand, _ = read_frame(steps / tuned["candidates"])
    sim = int(cand["sim"].iloc[pick_row(cand)])
    # the window cost is each test set's own window: each set asks its own question
    validate(gains=steps / tuned["candidates"], scenario_set=sset.source, sim=sim,
             n_scenarios=a["n_validation"], seed=a["validation_seed"], cost=a["cost"],
             reach_distance=a["reach_distance"], threshold=a["threshold"],
             confidence=a["confidence"], label=name, out=steps / "validate",
             plant="mujoco" if plant == "mujoco" else "pioneer",
             plant_options=plan["plant_options"] if plant == "mujoco" else None,
             window=sset.window)  # fmt: skip
    return {"table": f"validate/validate_{name}.parquet",
            "wall_s": round(time.perf_counter() - t0, 3)}  # fmt: skip


def _finish(plan: dict, out: Path, done: dict, wall: float, leaderboard) -> dict:
    """matrix.parquet, tuning.parquet and benchmark.json from the steps, then the board."""
    from ..io.results import write_frame
    from ..tuning.robust_tune import peak_memory_mb

    matrix, tuning = _tables(plan, out / "steps", done)
    meta = {"benchmark": plan["spec"]}
    write_frame(matrix, meta, out / "matrix.parquet")
    write_frame(tuning, meta, out / "tuning.parquet")
    facts = _facts(plan, done, wall, peak_memory_mb())
    _write_json(out / "benchmark.json", facts)
    files = [out / f for f in _OUTPUTS]
    if leaderboard is not None:
        files += list(leaderboard(matrix, tuning, out, facts))
    return {**facts, "files": [str(f) for f in files], "matrix": matrix, "tuning": tuning}


def _tables(plan: dict, steps: Path, done: dict):
    """The paired matrix (sorted by test set, plant, controller, scenario) and the
    tuning table (in the entries' order) from the recorded steps."""
    import pandas as pd

    from ..io.results import read_frame
    from ..tuning.benchmark import MATRIX_SORT, matrix_rows, step_name, tuning_row

    parts, rows = [], []
    for e in plan["entries"]:
        tuned = done[step_name("tune", e.id)]
        cand, meta = read_frame(steps / tuned["candidates"])
        rows.append(tuning_row(e, cand, meta, tuned["margin"], tuned["tune_wall_s"]))
        for sset in plan["tests"]:
            for plant in plan["plants"]:
                rec = done[step_name("validate", e.id, sset.name, plant)]
                table, _ = read_frame(steps / rec["table"])
                parts.append(matrix_rows(table, e, sset.name, plant, plan["args"]["cost"], sset.Ts))
    matrix = pd.concat(parts, ignore_index=True)
    matrix = matrix.sort_values(MATRIX_SORT, kind="stable").reset_index(drop=True)
    return matrix, pd.DataFrame(rows)


def _facts(plan: dict, done: dict, wall: float, memory: dict) -> dict:
    """benchmark.json: the resolved spec and the run's facts (wall times, peak memory)."""
    from .._version import library_versions

    spec = plan["spec"]
    steps_wall = sum(r.get("tune_wall_s", 0) + r.get("margin_wall_s", 0) + r.get("wall_s", 0)
                     for r in done.values())  # fmt: skip
    peaks = [r["peak_memory_mb"] for r in done.values() if "peak_memory_mb" in r]
    return {
        **spec,
        "train_set": spec["train_set"]["name"],
        "test_sets": [s["name"] for s in spec["test_sets"]],
        "window": plan["window"].label,
        "test_windows": {s.name: s.window for s in plan["tests"]},
        "physics": "mujoco" if "mujoco" in plan["plants"] else "none",
        "versions": library_versions("mujoco" if "mujoco" in plan["plants"] else None, scipy=True),
        "wall_time_s": round(wall, 2),
        "steps_wall_time_s": round(steps_wall, 2),
        "peak_memory_mb": {
            "self": max([memory["self"], *(m["self"] for m in peaks)]),
            "children": max([memory["children"], *(m["children"] for m in peaks)]),
        },
        "jobs": plan["args"]["jobs"],
        "backend": plan["args"]["backend"],
    }


def _write_json(path: Path, data: dict) -> None:
    from .._files import atomic_path
    from ..io.results import strict_json

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(strict_json(data), indent=2, sort_keys=True) + "\n")


@contextlib.contextmanager
def _named(names: dict):
    """The checks of robust_tune and validate name their own parameters; here they are the
    benchmark's (``n`` is the ``budget``, validate's ``seed`` the ``validation_seed`` …)."""
    from ..errors import LinterpError

    try:
        yield
    except LinterpError as exc:
        param = getattr(exc, "param", None)
        if param not in names:
            raise
        msg = str(exc)
        if msg.startswith(param):
            msg = names[param] + msg[len(param) :]
        raise LinterpError(msg, param=names[param]) from None
