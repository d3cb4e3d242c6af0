"""What a tuning run prints: its best run, median cost and divergences, in bounded memory.

:class:`RunningSummary` takes the chunks of a run in sim order and keeps only the best
run so far (the first one on ties, as ``numpy.argmin`` picks it), the number of diverged
runs and the largest finite cost. The median needs every cost, but not at once:
:func:`median` finds the exact middle order statistics in a few passes over the costs
(for ``linterp tune``, over the cost column of the table it has just written, one row
group at a time), so a run of any n summarises itself in memory that does not grow
with n. It equals ``numpy.median`` bit for bit (tests/tuning/test_summary.py).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ..core.cost import METRICS

__all__ = ["TuneSummary", "RunningSummary", "median", "order_statistic"]


@dataclass(frozen=True)
class TuneSummary:
    """The summary of one tuning run (what ``linterp tune`` prints)."""

    spec: object  # the RunSpec, with the run's final chunk plan
    extra: dict
    wall_time: float
    best: int  # sim index of the minimum-cost run
    best_cost: float
    best_params: dict[str, float]  # the gains of the best run
    best_draws: tuple[float, ...]  # its draws (roots), in spec.draw_columns order
    median: float
    finite_max: float | None  # the largest finite cost, None if none is finite
    n_diverged: int


class RunningSummary:
    """Best run, divergences and largest finite cost over chunks given in sim order."""

    def __init__(self, draw_columns: list[str]):
        self.draw_columns = list(draw_columns)
        self.best: int | None = None
        self.best_cost = np.nan
        self.best_row: dict[str, float] = {}
        self.n_diverged = 0
        self.finite_max: float | None = None

    def add(self, lo: int, part: dict[str, np.ndarray]) -> None:
        """Sims ``[lo, lo + rows)``: a chunk's output (draws, gains, metrics, diverged_at)."""
        cost = np.asarray(part["cost"])
        if cost.size == 0:
            return
        i = int(np.argmin(cost))  # the first NaN if any, as argmin over the whole run
        c = float(cost[i])
        if self.best is None or (
            not np.isnan(self.best_cost) and (np.isnan(c) or c < self.best_cost)
        ):
            skip = set(METRICS) | {"diverged_at"}
            self.best, self.best_cost = lo + i, c
            self.best_row = {k: float(v[i]) for k, v in part.items() if k not in skip}
        self.n_diverged += int(np.count_nonzero(np.asarray(part["diverged_at"]) >= 0))
        finite = cost[np.isfinite(cost)]
        if finite.size:
            top = float(finite.max())
            self.finite_max = top if self.finite_max is None else max(self.finite_max, top)

    def finish(self, spec, extra: dict, wall_time: float, median_cost: float) -> TuneSummary:
        draws = tuple(self.best_row[c] for c in self.draw_columns)
        params = {k: v for k, v in self.best_row.items() if k not in self.draw_columns}
        return TuneSummary(
            spec=spec,
            extra=dict(extra),
            wall_time=wall_time,
            best=int(self.best if self.best is not None else 0),
            best_cost=self.best_cost,
            best_params=params,
            best_draws=draws,
            median=median_cost,
            finite_max=self.finite_max,
            n_diverged=self.n_diverged,
        )


_SIGN = np.uint64(1 << 63)
_BITS = 16  # key bits resolved per pass: a histogram of 65536 counts


def _keys(x: np.ndarray) -> np.ndarray:
    """uint64 keys that sort as the float64 values do (negatives flipped, sign bit set on
    the rest); NaNs are handled before any key is made."""
    u = np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)
    return np.where(u & _SIGN, ~u, u | _SIGN)


def _value(key: np.uint64) -> float:
    u = np.uint64(key)
    u = u & ~_SIGN if u & _SIGN else ~u
    return float(np.array([u], dtype=np.uint64).view(np.float64)[0])


def order_statistic(
    batches: Callable[[], Iterable[np.ndarray]], k: int, limit: int = 1 << 18
) -> float:
    """The k-th smallest (0-based) of the values that ``batches()`` yields, exactly.

    Each pass calls ``batches()`` again and keeps only a histogram of the next 16 bits of
    the sortable keys of the candidates (those sharing the bits found so far); once at
    most ``limit`` candidates remain they are collected and partitioned. Memory: the
    histogram, ``limit`` values and one batch; the values must contain no NaN.
    """
    prefix, shift, left, count = 0, 64, int(k), None
    while True:
        if count is not None and count <= limit or shift == 0:
            picked = [q[(q >> np.uint64(shift)) == prefix] if shift < 64 else q
                      for q in map(_keys, batches())]  # fmt: skip
            cand = np.concatenate(picked) if picked else np.empty(0, np.uint64)
            return _value(np.partition(cand, left)[left])
        shift -= _BITS
        hist = np.zeros(1 << _BITS, dtype=np.int64)
        for q in map(_keys, batches()):
            if shift + _BITS < 64:
                q = q[(q >> np.uint64(shift + _BITS)) == prefix]
            digits = ((q >> np.uint64(shift)) & np.uint64((1 << _BITS) - 1)).astype(np.intp)
            hist += np.bincount(digits, minlength=1 << _BITS)
        cum = np.cumsum(hist)
        digit = int(np.searchsorted(cum, left, side="right"))
        left -= int(cum[digit - 1]) if digit else 0
        count = int(hist[digit])
        prefix = np.uint64((int(prefix) << _BITS) | digit)


def median(batches: Callable[[], Iterable[np.ndarray]], n: int, limit: int = 1 << 18) -> float:
    """``numpy.median`` of the ``n`` values that ``batches()`` yields, in bounded memory
    (:func:`order_statistic`): NaN if any value is NaN, as numpy gives."""
    if n < 1:
        return float("nan")
    if any(np.isnan(q).any() for q in batches()):
        return float("nan")
    if n <= limit:  # few values: one pass, numpy's own median
        return float(np.median(np.concatenate(list(batches()))))
    hi = order_statistic(batches, n // 2, limit)
    if n % 2:
        return hi
    lo = order_statistic(batches, n // 2 - 1, limit)
    return float(np.mean(np.array([lo, hi])))
