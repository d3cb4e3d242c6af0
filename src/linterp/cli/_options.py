"""The options ``tune``, ``search`` and ``robust`` share, declared once.

Each command lists only the options that apply to it, so Typer refuses any other (one
``error:`` line, exit code 2). The choices come from the library's own tables, so the
help lists them and they cannot drift apart.
"""

from __future__ import annotations

import sys
from enum import Enum
from typing import Annotated

import typer

from .._choices import BACKENDS, FAMILY_NAMES, METHODS, ROOT_BOXES, V_LAWS

__all__ = [
    "Backend",
    "ChunkOpt",
    "ControllerOpt",
    "Family",
    "JobsOpt",
    "EvalBackendOpt",
    "LocalBackend",
    "LocalBackendOpt",
    "Method",
    "OverwriteOpt",
    "POpt",
    "PairOpt",
    "QuietOpt",
    "Roots",
    "RootsOpt",
    "SeedOpt",
    "VLaw",
    "VLawOpt",
    "SchedulerOpt",
    "shows",
    "value",
]

VLaw = Enum("VLaw", {v: v for v in V_LAWS}, type=str)
Backend = Enum("Backend", {b: b for b in BACKENDS}, type=str)
# searches and robust tuning run in this process and its local workers
LocalBackend = Enum("LocalBackend", {b: b for b in BACKENDS if b != "dask"}, type=str)
Family = Enum("Family", {f: f for f in FAMILY_NAMES}, type=str)
Method = Enum("Method", {m: m for m in METHODS}, type=str)
Roots = Enum("Roots", {b: b for b in ROOT_BOXES}, type=str)


def value(choice) -> str | None:
    """The value of an Enum option, or None."""
    return None if choice is None else choice.value


def shows(quiet: bool) -> bool:
    """A progress bar is drawn on a terminal only (stderr, where it is drawn), and not
    with --quiet; a dumb terminal, which cannot erase a line, gets none."""
    import os

    dumb = os.environ.get("TERM", "").lower() in ("dumb", "unknown")
    return not quiet and sys.stderr.isatty() and not dumb


POpt = Annotated[str, typer.Option("--p", help="p (integrators): 2, a list 0,1,2, or 'all'.")]
SeedOpt = Annotated[int | None, typer.Option(min=0, help="Random seed (config: tuning.seed).")]
JobsOpt = Annotated[
    int, typer.Option(min=1, help="Parallel worker processes (with dask: only sizes the chunks).")
]
VLawOpt = Annotated[
    VLaw | None, typer.Option("--v-law", help="Linear-velocity law (config: controller.v_law).")
]
ChunkOpt = Annotated[
    int | None,
    typer.Option(min=1, help="Simulations per worker task (results do not depend on it)."),
]
ControllerOpt = Annotated[
    Family | None, typer.Option(help="Controller family (config: controller.name).")
]
LocalBackendOpt = Annotated[
    LocalBackend,
    typer.Option("--backend", help="Where the evaluations run: local processes, threads or here."),
]
EvalBackendOpt = Annotated[
    Backend,
    typer.Option(
        "--backend",
        help="Where the evaluations run: local processes, threads, here, or a Dask cluster "
        "(with --scheduler; needs the 'dask' extra).",
    ),
]
SchedulerOpt = Annotated[
    str | None, typer.Option(help="Dask scheduler address tcp://HOST:PORT (with --backend dask).")
]
RootsOpt = Annotated[
    Roots | None,
    typer.Option(
        "--roots", help="Root box: paper (0.88, 0.99) or open (0.001, 0.999); default the config's."
    ),
]
PairOpt = Annotated[
    bool,
    typer.Option(
        "--complex-pair", help="LI with p >= 1: p - 1 real roots and a complex pair rho·e^(±i·phi)."
    ),
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="No progress bar.")]
OverwriteOpt = Annotated[
    bool,
    typer.Option("--overwrite", help="Replace an existing results file (refused without it)."),
]
