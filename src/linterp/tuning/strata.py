"""Families as strata: an objective taken within each scenario family, then across them.

A scenario set groups its scenarios into families (:class:`~linterp.scenario.sets.
Families`: trajectory kind × start kind, or the set's own labels). A robust objective
(:mod:`linterp.tuning.objectives`: mean, max, quantile, CVaR of the per-scenario costs of
eq. 25) is then computed on each family's scenarios alone, and the families combine by
their maximum or by a weighted mean the set declares. A family the set flags as
unpassable (a reference no causal controller can follow within the actuator limits, such
as the square's corners) is reported beside the others but never enters the combined
value, so it cannot set the objective silently; a run that diverges there still makes
the candidate infeasible. docs/scenario-sets.md.
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError
from .objectives import Objective, objective_values

__all__ = ["family_labels", "family_values", "stratified_objective", "family_summary"]


def family_labels(scenarios) -> np.ndarray:
    """The family of each drawn scenario, (S,) strings."""
    return np.array([sc.family or sc.kind for sc in scenarios])


def _families_in(labels: np.ndarray) -> list[str]:
    """The families present, in order of first appearance (a stable column order)."""
    seen: dict[str, None] = {}
    for lab in labels:
        seen.setdefault(str(lab), None)
    return list(seen)


def family_values(C: np.ndarray, labels: np.ndarray, obj: Objective) -> dict[str, np.ndarray]:
    """{family: the objective of each candidate over that family's scenarios} (inf stays inf)."""
    C = np.atleast_2d(np.asarray(C, dtype=float))
    labels = np.asarray(labels)
    if labels.shape != (C.shape[1],):
        raise LinterpError(
            f"family labels have shape {labels.shape}; the matrix has {C.shape[1]} scenarios",
            param="labels",
        )
    return {f: objective_values(C[:, labels == f], obj) for f in _families_in(labels)}


def stratified_objective(C, labels, obj: Objective, families, diverged=None):
    """(combined objective per candidate, {family: per-candidate value}).

    Within each family, ``obj`` of the family's costs; across the passable families
    (those not in ``families.unpassable``), their maximum or their weighted mean
    (``families.aggregate``, ``families.weight``). A candidate is infeasible (+inf) if a
    passable family has an infinite cost, or if ``diverged`` (an (n, S) mask) is set in
    any scenario, unpassable ones included.
    """
    per = family_values(C, labels, obj)
    passable = [f for f in per if f not in families.unpassable]
    if not passable:
        raise LinterpError(
            "every family of the set is flagged unpassable; no objective is left", param="families"
        )
    stack = np.stack([per[f] for f in passable])  # (F, n)
    if families.aggregate == "max":
        combined = stack.max(axis=0)
    else:
        w = np.array([families.weight(f) for f in passable])
        if w.sum() <= 0:
            raise LinterpError("the passable families' weights sum to 0", param="families")
        with np.errstate(invalid="ignore"):  # inf·0 of a weight-0 family
            terms = np.where(w[:, None] > 0, stack * w[:, None], 0.0)
        combined = terms.sum(axis=0) / w.sum()
    if diverged is not None:
        combined = np.where(np.asarray(diverged).any(axis=1), np.inf, combined)
    return combined, per


def family_summary(costs, labels, families, objectives=("quantile:0.5", "cvar:0.9")) -> list:
    """Per family of one gain vector's validation costs: n, the objectives (a quantile
    as an observed cost, numpy's "higher"), never finite count and whether the set flags
    the family unpassable (rows of a report table)."""
    from .objectives import parse_objective

    costs = np.asarray(costs, dtype=float)
    labels = np.asarray(labels)
    rows = []
    for f in _families_in(labels):
        c = costs[labels == f]
        row = {"family": f, "n": int(c.size), "infinite": int((~np.isfinite(c)).sum())}
        for o in objectives:
            ob = parse_objective(o)
            if ob.kind == "quantile":  # an observed cost, so that all-inf gives inf, not NaN
                row[o] = float(np.quantile(c, ob.level, method="higher"))
            else:
                row[o] = float(objective_values(c[None, :], ob)[0])
        row["unpassable"] = f in families.unpassable
        rows.append(row)
    return rows
