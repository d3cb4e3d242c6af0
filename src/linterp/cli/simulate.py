"""``linterp simulate``: one closed-loop run, with given roots or a tuning table's gains."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from .._choices import MAX_P
from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt
from ._options import Family, VLaw, value

__all__ = ["simulate"]


def _check_plot(plot: Path | None) -> None:
    if plot is not None:
        from .._files import ensure_writable_file
        from ..report.plots import figure_format

        ensure_writable_file(plot, "--plot")
        figure_format(plot, "--plot")


Stream = Enum("Stream", {s: s for s in ("validation", "tuning")}, type=str)

_Controller = Annotated[
    Family | None,
    typer.Option(help="Controller family; vfo and kanayama take their gains from --gains."),
]


# the options of `simulate --scenario-set` (one scenario of a set, rebuilt: cli/replay.py)
_ScenarioSet = Annotated[
    str | None,
    typer.Option(
        "--scenario-set",
        help="Rebuild a scenario of this set (a packaged set: nominal, offset, robust, …; or a TOML file) and run "
        "--gains on it.",
    ),
]
_Scenario = Annotated[
    int | None, typer.Option(help="With --scenario-set: the scenario index (validate's row).")
]
_Stream = Annotated[
    Stream, typer.Option(help="With --scenario-set: validation (validate's) or tuning.")
]
_Seed = Annotated[int, typer.Option(help="With --scenario-set: the set's seed.")]
_Reach = Annotated[float, typer.Option(help="With --scenario-set: reach distance of the cost, m.")]


def simulate(
    p: Annotated[
        int | None, typer.Option("--p", min=0, max=MAX_P, help="Number of integrators.")
    ] = None,
    roots: Annotated[str | None, typer.Option(help="p+1 roots in (0, 1), comma separated.")] = None,
    gains: Annotated[
        Path | None, typer.Option(help="Take the gains from a tuning table (its best run).")
    ] = None,
    sim: Annotated[
        int | None, typer.Option(min=0, help="With --gains: this run of the table, not the best.")
    ] = None,
    best: Annotated[
        bool, typer.Option("--best", help="With --gains: its minimum-cost run (the default).")
    ] = False,
    controller: _Controller = None,
    config: ConfigOpt = DEFAULT_CONFIG,
    out: Annotated[Path | None, typer.Option(help="Per-step table (.parquet or .csv).")] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Figure of path, errors and commands (.png, .svg, .pdf).")
    ] = None,
    v_law: Annotated[VLaw | None, typer.Option("--v-law", help="Linear-velocity law.")] = None,
    sets: SetOpt = None,
    scenario_set: _ScenarioSet = None,
    scenario: _Scenario = None,
    stream: _Stream = Stream.validation,
    seed: _Seed = 0,
    reach_distance: _Reach = 0.05,
):
    """One closed-loop run: given roots, a tuning table's gains, or a set's scenario."""
    from ..api import simulate as run
    from ..errors import LinterpError

    if sim is not None and best:
        raise LinterpError("give either --sim N or --best, not both")
    if best and gains is None:
        raise LinterpError("--best needs --gains FILE")
    _check_plot(plot)
    if scenario_set is not None or scenario is not None:  # one scenario of a set, rebuilt
        from .replay import replay_command

        return replay_command(locals())
    done = run(p=p, roots=roots, gains=gains, sim=sim, controller=value(controller),
               v_law=value(v_law), config=config, sets=sets or (), out=out)  # fmt: skip
    res, scen, ctrl, p = done.result, done.scenario, done.controller, done.p
    params = ", ".join(f"{k}={v[0]:.6g}" for k, v in ctrl.params().items())
    status = "diverged at step " + str(res.diverged_at[0]) if res.diverged[0] else "ok"
    name = getattr(ctrl, "v_law", None)
    typer.echo(
        f"simulate p={p} {done.source} ({params})" + (f" v_law={name}" if name else "") + "\n"
        f"  {scen.describe()}\n"
        f"  C^Φ = {res.cost:.6g}   IAE = {res.iae:.6g} m·s   ISE = {res.ise:.6g} m²·s"
        f"   effort = {res.effort:.6g}   status = {status}"
    )
    if done.path is not None:
        typer.echo(f"  wrote {done.path}")
    if plot is not None:
        from ..report.plots import plot_run

        title = f"p = {p}: {params}" + (f"; V law {name}" if name else "") + f"; {scen.describe()}"
        typer.echo(f"  wrote {plot_run(res, plot, title=title)}")
