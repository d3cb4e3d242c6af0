"""Paired comparisons of controllers on the same scenarios: Wilcoxon, Holm, effect size.

A benchmark runs every controller on the same scenarios, so two controllers' costs form
matched pairs. :func:`paired_test` compares one pair with the Wilcoxon signed-rank test
(``scipy.stats.wilcoxon``) and gives the matched-pairs rank-biserial correlation as the
effect size; :func:`holm` adjusts the p-values of a family of such tests (Holm's
step-down method). A failed run (diverged or never reached: a cost of +inf, or any
non-finite cost) takes part through :func:`failures_last`, a transform that keeps the
order of the costs and ranks every failure above every finite cost. docs/leaderboard.md.
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError

__all__ = ["failures_last", "holm", "paired_test", "rank_biserial"]


def failures_last(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``a`` and ``b`` with every non-finite cost (a failed run) replaced by one value
    F = 3·max|finite| + 1, the same for both.

    The order of the costs is kept, and any difference between a failure and a finite
    cost, F − x ≥ 2·max|finite| + 1, exceeds any difference |x − y| ≤ 2·max|finite| of two
    finite costs: in the signed-rank test a pair where only one run failed ranks above
    every pair where both finished, and among those pairs the one whose finite cost is
    smaller ranks higher. Two failures are a zero difference (a tie). Any F beyond that
    bound gives the same ranks, so the test does not depend on the choice (tested).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    finite = np.concatenate([a[np.isfinite(a)], b[np.isfinite(b)]])
    top = 3.0 * float(np.abs(finite).max()) + 1.0 if finite.size else 1.0
    return np.where(np.isfinite(a), a, top), np.where(np.isfinite(b), b, top)


def _signed_ranks(d: np.ndarray) -> tuple[float, float, int]:
    """(R⁺, R⁻, n) of the non-zero differences ``d``: average ranks of |d|, zeros dropped
    (Wilcoxon's own treatment of zero differences, scipy's ``zero_method="wilcox"``)."""
    from scipy.stats import rankdata

    d = d[d != 0]
    if d.size == 0:
        return 0.0, 0.0, 0
    r = rankdata(np.abs(d))
    return float(r[d > 0].sum()), float(r[d < 0].sum()), int(d.size)


def rank_biserial(a: np.ndarray, b: np.ndarray) -> float:
    """Matched-pairs rank-biserial correlation of costs ``a`` against ``b``:
    r = (R⁺ − R⁻)/(R⁺ + R⁻) over the differences d = b − a (zeros dropped, failures ranked
    last by :func:`failures_last`). r = 1: ``a`` costs less in every pair that differs;
    r = −1: ``b`` does; 0 when every pair ties. Kerby (2014), "The simple difference
    formula"."""
    x, y = failures_last(a, b)
    plus, minus, n = _signed_ranks(y - x)
    return 0.0 if n == 0 else (plus - minus) / (plus + minus)


def paired_test(a: np.ndarray, b: np.ndarray) -> dict:
    """Two-sided Wilcoxon signed-rank test of paired costs ``a`` and ``b`` (same
    scenarios, same order), failures ranked last (:func:`failures_last`), zero
    differences dropped. Returns n (pairs), n_nonzero, a_better and b_better (pairs where
    that side costs strictly less), the statistic and p-value of ``scipy.stats.wilcoxon``,
    and the rank-biserial effect size (> 0: ``a`` better). With no non-zero difference
    the two cannot differ: p = 1."""
    from scipy.stats import wilcoxon

    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise LinterpError(f"a and b must be paired 1-d arrays; got {a.shape} and {b.shape}",
                           param="a")  # fmt: skip
    x, y = failures_last(a, b)
    d = y - x
    out = {"n": int(a.size), "n_nonzero": int((d != 0).sum()),
           "a_better": int((d > 0).sum()), "b_better": int((d < 0).sum())}  # fmt: skip
    if out["n_nonzero"] == 0:
        return {**out, "statistic": 0.0, "p": 1.0, "effect": 0.0}
    res = wilcoxon(x, y, zero_method="wilcox", alternative="two-sided")
    return {**out, "statistic": float(res.statistic), "p": float(res.pvalue),
            "effect": rank_biserial(a, b)}  # fmt: skip


def holm(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjusted p-values of one family of m tests: sorted ascending,
    p̃₍ᵢ₎ = max over j ≤ i of min(1, (m − j + 1)·p₍ⱼ₎), returned in the input order.
    Rejecting where p̃ < α controls the family-wise error rate at α (Holm 1979)."""
    p = np.asarray(p, dtype=float)
    if p.ndim != 1 or np.any(np.isnan(p)) or np.any((p < 0) | (p > 1)):
        raise LinterpError("p must be a 1-d array of p-values in [0, 1]", param="p")
    m = p.size
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted = np.empty(m)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted
