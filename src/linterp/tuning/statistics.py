"""Statistics of held-out validation: exact binomial bounds on the exceedance rate.

A gain vector validated on n fresh scenarios (:mod:`linterp.tuning.validation`) exceeds
a cost threshold in k of them; :func:`exceedance_bound` bounds the true exceedance
probability from above (Clopper–Pearson), and :func:`validation_summary` gathers the
cost distribution, the divergences and that bound. docs/robust-tuning.md.
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError

__all__ = ["clopper_pearson", "exceedance_bound", "validation_summary"]


def clopper_pearson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided exact (Clopper–Pearson) interval of a binomial proportion k/n.

    Equals ``scipy.stats.binomtest(k, n).proportion_ci(confidence, method="exact")``
    (tested). The one-sided upper bound at confidence c is the two-sided upper end at
    2c − 1 (:func:`exceedance_bound`).
    """
    from scipy.stats import beta

    if not (0 <= k <= n and n >= 1):
        raise LinterpError(f"k must be in [0, n] and n >= 1; got k={k}, n={n}", param="k")
    if not 0 < confidence < 1:
        raise LinterpError(f"confidence must be in (0, 1); got {confidence!r}", param="confidence")
    a = 1.0 - confidence
    low = 0.0 if k == 0 else float(beta.ppf(a / 2, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1 - a / 2, k + 1, n - k))
    return low, high


def exceedance_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """One-sided upper bound U with P(p <= U) >= confidence for k exceedances in n fresh
    scenarios (Clopper–Pearson; with k = 0 it is 1 − (1 − confidence)^(1/n), the scenario
    approach's bound of Calafiore & Campi for a zero-violation validation)."""
    if not 0.5 < confidence < 1:
        raise LinterpError(
            f"confidence must be in (0.5, 1); got {confidence!r}", param="confidence"
        )
    return clopper_pearson(k, n, 2 * confidence - 1)[1]


def validation_summary(
    costs: np.ndarray, diverged: np.ndarray, threshold: float, confidence: float
) -> dict:
    """Cost distribution, divergences and the exceedance bound of one gain vector."""
    costs = np.asarray(costs, dtype=float)
    n = costs.size
    k = int((~(costs <= threshold)).sum())  # inf (diverged, never reached) exceeds
    fin = costs[np.isfinite(costs)]

    def q(level):  # "higher": an observed cost (diverged runs are +inf and sort last)
        return float(np.quantile(costs, level, method="higher"))

    return {
        "n_scenarios": n,
        "diverged": int(np.asarray(diverged).sum()),
        "infinite_cost": int(n - fin.size),
        "median": q(0.5),
        "p95": q(0.95),
        "max": float(costs.max()),
        "mean_finite": float(fin.mean()) if fin.size else float("inf"),
        "threshold": float(threshold),
        "exceedances": k,
        "exceedance_rate": k / n,
        "confidence": float(confidence),
        "exceedance_upper_bound": exceedance_bound(k, n, confidence),
    }
