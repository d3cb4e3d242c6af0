"""``simulate``: one closed-loop run, with given roots or a tuning table's gains."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import LinterpError
from ._common import DEFAULT_CONFIG, config_of

__all__ = ["SimulateRun", "simulate"]


@dataclass
class SimulateRun:
    """What ``simulate`` ran: the recorded result, the scenario, p, the controller's
    parameters, where the gains came from and the per-step table written (or None)."""

    result: object  # a SimulationResult of batch 1
    scenario: object
    p: int
    controller: object
    source: str
    path: Path | None = None


def _roots(text: str, p: int):
    import numpy as np

    try:
        r = np.array([float(s) for s in text.split(",")])
    except ValueError:
        raise LinterpError(
            f"roots must be numbers separated by commas; got {text!r}", param="roots"
        ) from None
    if r.size != p + 1:
        raise LinterpError(
            f"roots needs p+1 = {p + 1} values for `p` {p}; got {r.size}", param="roots"
        )
    if not ((r > 0) & (r < 1)).all():
        raise LinterpError(
            f"roots must lie in the open interval (0, 1); got {text!r}", param="roots"
        )
    return r


def _from_gains(path: Path, sim: int | None, controller: str | None, v_law: str | None):
    """(family, p, draws row, v_law, source) of run ``sim`` (default: the best by the
    table's own objective) of a table of gains (:data:`~linterp.io.kinds.GAINS_KINDS`)."""
    import numpy as np

    from ..io.kinds import GAINS_KINDS, read_table
    from ..io.results import family_of

    table = read_table(path, GAINS_KINDS, "gains")
    df, meta = table.df, table.meta
    fam = family_of(meta)
    if controller is not None and controller != fam.name:
        raise LinterpError(
            f"controller {controller} differs from the gains file's controller {fam.name}",
            param="controller",
        )
    i = table.best_row() if sim is None else table.row_of_sim(sim)
    row = df.iloc[i]
    p = int(meta["p"])
    draws = np.array([[float(row[c]) for c in fam.draw_columns(p)]])
    law = v_law or (meta["v_law"] if fam.uses_v_law else "lsq")
    what = f"its {table.objective}" if table.objective != "cost" else "its cost"
    source = f"{path.name} sim {int(row['sim'])} ({what} {row[table.objective]:.6g})"
    return fam, p, draws, law, source


def _controller(roots, p, gains, sim, controller, v_law, cfg, Ts):
    """(controller, p, text naming where its gains came from)."""
    import numpy as np

    from ..core.families import family

    options = {"theta_ref0": cfg.get("controller.theta_ref0")}
    if gains is not None:
        if roots is not None:
            raise LinterpError("roots cannot be given with `gains` FILE", param="roots")
        given = p
        fam, p, draws, law, source = _from_gains(Path(gains), sim, controller, v_law)
        if given is not None and given != p:
            raise LinterpError(
                f"p {given} differs from the gains file's p = {p}; leave it out", param="p"
            )
        return fam.build(draws, p, Ts, options | {"v_law": law}), p, source
    fam = family(controller or "li")
    if fam.name != "li":
        raise LinterpError(
            f"controller {fam.name} needs `gains` FILE (a tune_{fam.name}_p0.parquet)",
            param="controller",
        )
    if p is None or roots is None:
        raise LinterpError("simulate needs `p` and `roots`, or `gains` FILE")
    law = v_law or cfg.get("controller.v_law")
    ctrl = fam.build(np.atleast_2d(_roots(roots, p)), p, Ts, options | {"v_law": law})
    return ctrl, p, f"roots={roots}"


def _check_out(out) -> None:
    from .._files import ensure_writable_file

    if out is not None:
        ensure_writable_file(out)
        if Path(out).suffix.lower() not in (".parquet", ".csv"):
            raise LinterpError(f"out must end in .parquet or .csv; got '{out}'", param="out")


def simulate(
    *,
    p: int | None = None,
    roots: str | None = None,
    gains: str | Path | None = None,
    sim: int | None = None,
    controller: str | None = None,
    v_law: str | None = None,
    config=DEFAULT_CONFIG,
    sets: Sequence[str] = (),
    out: str | Path | None = None,
) -> SimulateRun:
    """One recorded closed-loop run of the config's scenario: the LI controller with p and
    its p + 1 ``roots`` (``"0.9,0.92"``), or any family's gains from a tuning table
    (``gains``, its best run or row ``sim``). With ``out`` (.parquet or .csv) the
    per-step table is written there."""
    from ..scenario.scenario import Scenario

    if sim is not None and gains is None:
        raise LinterpError("sim needs `gains` FILE", param="sim")
    cfg = config_of(config, sets)
    scen = Scenario.from_config(cfg)
    _check_out(out)
    ctrl, p, source = _controller(roots, p, gains, sim, controller, v_law, cfg, scen.Ts)
    res = scen.run(ctrl, record=True)
    path = None
    if out is not None:
        from ..io.results import write_run

        path = write_run(res, out)
    return SimulateRun(res, scen, p, ctrl, source, path)
