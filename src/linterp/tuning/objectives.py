"""Robust objectives: a statistic of each candidate's per-scenario costs.

A robust evaluation (:func:`linterp.tuning.robust.evaluate`) gives every candidate one
cost per scenario, C^Φ of eq. (25) from the reach point (``reach``) or from t = 0
(``whole``), or the IAE (``iae``). An :class:`Objective` ranks the candidates by the mean,
the maximum, a quantile or the CVaR of those S costs; an infeasible candidate (an
infinite cost somewhere, or too much saturation) gets +inf. docs/robust-tuning.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import LinterpError

__all__ = [
    "COST_KINDS",
    "Objective",
    "cost_column",
    "cvar",
    "objective_values",
    "parse_objective",
    "robust_objective",
]

COST_KINDS = ("reach", "whole", "iae", "window")


@dataclass(frozen=True)
class Objective:
    """mean, max, quantile:q (q ∈ [0, 1]) or cvar:α (α ∈ [0, 1)) of the scenario costs."""

    kind: str
    level: float | None = None

    @property
    def label(self) -> str:
        return self.kind if self.level is None else f"{self.kind}:{self.level:g}"


def parse_objective(text: str) -> Objective:
    """``mean``, ``max``, ``quantile:0.95`` or ``cvar:0.9`` → :class:`Objective`."""
    t = str(text).strip().lower()
    if t in ("mean", "max"):
        return Objective(t)
    kind, _, lev = t.partition(":")
    try:
        level = float(lev)
    except ValueError:
        level = math.nan
    if kind == "quantile" and 0.0 <= level <= 1.0:
        return Objective("quantile", level)
    if kind == "cvar" and 0.0 <= level < 1.0:
        return Objective("cvar", level)
    raise LinterpError(
        f"objective must be mean, max, quantile:q with q in [0, 1] or cvar:a with a in [0, 1); "
        f"got {text!r}",
        param="objective",
    )


def cvar(costs: np.ndarray, alpha: float) -> np.ndarray:
    """CVaR_α along the last axis: the mean of the worst (1 − α) share of the samples.

    With S samples and m = (1 − α)·S, the worst ⌊m⌋ samples count fully and the next one
    with weight m − ⌊m⌋ (the CVaR of the empirical distribution, Rockafellar & Uryasev);
    α = 0 is the mean, and m ≤ 1 gives the maximum.
    """
    c = -np.sort(-np.asarray(costs, dtype=float), axis=-1)  # descending
    S = c.shape[-1]
    m = (1.0 - alpha) * S
    full = int(math.floor(m + 1e-12))
    w = np.zeros(S)
    w[:full] = 1.0
    if full < S:
        w[full] = m - full
    with np.errstate(invalid="ignore"):  # inf·0 for the samples of weight 0
        terms = np.where(w > 0, c * w, 0.0)
    return terms.sum(axis=-1) / m


def objective_values(costs: np.ndarray, obj: Objective) -> np.ndarray:
    """The objective of each row of a (candidates, scenarios) cost matrix (inf stays inf)."""
    costs = np.asarray(costs, dtype=float)
    if obj.kind == "mean":
        return costs.mean(axis=-1)
    if obj.kind == "max":
        return costs.max(axis=-1)
    if obj.kind == "quantile":
        return np.quantile(costs, obj.level, axis=-1)
    return cvar(costs, obj.level)


def cost_column(cost: str) -> str:
    """The column of a per-scenario cost kind (reach, whole, iae); checks the name."""
    if cost not in COST_KINDS:
        raise LinterpError(
            f"cost must be one of {', '.join(COST_KINDS)}; got {cost!r}", param="cost"
        )
    return "iae" if cost == "iae" else f"cost_{cost}"  # window: the named window's cost


def robust_objective(C: np.ndarray, obj: Objective, feasible: np.ndarray) -> np.ndarray:
    """The objective per candidate; +inf for infeasible ones (never computed on inf)."""
    out = np.full(C.shape[0], np.inf)
    if feasible.any():
        out[feasible] = objective_values(C[feasible], obj)
    return out
