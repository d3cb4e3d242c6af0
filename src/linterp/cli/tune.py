"""``linterp tune``: Monte Carlo tuning, one results table per p (paper Sec. 4.1)."""

from __future__ import annotations

import contextlib
import shlex
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ..core.controllers import V_LAWS
from ..core.families import FAMILIES
from ..tuning.backends import BACKENDS
from ..tuning.optimize import METHODS, ROOT_BOXES
from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt, load_cli_config
from ._progress import progress_bar
from .robust import (
    AntiwindupOpt,
    CostOpt,
    MaxSatOpt,
    NScenariosOpt,
    ObjectiveOpt,
    ReachOpt,
    ScenarioSetOpt,
)

__all__ = ["tune", "VLaw", "Backend", "Family", "Method", "Roots"]

# the choices come from the library's own tables, so the help lists them and they cannot
# drift apart
VLaw = Enum("VLaw", {v: v for v in V_LAWS}, type=str)
Backend = Enum("Backend", {b: b for b in BACKENDS}, type=str)
Family = Enum("Family", {f: f for f in FAMILIES}, type=str)
Method = Enum("Method", {m: m for m in METHODS}, type=str)
Roots = Enum("Roots", {b: b for b in ROOT_BOXES}, type=str)


def _value(choice) -> str | None:
    return None if choice is None else choice.value


def _how(res) -> str:
    threads = res.extra.get("kernel_threads")  # local jobs run as numba threads
    return f"compiled kernel, {threads} threads" if threads else res.spec.backend


def _summary(res, path: Path | None) -> str:
    """The lines printed for a finished run, from its :class:`TuneSummary`."""
    spec = res.spec
    params = ", ".join(f"{c}={v:.6g}" for c, v in res.best_params.items())
    roots = ",".join(f"{v:.6g}" for v in res.best_draws)
    sims = spec.n / res.wall_time if res.wall_time > 0 else float("inf")
    lines = [
        f"tune {spec.controller} p={spec.p}  n={spec.n}  seed={spec.seed}  v_law={spec.v_law}  "
        f"scenario={spec.scenario.name}  jobs={spec.jobs} ({_how(res)}, chunks of "
        f"{spec.plan.chunk_size})",
        f"  best    C^Φ = {res.best_cost:.6g}  (sim {res.best}; {params}; "
        f"{'/'.join(spec.draw_columns)} = {roots})",
        f"  median  C^Φ = {res.median:.6g}"
        + (f"   (finite runs: max {res.finite_max:.6g})" if res.finite_max is not None else ""),
        f"  diverged    {res.n_diverged}/{spec.n}",
        f"  wall time   {res.wall_time:.2f} s  ({sims:.0f} simulations/s)",
    ]
    if path is not None:
        lines.append(f"  wrote       {path}")
    return "\n".join(lines)


def _report_files(files) -> bool:
    """Say what a resume found; False when this p's table is already complete."""
    p = files.spec.p
    if files.complete:
        typer.echo(f"p={p}: {files.table_path} is already complete for this run; kept", err=True)
        return False
    for i, reason in sorted(files.rejected.items()):
        typer.echo(
            f"p={p}: chunk {i} in {files.directory} rejected ({reason}); recomputing it", err=True
        )
    if files.resuming:
        typer.echo(
            f"p={p}: resuming {files.directory}: {files.kept} of {files.n_chunks} chunks verified "
            f"and kept, {files.n_chunks - files.kept} to compute",
            err=True,
        )
    elif files.request.resume:
        typer.echo(
            f"p={p}: no checkpoint in {files.directory}; starting from the beginning", err=True
        )
    return True


def _resume_command() -> str:
    args = [a for a in sys.argv[1:] if a != "--resume"]
    return shlex.join(["linterp", *args, "--resume"])


@contextlib.contextmanager
def _checkpoint_guard(files):
    """Ctrl-C or a failed chunk: keep the finished chunks and say how to go on."""
    from ..errors import WriteFailed
    from ..tuning.backends import ChunkFailed

    try:
        yield
    except WriteFailed as exc:  # disk full, quota: the finished chunks are safe
        typer.echo(
            f"error: {' '.join(str(exc).split())}; {files.parts_written()} of "
            f"{files.n_chunks} chunks kept in {files.directory}; free space and resume with: "
            f"{_resume_command()}",
            err=True,
        )
        raise typer.Exit(code=1) from None
    except KeyboardInterrupt:
        typer.echo(
            f"interrupted: {files.parts_written()} of {files.n_chunks} chunks kept in "
            f"{files.directory}; resume with: {_resume_command()}",
            err=True,
        )
        raise typer.Exit(code=130) from None
    except ChunkFailed as exc:
        typer.echo(
            f"error: {' '.join(str(exc).split())}; no table written, "
            f"{files.parts_written()} finished chunks kept in {files.directory}",
            err=True,
        )
        raise typer.Exit(code=1) from None


