"""Held-out validation arithmetic: Clopper–Pearson against scipy, the summary."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binomtest

from linterp.errors import LinterpError
from linterp.tuning.statistics import clopper_pearson, exceedance_bound, validation_summary


@pytest.mark.parametrize("n", [1, 7, 100, 1000])
@pytest.mark.parametrize("conf", [0.8, 0.95, 0.99])
def test_clopper_pearson_equals_scipy(n, conf):
    # scipy solves for the ends with a root finder (absolute tolerance ~1e-12); we take
    # beta quantiles: the two agree to 1e-9 relative
    for k in sorted({0, 1, n // 3, n - 1, n}):
        if not 0 <= k <= n:
            continue
        ci = binomtest(k, n).proportion_ci(confidence_level=conf, method="exact")
        low, high = clopper_pearson(k, n, conf)
        assert low == pytest.approx(ci.low, rel=1e-9, abs=1e-12)
        assert high == pytest.approx(ci.high, rel=1e-9, abs=1e-12)
        one = binomtest(k, n).proportion_ci(confidence_level=2 * conf - 1, method="exact")
        assert exceedance_bound(k, n, conf) == pytest.approx(one.high, rel=1e-9)


def test_zero_exceedances_closed_form():
    # P(0 exceedances | p = U) = (1 − U)^n = 1 − c  ⇒  U = 1 − (1 − c)^(1/n)
    for n in (10, 459, 1000):
        assert exceedance_bound(0, n, 0.99) == pytest.approx(1 - 0.01 ** (1 / n), rel=1e-10)


def test_bad_inputs():
    with pytest.raises(LinterpError, match=r"k must be in \[0, n\]"):
        clopper_pearson(5, 3)
    with pytest.raises(LinterpError, match="confidence"):
        exceedance_bound(0, 10, 0.3)


def test_summary_counts_infinite_costs_as_exceedances():
    c = np.array([0.1, 0.2, 0.3, np.inf, 0.9])
    s = validation_summary(c, np.array([0, 0, 0, 1, 0], bool), threshold=0.5, confidence=0.95)
    assert (s["exceedances"], s["diverged"], s["infinite_cost"]) == (2, 1, 1)
    assert s["median"] == 0.3 and s["p95"] == np.inf and s["mean_finite"] == pytest.approx(0.375)
