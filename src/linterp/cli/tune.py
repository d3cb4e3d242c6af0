"""``linterp tune``: Monte Carlo tuning, one results table per p (paper Sec. 4.1).

A thin command over :func:`linterp.api.tune`; the other workflows are their own
commands (``linterp search``, ``linterp robust``), each with only its own options.
"""

from __future__ import annotations

import contextlib
import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt
from ._options import (
    Backend,
    ChunkOpt,
    ControllerOpt,
    JobsOpt,
    OverwriteOpt,
    POpt,
    QuietOpt,
    SeedOpt,
    VLawOpt,
    shows,
    value,
)
from ._progress import progress_bar

__all__ = ["tune", "run_guard", "bars"]


def _how(res) -> str:
    threads = res.extra.get("kernel_threads")  # local jobs run as threads of the C loop
    return f"compiled loop, {threads} threads" if threads else res.spec.backend


def tune_header(spec, how: str | None = None) -> str:
    """The run's line: controller, p, n, seed, V law, scenario, jobs, how it is split."""
    return (
        f"tune {spec.controller} p={spec.p}  n={spec.n}  seed={spec.seed}  v_law={spec.v_law}  "
        f"scenario={spec.scenario.name}  jobs={spec.jobs} ({how or spec.backend}, chunks of "
        f"{spec.plan.chunk_size})"
    )


def echo_early(text: str) -> None:
    """Print a line before the work; a stdout that refuses it (a full disk, a closed pipe)
    is reported by the summary's print after the work, once the tables are safe."""
    try:
        typer.echo(text)
    except OSError:
        pass


def wall_time_line(seconds: float, rate: str = "") -> str:
    """The run's own wall time, and the command's since its process started (the
    interpreter, the imports and the workers' start-up included)."""
    from ._clock import since_start

    return (
        f"  wall time   {seconds:.2f} s{rate}; {since_start():.2f} s since the command "
        "started (start-up included)"
    )


def tune_summary(run, header: bool = True) -> str:
    """The lines printed for a finished p, from its :class:`TuneSummary` (without the
    header line when it was printed as the run started)."""
    res, path = run.summary, run.path
    spec = res.spec
    params = ", ".join(f"{c}={v:.6g}" for c, v in res.best_params.items())
    roots = ",".join(f"{v:.6g}" for v in res.best_draws)
    sims = spec.n / res.wall_time if res.wall_time > 0 else float("inf")
    lines = [
        tune_header(spec, _how(res)),
        f"  best    C^Φ = {res.best_cost:.6g}  (sim {res.best}; {params}; "
        f"{'/'.join(spec.draw_columns)} = {roots})",
        f"  median  C^Φ = {res.median:.6g}"
        + (f"   (finite runs: max {res.finite_max:.6g})" if res.finite_max is not None else ""),
        f"  diverged    {res.n_diverged}/{spec.n}",
        wall_time_line(res.wall_time, f"  ({sims:.0f} simulations/s)"),
        f"  wrote       {path}",
    ]
    if not header:
        lines[0] = f"  engine      {_how(res)}"
    return "\n".join(lines)


def _resume_command() -> str:
    args = [a for a in sys.argv[1:] if a != "--resume"]
    return shlex.join(["linterp", *args, "--resume"])


@contextlib.contextmanager
def run_guard():
    """Ctrl-C or a failed chunk: say which finished chunks were kept and how to go on
    (the api attaches the stopped p's files to the exception as ``run_files``; a run
    without checkpoints, as robust tuning, keeps none)."""
    from ..errors import WriteFailed
    from ..tuning.backends import ChunkFailed

    try:
        yield
    except (WriteFailed, KeyboardInterrupt, ChunkFailed) as exc:
        files = getattr(exc, "run_files", None)
        if files is None and isinstance(exc, ChunkFailed):  # a run without checkpoints
            typer.echo(f"error: {' '.join(str(exc).split())}; no table written", err=True)
            raise typer.Exit(code=1) from None
        if files is None:  # before any run: the command's usual one line
            raise
        typer.echo(_stopped(exc, files), err=True)
        raise typer.Exit(code=_stop_code(exc)) from None


def _stop_code(exc) -> int:
    """130 for Ctrl-C; 2 for a refused write (a full disk is reported as every other
    refused write is, docs/reliability.md); 1 for a chunk that failed."""
    from ..errors import WriteFailed

    if isinstance(exc, KeyboardInterrupt):
        return 130
    return 2 if isinstance(exc, WriteFailed) else 1


def _stopped(exc, files) -> str:
    from ..errors import WriteFailed

    kept = f"{files.parts_written()} of {files.n_chunks} chunks kept in {files.directory}"
    if isinstance(exc, WriteFailed):  # disk full, quota: the finished chunks are safe
        return (
            f"error: {' '.join(str(exc).split())}; {kept}; free space and resume with: "
            f"{_resume_command()}"
        )
    if isinstance(exc, KeyboardInterrupt):
        return f"interrupted: {kept}; resume with: {_resume_command()}"
    return (
        f"error: {' '.join(str(exc).split())}; no table written, "
        f"{files.parts_written()} finished chunks kept in {files.directory}"
    )


def bars(quiet: bool):
    """The api's ``progress`` factory: a transient bar on a terminal, unless --quiet."""
    show = shows(quiet)
    return lambda description, total, unit="sims": progress_bar(show, description, total, unit)


def note(text: str) -> None:
    typer.echo(text, err=True)


_N = Annotated[int | None, typer.Option(min=1, help="Simulations per p (config: tuning.n).")]
_Out = Annotated[
    Path,
    typer.Option(
        help="Directory for tune_li_{v_law}_p{p}.parquet (tune_{controller}_p0 for others)."
    ),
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


def tune(
    p: POpt,
    n: _N = None,
    seed: SeedOpt = None,
    jobs: JobsOpt = 2,
    config: ConfigOpt = DEFAULT_CONFIG,
    out: _Out = Path("results"),
    v_law: VLawOpt = None,
    chunk_size: ChunkOpt = None,
    backend: _Backend = Backend.loky,
    scheduler: _Scheduler = None,
    connect_timeout: _Timeout = 10.0,
    resume: _Resume = False,
    controller: ControllerOpt = None,
    sets: SetOpt = None,
    quiet: QuietOpt = False,
    overwrite: OverwriteOpt = False,
):
    """Monte Carlo tuning (paper Sec. 4.1): n random root sets per p, one Parquet file per p."""
    from ..api import tune as run

    with run_guard():
        run(p=p, n=n, seed=seed, config=config, sets=sets or (), out=out, v_law=value(v_law),
            controller=value(controller), jobs=jobs, chunk_size=chunk_size,
            backend=backend.value, scheduler=scheduler, connect_timeout=connect_timeout,
            resume=resume, overwrite=overwrite, progress=bars(quiet), log=note,
            on_result=lambda r: typer.echo(tune_summary(r, header=False)),
            on_start=lambda spec: echo_early(tune_header(spec)))  # fmt: skip