def _run_one(files, out_dir: Path, show: bool) -> None:
    from ..tuning.sampling import compiles_kernel
    from ..tuning.stream import stream_tune
    from .search import write_random_history

    spec = files.spec
    if compiles_kernel(spec):
        typer.echo(
            "note: compiling the simulation kernel once (10-20 s); later runs load it from "
            "numba's cache (`make warm` does it ahead)",
            err=True,
        )
    with _checkpoint_guard(files):
        with progress_bar(show, f"p={spec.p}", spec.n) as bar:
            # the table is written chunk by chunk as the run goes: memory flat in n
            path, res = stream_tune(spec, out_dir, checkpoint=files.request, progress=bar)
        write_random_history(spec, path)
    files.finish()
    typer.echo(_summary(res, path))


# the options of `tune`, declared once here so the command's signature stays readable
_P = Annotated[str, typer.Option("--p", help="p (integrators): 2, a list 0,1,2, or 'all'.")]
_N = Annotated[int | None, typer.Option(min=1, help="Simulations per p (config: tuning.n).")]
_Seed = Annotated[int | None, typer.Option(min=0, help="Random seed (config: tuning.seed).")]
_Jobs = Annotated[
    int, typer.Option(min=1, help="Parallel worker processes (with dask: only sizes the chunks).")
]
_Out = Annotated[
    Path,
    typer.Option(
        help="Directory for tune_li_{v_law}_p{p}.parquet (tune_{controller}_p0 for others)."
    ),
]
_VLaw = Annotated[
    VLaw | None, typer.Option("--v-law", help="Linear-velocity law (config: controller.v_law).")
]
_Chunk = Annotated[
    int | None,
    typer.Option(min=1, help="Simulations per worker task (results do not depend on it)."),
]
_Backend = Annotated[
    Backend,
    typer.Option(
        help="Where chunks run: local processes, threads, in this process, or a Dask cluster "
        "(with --scheduler; needs the 'dask' extra)."
    ),
]
_Scheduler = Annotated[
    str | None, typer.Option(help="Dask scheduler address tcp://HOST:PORT (with --backend dask).")
]
_Timeout = Annotated[
    float,
    typer.Option(
        min=0.001,
        max=3600,
        help="Seconds to wait for the Dask scheduler's answer and for its first worker.",
    ),
]
_Resume = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="Continue an interrupted run from its checkpoint (OUT/tune_li_lsq_p{p}/ …); "
        "refused if the config, seed, n, p or v-law differ.",
    ),
]
_Controller = Annotated[
    Family | None, typer.Option(help="Controller family (config: controller.name).")
]
_Method = Annotated[
    Method,
    typer.Option(
        help="Search method: the paper's random draws, scrambled Sobol points, CMA-ES or "
        "Optuna's TPE (docs/optimisers.md)."
    ),
]
_Budget = Annotated[
    int | None, typer.Option(min=1, help="Candidates per p (the same as --n; default tuning.n).")
]
_RootsOpt = Annotated[
    Roots | None,
    typer.Option(
        "--roots", help="Root box: paper (0.88, 0.99) or open (0.001, 0.999); default the config's."
    ),
]
_Pair = Annotated[
    bool,
    typer.Option(
        "--complex-pair", help="LI with p >= 1: p - 1 real roots and a complex pair rho·e^(±i·phi)."
    ),
]
_Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")]
_Overwrite = Annotated[
    bool,
    typer.Option("--overwrite", help="Replace an existing results file (refused without it)."),
]


