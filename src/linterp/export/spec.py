"""The controller to export: one row of a tuning table, rebuilt as a linterp controller.

A tuning table (``linterp tune``) holds one row per simulated gain set and, in its
metadata, the full config of the scenario it was tuned on. :func:`load_spec` picks a row
(the minimum-cost one, or a given ``sim``) and returns an :class:`ExportSpec`: the gains
exactly as the table stores them (the very numbers that were simulated), the roots they
came from, the scenario config and a batch-1 controller built from them.

The exported C step is the closed loop's own (``linterp.native``'s ``li_step``,
``vfo_step``, ``kanayama_step``), stand-still hold included, so the spec carries the hold
threshold δ of the tuned controller too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from linterp.core.controllers import HOLD
from linterp.errors import LinterpError
from linterp.export.trackers import KINDS as TRACKER_KINDS
from linterp.export.trackers import PARAMS_ONLY, gains_names

__all__ = ["ExportSpec", "load_spec", "KINDS"]

# controller family -> stem of its parameter files (json/toml/yaml) and C prefix of its step
KINDS = {
    "li": ("linterp_li", "li"),
    "vfo": ("linterp_vfo", "vfo"),
    "kanayama": ("linterp_kanayama", "kanayama"),
}
KINDS.update(TRACKER_KINDS)
KINDS.update({k: (f"linterp_{k}", k) for k in PARAMS_ONLY})

# LinearInterpolation keywords an export may add (anti-windup: our extension, not the
# paper's; tuning never uses them, so the default is the tuned controller itself)
LI_OPTIONS = ("antiwindup", "limits", "clamp", "gate", "saturate_output")


@dataclass(frozen=True)
class ExportSpec:
    """Everything the generators need about one exported controller."""

    kind: str  # "li", "vfo" or "kanayama"
    source: str  # the table's path as given
    sim: int
    cost: float
    gains: dict  # name -> float (li: k, K1..Kp; vfo: k_p, k_a; kanayama: K_x, K_y, K_theta)
    draws: dict  # the table's drawn columns: li r1..r_{p+1} (the roots); baselines their gains
    Ts: float
    config: dict
    version: str  # linterp version that wrote the table
    v_law: str = "lsq"
    # what `cost` is: C^Φ of the tuning run, or a robust objective for a gains file
    cost_label: str = "C^Φ"
    theta_ref0: str = "state"
    options: dict = field(default_factory=dict)  # LinearInterpolation anti-windup keywords
    hold: float | None = HOLD  # li: the stand-still fraction η the table was tuned with
    hold_delta: float = 0.0  # li: δ = η·s in m, s the scenario reference's step_scale

    @property
    def p(self) -> int:
        return sum(1 for g in self.gains if g.startswith("K") and g[1:].isdigit())

    @property
    def stem(self) -> str:
        return KINDS[self.kind][0]

    @property
    def prefix(self) -> str:
        return KINDS[self.kind][1]

    def controller(self):
        """The batch-1 linterp controller with exactly these gains (validates them): the
        Python twin of the exported C step, with the tuned stand-still hold (``hold`` of
        LinearInterpolation; the C step gets its threshold as ``hold_delta``)."""
        from linterp.core.baselines import VFO, Kanayama
        from linterp.core.controllers import LinearInterpolation

        g = self.gains
        if self.kind == "vfo":
            return VFO([g["k_p"]], [g["k_a"]], self.Ts)
        if self.kind == "kanayama":
            return Kanayama([g["K_x"]], [g["K_y"]], [g["K_theta"]], self.Ts)
        if self.kind in TRACKER_KINDS or self.kind in PARAMS_ONLY:
            from linterp.export.trackers import controller

            return controller(self.kind, g, self.Ts)
        K = np.array([[g[f"K{j + 1}"] for j in range(self.p)]]).reshape(1, self.p)
        return LinearInterpolation(
            k=np.array([g["k"]]),
            K=K,
            Ts=self.Ts,
            v_law=self.v_law,
            theta_ref0=self.theta_ref0,
            **{**self.options, "hold": self.hold},
        )


def _pick_row(table, sim: int | None, best: bool | None) -> int:
    """Row index of the requested simulation (``sim``) or of the best one by the table's
    own objective (:meth:`~linterp.io.kinds.Table.best_row`: never a NaN)."""
    if sim is not None and best:
        raise LinterpError("give either --sim N or --best, not both", param="sim")
    if sim is None:
        return table.best_row()
    if isinstance(sim, bool) or not isinstance(sim, int | np.integer):
        raise LinterpError(f"sim must be an integer; got {sim!r}", param="sim")
    sims = table.df["sim"].to_numpy()
    if not (sims == sim).any():
        raise LinterpError(
            f"sim must be one of the table's sims, {sims.min()}..{sims.max()}; got {sim}",
            param="sim",
        )
    return table.row_of_sim(int(sim))


def _li_options(options: dict | None) -> dict:
    opts = dict(options or {})
    bad = sorted(set(opts) - set(LI_OPTIONS))
    if bad:
        raise LinterpError(f"options must be among {', '.join(LI_OPTIONS)}; got {bad[0]!r}")
    if opts.get("antiwindup", "none") == "none":
        opts.pop("antiwindup", None)
    return {k: v for k, v in opts.items() if v is not None and v is not False}


def _export_options(options: dict | None, kind: str, config: dict, path) -> dict:
    """The LI options of an export; ``saturate_output`` None (``linterp export``'s default)
    turns the output limits on, at the tuned plant's limits unless ``limits`` is given."""
    options = dict(options or {})
    default_limits = "saturate_output" in options and options["saturate_output"] is None
    opts = _li_options(options)
    if opts and kind != "li":
        raise LinterpError(f"anti-windup options apply to the li controller; '{path}' is {kind}")
    if default_limits and kind == "li":
        opts["saturate_output"] = True
    if opts.get("saturate_output") and "limits" not in opts:
        opts["limits"] = plant_limits(config)
    return opts


def plant_limits(config: dict) -> tuple[float, float]:
    """(V_max m/s, W_max rad/s) of the tuned scenario's plant: its ``u_max``, ``w_max``,
    or the Pioneer model's own command limits (0.75 m/s, 1.745 rad/s) where it has none."""
    from linterp.plants import Pioneer

    plant, ref = config.get("plant", {}), Pioneer()
    return (float(plant.get("u_max") or ref.u_max), float(plant.get("w_max") or ref.w_max))


def _hold_delta(config: dict) -> float:
    """δ = η·s of the tuned controller on its scenario (LinearInterpolation._held): η the
    stand-still fraction, s the reference's largest step in m."""
    from linterp.scenario import Scenario

    return float(HOLD * Scenario.from_config(config).reference.step_scale)


def _gain_names(kind: str) -> tuple[str, ...]:
    """The gain columns of a baseline's or a tracker's table."""
    if kind in TRACKER_KINDS or kind in PARAMS_ONLY:
        return gains_names(kind)
    return ("k_p", "k_a") if kind == "vfo" else ("K_x", "K_y", "K_theta")


# the table's columns that are neither draws nor gains (the last four: the run's identity)
_NOT_DRAWS = {"sim", "cost", "iae", "ise", "effort", "status", "diverged_at", "p", "v_law",
              "controller", "scenario"}  # fmt: skip


def load_spec(
    path: str | Path,
    *,
    sim: int | None = None,
    best: bool | None = None,
    options: dict | None = None,
) -> ExportSpec:
    """The :class:`ExportSpec` of row ``sim`` (or the minimum-cost row) of a tuning table.

    ``best`` None or True picks the minimum-cost row when no ``sim`` is given; ``sim``
    together with ``best=True`` is an error, ``best=False`` without ``sim`` too.

    ``options`` adds LinearInterpolation anti-windup keywords (li tables only).
    """
    from linterp.io.kinds import GAINS_KINDS, read_table

    table = read_table(path, GAINS_KINDS, "from")
    df, meta = table.df, table.meta
    kind = meta.get("controller", "li")
    if kind not in KINDS:
        raise LinterpError(
            f"controller of '{path}' must be one of {', '.join(KINDS)}; got {kind!r}"
        )
    if best is False and sim is None:
        raise LinterpError("give --sim N or --best (the minimum-cost run)")
    i = _pick_row(table, sim, best)
    row = df.iloc[i]
    if "status" in df.columns and row["status"] != "ok":
        raise LinterpError(
            f"sim {int(row['sim'])} of '{path}' diverged at sample {int(row['diverged_at'])}; "
            "export a run that did not diverge"
        )
    cfg = meta["config"]
    if kind == "li":
        p = int(meta["p"])
        gains = {"k": float(row["k"])} | {f"K{j}": float(row[f"K{j}"]) for j in range(1, p + 1)}
        draw = meta.get("draw_columns") or [f"r{j}" for j in range(1, p + 2)]  # rho, phi: a pair
    else:
        gains = {g: float(row[g]) for g in _gain_names(kind)}
        draw = meta.get("draw_columns") or [c for c in df.columns if c not in _NOT_DRAWS]
    opts = _export_options(options, kind, meta["config"], path)
    spec = ExportSpec(
        kind=kind,
        source=str(path),
        sim=int(row["sim"]),
        cost=float(row[table.objective]),
        gains=gains,
        draws={c: float(row[c]) for c in draw},
        Ts=float(cfg["simulation"]["Ts"]),
        config=cfg,
        version=str(meta.get("version", "not recorded")),
        cost_label=_cost_label(meta),
        v_law=str(meta.get("v_law", "lsq")),
        theta_ref0=str(cfg.get("controller", {}).get("theta_ref0", "state")),
        options=opts,
        hold_delta=_hold_delta(cfg) if kind == "li" else 0.0,
    )
    spec.controller()  # validates gains and options now, with the library's message
    return spec


def _cost_label(meta: dict) -> str:
    """The name of a table's ``cost`` column: C^Φ of eq. (25) for a tuning table; for a
    gains file exported from robust tuning, its objective over the scenarios."""
    obj = meta.get("exported_objective")
    if obj is None:
        return "C^Φ"
    return f"{obj} of the per-scenario {meta.get('cost', 'reach')} cost over {meta.get('n_scenarios', 'S')} scenarios"
