"""The run summary in bounded memory: exact order statistics and the streamed best run."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linterp.tuning.summary import RunningSummary, median, order_statistic


def _batches(x: np.ndarray, size: int):
    return lambda: (x[i : i + size] for i in range(0, len(x), size))


def _costs(rng, n: int) -> np.ndarray:
    """Costs as a tuning produces them: positive, many +inf (diverged), some exact ties."""
    x = rng.lognormal(-5, 2, n)
    x[rng.random(n) < 0.2] = np.inf
    x[rng.random(n) < 0.05] = x[0]
    return x


@pytest.mark.parametrize("n", [1, 2, 7, 64, 65, 1000, 4097])
@pytest.mark.parametrize("limit", [4, 64, 1 << 18])
def test_median_equals_numpy_bit_for_bit(n, limit):
    x = _costs(np.random.default_rng(n), n)
    got = median(_batches(x, 33), n, limit=limit)
    assert np.float64(got).tobytes() == np.median(x).tobytes()


@given(
    st.lists(st.floats(allow_nan=False, allow_infinity=True, width=64), min_size=1, max_size=300),
    st.integers(1, 50),
)
@settings(max_examples=150, deadline=None)
def test_order_statistics_are_exact_for_any_floats(values, size):
    x = np.array(values, dtype=float)
    ordered = np.sort(x)
    for k in {0, len(x) // 2, len(x) - 1}:
        got = order_statistic(_batches(x, size), k, limit=2)
        assert got == ordered[k]  # -0.0 == 0.0: either is the k-th value
    assert median(_batches(x, size), len(x), limit=3) == np.median(x)


def test_median_of_costs_with_a_nan_is_nan_as_numpy_gives():
    x = np.array([0.3, np.nan, 0.1, 0.2])
    assert np.isnan(median(_batches(x, 2), 4, limit=1)) and np.isnan(np.median(x))


@pytest.mark.parametrize("chunk", [1, 3, 10, 999])
def test_running_summary_picks_the_first_best_run_as_argmin_does(chunk):
    rng = np.random.default_rng(chunk)
    n = 200
    cost = _costs(rng, n)
    cost[[17, 150]] = cost.min() / 2  # a tie for the best: the first one wins
    part = {
        "r1": rng.random(n),
        "k": rng.random(n),
        "cost": cost,
        "iae": cost,
        "ise": cost,
        "effort": cost,
        "diverged_at": np.where(np.isinf(cost), 5, -1),
    }
    stats = RunningSummary(["r1"])
    for lo in range(0, n, chunk):
        stats.add(lo, {k: v[lo : lo + chunk] for k, v in part.items()})
    s = stats.finish(None, {}, 1.0, 0.0)
    assert s.best == int(np.argmin(cost)) == 17
    assert s.best_cost == cost[17] and s.best_draws == (part["r1"][17],)
    assert s.best_params == {"k": part["k"][17]}
    assert s.n_diverged == int(np.isinf(cost).sum())
    assert s.finite_max == cost[np.isfinite(cost)].max()