def tune(
    p: _P,
    n: _N = None,
    seed: _Seed = None,
    jobs: _Jobs = 2,
    config: ConfigOpt = DEFAULT_CONFIG,
    out: _Out = Path("results"),
    v_law: _VLaw = None,
    chunk_size: _Chunk = None,
    backend: _Backend = Backend.loky,
    scheduler: _Scheduler = None,
    connect_timeout: _Timeout = 10.0,
    resume: _Resume = False,
    controller: _Controller = None,
    sets: SetOpt = None,
    quiet: _Quiet = False,
    scenario_set: ScenarioSetOpt = None,
    n_scenarios: NScenariosOpt = 32,
    objective: ObjectiveOpt = "cvar:0.9",
    cost: CostOpt = "reach",
    reach_distance: ReachOpt = 0.05,
    antiwindup: AntiwindupOpt = None,
    max_saturated_share: MaxSatOpt = None,
    overwrite: _Overwrite = False,
    method: _Method = Method.random,
    budget: _Budget = None,
    roots: _RootsOpt = None,
    complex_pair: _Pair = False,
):
    """Monte Carlo tuning (paper Sec. 4.1): n random root sets per p, one Parquet file per p."""
    from .._files import locked_dir
    from ..tuning.montecarlo import parse_p
    from ..tuning.spec import resolve_run

    ps = parse_p(p)
    cfg = load_cli_config(config, [*(sets or []), *_root_box(roots)])
    overrides = dict(n=_budget(n, budget), seed=seed, v_law=_value(v_law))
    overrides |= dict(controller=_family(_value(controller), complex_pair))
    overrides |= dict(jobs=jobs, chunk_size=chunk_size, backend=backend.value)
    search = dict(method=method.value, pair=complex_pair, overwrite=overwrite)
    if scenario_set is not None:  # robust tuning: every candidate on a scenario set
        from .robust import robust_tune

        robust = dict(
            n_scenarios=n_scenarios, objective=objective, cost=cost, antiwindup=antiwindup
        )
        robust |= dict(reach_distance=reach_distance, max_saturated_share=max_saturated_share)
        return robust_tune(ps, cfg, overrides, scenario_set=scenario_set, resume=resume,
                           out=out, show=_shows(quiet), **robust, **search)  # fmt: skip
    overrides |= dict(connect_timeout=connect_timeout)
    specs = [resolve_run(cfg, pi, scheduler=scheduler, **overrides) for pi in ps]
    out_dir = _out_dir(specs, out)
    with locked_dir(out_dir, "out", "another 'linterp tune'"):
        if method.value == "random" and not complex_pair:
            return _tune_locked(specs, out_dir, (resume, overwrite), jobs, quiet)
        from .search import search_locked

        _check_search(resume, backend.value)
        search_locked(specs, out_dir, show=_shows(quiet), **search)


def _shows(quiet: bool) -> bool:
    """A progress bar is drawn on a terminal only, and not with --quiet."""
    return not quiet and sys.stderr.isatty()


def _out_dir(specs, out: Path) -> Path:
    """``out``, created and proved writable, once its disk is known to hold the run."""
    from .._files import ensure_writable_dir
    from ..tuning.stream import check_table_disk

    check_table_disk(specs, out)  # before `out` is created
    return ensure_writable_dir(out)


def _root_box(roots) -> list[str]:
    if roots is None:
        return []
    lo, hi = ROOT_BOXES[roots.value]
    return [f"tuning.root_low={lo!r}", f"tuning.root_high={hi!r}"]


def _budget(n: int | None, budget: int | None) -> int | None:
    from ..errors import LinterpError

    if n is not None and budget is not None and n != budget:
        raise LinterpError(
            f"give `budget` or `n` (the same number of candidates), not both; got {budget} and {n}",
            param="budget",
        )
    return n if budget is None else budget


def _family(controller: str | None, pair: bool):
    from ..core.families import LI_PAIR
    from ..errors import LinterpError

    if not pair:
        return controller
    if controller not in (None, "li"):
        raise LinterpError(
            f"complex_pair applies to the li controller only; got `controller` {controller}",
            param="complex_pair",
        )
    return LI_PAIR


def _check_search(resume: bool, backend: str) -> None:
    from ..errors import LinterpError

    if resume or backend == "dask":
        raise LinterpError(
            "method sobol, cmaes, tpe and complex_pair run locally, without `resume`",
            param="method",
        )


def _tune_locked(specs, out_dir: Path, modes: tuple[bool, bool], jobs: int, quiet: bool) -> None:
    from ..tuning.runs import plan_run_files

    resume, overwrite = modes

    # every p's files are checked before any work (a conflict fails the run up front)
    planned = [plan_run_files(spec, out_dir, resume=resume, overwrite=overwrite) for spec in specs]
    if specs[0].jobs < jobs:
        typer.echo(f"note: --jobs {jobs} capped at {specs[0].jobs}, the cores available", err=True)
    show = _shows(quiet)
    for files in planned:
        if _report_files(files):
            _run_one(files, out_dir, show)
