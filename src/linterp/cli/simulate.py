"""``linterp simulate``: one closed-loop run, with given roots or a tuning table's gains."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import LinterpError
from ..tuning.spec import MAX_P
from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt, load_cli_config
from .tune import Family, VLaw

__all__ = ["simulate"]


def _roots(text: str, p: int):
    import numpy as np

    try:
        r = np.array([float(s) for s in text.split(",")])
    except ValueError:
        raise LinterpError(f"--roots must be numbers separated by commas; got {text!r}") from None
    if r.size != p + 1:
        raise LinterpError(f"--roots needs p+1 = {p + 1} values for --p {p}; got {r.size}")
    if not ((r > 0) & (r < 1)).all():
        raise LinterpError(f"--roots must lie in the open interval (0, 1); got {text!r}")
    return r


def _check_outputs(out: Path | None, plot: Path | None) -> None:
    from .._files import ensure_writable_file

    if out is not None:
        ensure_writable_file(out)
        if out.suffix.lower() not in (".parquet", ".csv"):
            raise LinterpError(f"--out must end in .parquet or .csv; got '{out}'")
    if plot is not None:
        from ..report.plots import figure_format

        ensure_writable_file(plot, "--plot")
        figure_format(plot, "--plot")


def _from_gains(path: Path, sim: int | None, controller: str | None, v_law: str | None):
    """(family, p, draws row, v_law, source) of run ``sim`` (default: the best) of a
    tuning table."""
    import numpy as np

    from ..io.results import family_of, read_tune

    df, meta = read_tune(path)
    fam = family_of(meta)
    if controller is not None and controller != fam.name:
        raise LinterpError(
            f"--controller {controller} differs from the gains file's controller {fam.name}"
        )
    if sim is None:
        sim = int(df["sim"].iloc[int(np.argmin(df["cost"].to_numpy()))])
    if not 0 <= sim < len(df):
        raise LinterpError(f"--sim must be in [0, {len(df) - 1}] for '{path}'; got {sim}")
    row = df[df["sim"] == sim].iloc[0]
    p = int(meta["p"])
    draws = np.array([[float(row[c]) for c in fam.draw_columns(p)]])
    law = v_law or (meta["v_law"] if fam.uses_v_law else "lsq")
    return fam, p, draws, law, f"{path.name} sim {sim} (its cost {row['cost']:.6g})"


def _controller(roots, p, gains, sim, controller, v_law, cfg, Ts):
    """(controller, p, text naming where its gains came from)."""
    import numpy as np

    from ..core.families import family

    options = {"theta_ref0": cfg.get("controller.theta_ref0")}
    if gains is not None:
        fam, p, draws, law, source = _from_gains(gains, sim, controller, v_law)
        return fam.build(draws, p, Ts, options | {"v_law": law}), p, source
    fam = family(controller or "li")
    if fam.name != "li":
        raise LinterpError(
            f"--controller {fam.name} needs --gains FILE (a tune_{fam.name}_p0.parquet)"
        )
    if p is None or roots is None:
        raise LinterpError("simulate needs --p and --roots, or --gains FILE")
    law = v_law or cfg.get("controller.v_law")
    ctrl = fam.build(np.atleast_2d(_roots(roots, p)), p, Ts, options | {"v_law": law})
    return ctrl, p, f"roots={roots}"


_Controller = Annotated[
    Family | None,
    typer.Option(help="Controller family; vfo and kanayama take their gains from --gains."),
]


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
):
    """One closed-loop run: the LI controller with given roots, or any family's gains from
    a tuning table (--gains, its best run, --best, or --sim N)."""
    from ..scenario.scenario import Scenario

    if sim is not None and best:
        raise LinterpError("give either --sim N or --best, not both")
    if (sim is not None or best) and gains is None:
        raise LinterpError(f"{'--sim' if sim is not None else '--best'} needs --gains FILE")
    cfg = load_cli_config(config, sets)
    scen = Scenario.from_config(cfg)
    _check_outputs(out, plot)
    law = v_law.value if v_law is not None else None
    fam = controller.value if controller is not None else None
    ctrl, p, source = _controller(roots, p, gains, sim, fam, law, cfg, scen.Ts)
    res = scen.run(ctrl, record=True)
    params = ", ".join(f"{k}={v[0]:.6g}" for k, v in ctrl.params().items())
    status = "diverged at step " + str(res.diverged_at[0]) if res.diverged[0] else "ok"
    name = getattr(ctrl, "v_law", None)
    typer.echo(
        f"simulate p={p} {source} ({params})" + (f" v_law={name}" if name else "") + "\n"
        f"  {scen.describe()}\n"
        f"  C^Φ = {res.cost:.6g}   IAE = {res.iae:.6g} m·s   ISE = {res.ise:.6g} m²·s"
        f"   effort = {res.effort:.6g}   status = {status}"
    )
    if out is not None:
        from ..io.results import write_run

        typer.echo(f"  wrote {write_run(res, out)}")
    if plot is not None:
        from ..report.plots import plot_run

        title = f"p = {p}: {params}" + (f"; V law {name}" if name else "") + f"; {scen.describe()}"
        typer.echo(f"  wrote {plot_run(res, plot, title=title)}")
