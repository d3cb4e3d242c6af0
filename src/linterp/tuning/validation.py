"""Held-out validation of tuned gains: one gain vector of a tuning file on fresh scenarios.

The scenarios come from the scenario set's validation stream, never used in tuning
(:mod:`linterp.scenario.sets`); the evaluation is :func:`linterp.tuning.robust.evaluate`
and the summary :func:`linterp.tuning.statistics.validation_summary` (cost distribution,
divergences, Clopper–Pearson bound on P(cost > threshold)). docs/robust-tuning.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._files import ensure_writable_dir
from .._version import library_versions
from ..errors import LinterpError
from ..io.kinds import GAINS_KINDS, read_table
from ..io.names import check_label
from ..io.results import family_of
from ..scenario.config import config_from_dict
from ..scenario.sets import VALIDATION_STREAM, load_scenario_set
from ..scenario.windows import parse_window
from .objectives import cost_column
from .robust import METRIC_COLUMNS, check_run, check_scenario_memory, evaluate
from .statistics import validation_summary
from .strata import family_summary

__all__ = ["validate_gains"]


def _pick_row(table, sim: int | None) -> tuple[int, str]:
    """The row of a gains table: ``sim`` N, or the best by the table's own objective
    (a candidates table's robust objective, else the tuning cost; never a NaN)."""
    if sim is not None:
        return table.row_of_sim(sim), f"sim {sim}"
    b = table.best_row()
    col = table.objective
    sim_b, val = int(table.df["sim"].iloc[b]), float(table.costs()[b])
    return b, f"best by {table.meta.get('objective', 'cost')} (sim {sim_b}, {col} {val:.4g})"


def _check_out(out: Path) -> None:
    """``out`` is a directory, or can be made one: its nearest existing ancestor is a
    writable directory (nothing is created; the write makes it, :func:`~linterp.io.
    results.write_validation`)."""
    if out.exists() or out.is_symlink():
        ensure_writable_dir(out)
        return
    base = out.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    ensure_writable_dir(base, "out")


def _status(table) -> np.ndarray:
    """Three outcomes: diverged, never_reached (never within the reach distance, so its
    reach cost is ∞) and ok."""
    never = np.where(table["reached_at"] < 0, "never_reached", "ok")
    return np.where(table["diverged_at"] >= 0, "diverged", never)


def _beside(summary: dict, costs, table, sset, window) -> None:
    """The summary's families, window and reversing shares (beside the cost)."""
    summary["families"] = family_summary(costs, table["family"].to_numpy(), sset.families)
    summary["window"] = window.label
    summary["reversing_share_mean"] = float(table["reversing_share"].mean())
    summary["reversing_share_max"] = float(table["reversing_share"].max())


def validate_gains(gains: Path, sim, scenario_set, n_scenarios, seed, cost, reach_distance,
                   threshold, confidence, label=None, out=None, mujoco=None,
                   window: str | None = None):  # fmt: skip
    """(summary dict, per-scenario DataFrame) of one gain vector on fresh scenarios;
    ``mujoco``: the MuJoCo plant's options, to validate on it (:mod:`.mujoco_eval`);
    ``window``: the named window of ``cost_window`` (default the tuning's, else the set's).

    With ``out``, that directory is created and proved writable after the inputs are
    read and checked and before any simulation (bad input creates nothing).
    """
    gains = Path(gains)
    if gains.is_dir():
        raise LinterpError(
            f"gains '{gains}' is a directory; give a tuning table (tune_*.parquet) or a "
            "robust *_candidates.parquet",
            param="gains",
        )
    check_label(label or gains.stem, gains.stem)
    table = read_table(gains, GAINS_KINDS, "gains")
    df, meta = table.df, table.meta
    sset = load_scenario_set(scenario_set)
    controller, p = meta["controller"], int(meta["p"])
    fam = family_of(meta)
    cols = fam.draw_columns(p)
    row, how = _pick_row(table, sim)
    draws = df[cols].to_numpy(dtype=float)[row : row + 1]
    cfg = config_from_dict(meta["config"])
    options = meta.get("antiwindup_options") or {}
    options = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    check_run(1, "sequential", None, reach_distance)
    check_scenario_memory(sset, 1, n_scenarios)
    if out is not None:  # proved writable without creating it: the write creates it
        _check_out(Path(out))
    window = parse_window(window or meta.get("window") or sset.window)
    res = evaluate(
        sset, fam, p, draws, cfg, n_scenarios=n_scenarios, seed=seed,
        stream=VALIDATION_STREAM, reach_distance=reach_distance, jobs=1,
        v_law=meta.get("v_law"), options=options, draw_columns=cols,
        window=None if window.kind == "common" else window, mujoco=mujoco,
    )  # fmt: skip
    c = res.matrix(cost_column(cost))[0]
    summary = validation_summary(c, res.matrix("diverged_at")[0] >= 0, threshold, confidence)
    scen = sset.draw(seed, n_scenarios, stream=VALIDATION_STREAM)
    table = _scenario_table(scen, res)
    gains_txt = {g: float(res.matrix(g)[0, 0]) for g in res.gain_columns}
    _beside(summary, c, table, sset, window)
    summary.update(
        label=label or f"{gains.stem}", gains_file=str(gains), row=how, controller=controller, p=p,
        sim=int(df["sim"].iloc[row]), gains=gains_txt, scenario_set=sset.name, seed=seed,
        stream=VALIDATION_STREAM, cost=cost,
        reach_distance=reach_distance, antiwindup=meta.get("antiwindup", "none"),
        saturated_share_mean=float(table["saturated_share"].mean()), wall_time_s=round(res.wall_time, 2),
        versions=library_versions(cfg.get("plant.kind"), scipy=True),  # scipy: Clopper-Pearson
    )  # fmt: skip
    if mujoco is not None:
        _on_mujoco(summary, table, mujoco, sset, scen)
    return summary, table


def _scenario_table(scen: list, res):
    """One row per validation scenario: what it is, its metrics, its status."""
    import pandas as pd

    table = pd.DataFrame({"scenario": np.arange(len(scen))})
    for col in ("kind", "family", "offset", "at_rest", "parameters", "disturbance_bound"):
        table[col] = [getattr(s, col) for s in scen]
    for k in METRIC_COLUMNS:  # the cost matrix's own per-scenario columns
        table[k] = res.matrix(k)[0]
    table["status"] = _status(table)
    return table


def _on_mujoco(summary: dict, table, options: dict, sset, scen) -> None:
    """The plant, its options and MuJoCo's version in the summary; each scenario's
    MuJoCo parameters in the table."""
    from .mujoco_eval import mujoco_members

    summary.update(plant="mujoco", plant_options=dict(options),
                   versions=library_versions("mujoco", scipy=True))  # fmt: skip
    for k, v in mujoco_members(sset, scen, options).items():
        table[k] = v
