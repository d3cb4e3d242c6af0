"""``linterp simulate --scenario-set``: one scenario of a set rebuilt, printed and drawn;
``linterp validate --worst K --plot``: the K worst scenarios of a validation drawn."""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["check_replay_options", "replay_command", "replay_text", "run_replay", "plot_worst"]


def check_replay_options(scenario, gains, p, roots, controller, v_law, sets) -> None:
    """With --scenario-set the scenario, plant and start come from the set, the gains
    from --gains: the options that would set them another way are refused."""
    from ..errors import LinterpError

    if scenario is None:
        raise LinterpError("--scenario-set needs --scenario I (a row of the validation table)")
    if gains is None:
        raise LinterpError("--scenario-set needs --gains FILE (the table validate read)")
    given = [n for n, v in (("--p", p), ("--roots", roots), ("--controller", controller),
                            ("--v-law", v_law), ("--set", sets)) if v]  # fmt: skip
    if given:
        raise LinterpError(
            f"--scenario-set takes its scenario from the set and its gains from --gains; "
            f"{', '.join(given)} cannot be given with it"
        )


def replay_command(opts: dict) -> None:
    """``simulate --scenario-set``: its options checked, the scenario run and printed."""
    from ..errors import LinterpError

    if opts["scenario_set"] is None:
        raise LinterpError("--scenario needs --scenario-set NAME")
    keys = ("scenario", "gains", "p", "roots", "controller", "v_law", "sets")
    check_replay_options(*(opts[k] for k in keys))
    run_replay(opts["gains"], opts["scenario_set"], opts["scenario"], opts["sim"], opts["seed"],
               opts["stream"].value, opts["reach_distance"], opts["out"], opts["plot"])  # fmt: skip


def replay_text(rep, scenario_set: str, stream: str, seed: int) -> str:
    """What ``simulate --scenario-set`` prints: the row, the scenario, its costs."""
    from ..tuning.replay import describe_scenario, scenario_status

    c, ctrl = rep.costs, rep.controller
    params = ", ".join(f"{k}={v[0]:.6g}" for k, v in ctrl.params().items())
    status = scenario_status(int(c["diverged_at"]), int(c["reached_at"]))
    Ts = rep.result.Ts
    reached = "never" if c["reached_at"] < 0 else f"t = {c['reached_at'] * Ts:.1f} s"
    return (
        f"simulate scenario {rep.index} of '{scenario_set}' ({stream} stream, seed {seed}): "
        f"p={rep.p} {rep.row} ({params})\n"
        f"  {describe_scenario(rep.scenario)}\n"
        f"  C^Φ from reach = {c['cost_reach']:.6g}   C^Φ whole run = {c['cost_whole']:.6g}   "
        f"IAE = {c['iae']:.6g} m·s   reached {reached}   status = {status}"
    )


def run_replay(gains, scenario_set, scenario, sim, seed, stream, reach_distance, out, plot) -> None:
    from ..api import replay

    rep, path = replay(gains=gains, scenario_set=scenario_set, scenario=scenario, sim=sim,
                       seed=seed, stream=stream, reach_distance=reach_distance, out=out)  # fmt: skip
    typer.echo(replay_text(rep, scenario_set, stream, seed))
    if path is not None:
        typer.echo(f"  wrote {path}")
    if plot is not None:
        from ..report.plots import plot_run

        title = f"scenario {rep.index} of '{scenario_set}' ({stream}, seed {seed}): {rep.row}"
        typer.echo(f"  wrote {plot_run(rep.result, plot, title=title)}")


def check_worst(worst: int | None, plot: Path | None) -> None:
    """``validate --worst K`` needs ``--plot FILE``, a writable figure path."""
    from ..errors import LinterpError
    from .simulate import _check_plot

    if plot is None:
        raise LinterpError("--worst K draws a figure: give --plot FILE too")
    _check_plot(plot)


def plot_worst(summary: dict, scenario_set: str, table_path: Path, worst: int, plot: Path) -> None:
    """Draw the ``worst`` scenarios of a validation (highest cost first, ∞ included) and
    name each: index, family, start, plant, cost and status."""
    import pandas as pd

    from ..report.replay import plot_replays, worst_scenarios
    from ..tuning.replay import replay_scenarios

    table = pd.read_parquet(table_path)
    idx = worst_scenarios(table, summary["cost"], worst)
    reps = replay_scenarios(summary["gains_file"], scenario_set, idx, sim=summary["sim"],
                            seed=summary["seed"], stream="validation",
                            reach_distance=summary["reach_distance"])  # fmt: skip
    title = (f"{len(idx)} worst of {summary['n_scenarios']} validation scenarios of "
             f"'{summary['scenario_set']}' (seed {summary['seed']}): {summary['label']}, "
             f"{summary['controller']} p={summary['p']}, {summary['row']}")  # fmt: skip
    typer.echo(f"  wrote {plot_replays(reps, plot, title, summary['cost'])}")
