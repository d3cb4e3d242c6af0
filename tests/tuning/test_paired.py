"""Paired statistics of the leaderboard: Holm's correction against a hand computation,
the Wilcoxon test against scipy, the rank-biserial effect size by hand, and failures
ranked above every finite cost whatever value stands in for them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import wilcoxon

from linterp.errors import LinterpError
from linterp.tuning.paired import failures_last, holm, paired_test, rank_biserial


def test_holm_equals_a_hand_computation():
    # sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 = 0.04 -> max so far 0.06
    p = np.array([0.01, 0.04, 0.03, 0.005])
    np.testing.assert_allclose(holm(p), [0.03, 0.06, 0.06, 0.02], rtol=0, atol=1e-15)
    # capped at 1, and the step-down maximum carries the cap to the larger p
    np.testing.assert_allclose(holm(np.array([0.6, 0.5])), [1.0, 1.0], rtol=0, atol=0)
    # one test: no correction
    assert holm(np.array([0.2]))[0] == 0.2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 1), min_size=1, max_size=12))
def test_holm_properties(ps):
    p = np.array(ps)
    q = holm(p)
    m = p.size
    assert np.all(q >= p - 1e-15) and np.all(q <= 1.0)
    assert q[np.argmin(p)] == pytest.approx(min(1.0, m * p.min()))  # Bonferroni at the top
    order = np.argsort(p, kind="stable")
    assert np.all(np.diff(q[order]) >= 0)  # the adjusted p keep the order of the raw p
    assert np.all(q <= np.minimum(1.0, m * p) + 1e-15)  # never worse than Bonferroni


def test_holm_refuses_what_is_not_a_p_value():
    for bad in ([0.1, 1.5], [np.nan], [[0.1]]):
        with pytest.raises(LinterpError, match="p-values"):
            holm(np.array(bad))


def test_paired_test_equals_scipy_on_finite_costs():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.01, 0.1, 20)
    b = a * rng.uniform(0.9, 1.4, 20)
    res = paired_test(a, b)
    ref = wilcoxon(a, b, zero_method="wilcox")
    assert res["p"] == ref.pvalue and res["statistic"] == ref.statistic
    assert res["n"] == 20 and res["a_better"] + res["b_better"] == res["n_nonzero"] == 20
    assert res["a_better"] == int((a < b).sum())
    # symmetric in p, antisymmetric in the effect
    swap = paired_test(b, a)
    assert swap["p"] == res["p"] and swap["effect"] == -res["effect"]


def test_rank_biserial_equals_a_hand_computation():
    # d = b - a = [1, 2, -2, 4]: ranks of |d| 1, 2.5, 2.5, 4; R+ = 7.5, R- = 2.5
    a, b = np.array([1.0, 2.0, 3.0, 4.0]), np.array([2.0, 4.0, 1.0, 8.0])
    assert rank_biserial(a, b) == pytest.approx((7.5 - 2.5) / 10, abs=1e-15)
    # a zero difference is dropped: the same value with one tied pair appended
    assert rank_biserial(np.append(a, 5.0), np.append(b, 5.0)) == pytest.approx(0.5, abs=1e-15)
    assert rank_biserial(a, a) == 0.0
    assert rank_biserial(a, a + 1) == 1.0 and rank_biserial(a + 1, a) == -1.0


def test_a_failure_ranks_above_every_finite_difference():
    a = np.array([0.10, 0.20, 0.30, np.inf, 0.50, np.inf, 0.7, 0.8])
    b = np.array([0.12, 0.19, 0.33, 0.40, np.inf, np.inf, 0.9, 0.85])
    x, y = failures_last(a, b)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(y))
    assert x[3] == y[4] == x[5] == y[5] > 2 * 0.9  # one value for every failure
    d = np.abs(y - x)
    both_finite = np.isfinite(a) & np.isfinite(b)
    one_failed = np.isfinite(a) != np.isfinite(b)
    assert d[one_failed].min() > d[both_finite].max()
    # the choice of the stand-in does not matter beyond the bound: the same ranks
    res = paired_test(a, b)
    for big in (x[3] * 7, 1e12):
        xa = np.where(np.isfinite(a), a, big)
        xb = np.where(np.isfinite(b), b, big)
        assert wilcoxon(xa, xb, zero_method="wilcox").pvalue == pytest.approx(res["p"], abs=1e-15)
    assert res["n_nonzero"] == 7  # two failures tie and drop out
    assert res["a_better"] == 5 and res["b_better"] == 2


def test_failures_decide_the_test():
    # b fails in 10 of 12 scenarios where a finishes, and costs less in the other 2
    a = np.full(12, 1.0)
    b = np.array([0.5, 0.5] + [np.inf] * 10)
    res = paired_test(a, b)
    assert res["a_better"] == 10 and res["effect"] > 0.8 and res["p"] < 0.05


def test_equal_costs_cannot_differ():
    a = np.array([0.1, np.inf, 0.3])
    res = paired_test(a, a.copy())
    assert res["p"] == 1.0 and res["effect"] == 0.0 and res["n_nonzero"] == 0


def test_paired_test_refuses_unpaired_input():
    with pytest.raises(LinterpError, match="paired"):
        paired_test(np.ones(3), np.ones(4))
