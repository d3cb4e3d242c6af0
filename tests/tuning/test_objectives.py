"""Robust objectives against hand computations on a small cost matrix."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from linterp.errors import LinterpError
from linterp.tuning.objectives import cvar, objective_values, parse_objective, robust_objective

# two candidates, five scenarios
C = np.array([[1.0, 2.0, 3.0, 4.0, 10.0], [5.0, 5.0, 5.0, 5.0, 5.0]])


def test_mean_max_quantile_by_hand():
    assert objective_values(C, parse_objective("mean")).tolist() == [4.0, 5.0]
    assert objective_values(C, parse_objective("max")).tolist() == [10.0, 5.0]
    # linear quantile: position q·(S − 1) = 0.75·4 = 3 → the 4th smallest, 4.0
    assert objective_values(C, parse_objective("quantile:0.75")).tolist() == [4.0, 5.0]
    # 0.9·4 = 3.6 → 4 + 0.6·(10 − 4) = 7.6
    assert objective_values(C, parse_objective("quantile:0.9"))[0] == pytest.approx(7.6)


def test_cvar_by_hand():
    # α = 0.6: worst 40 % of 5 = 2 samples: (10 + 4)/2 = 7
    assert cvar(C, 0.6).tolist() == [7.0, 5.0]
    # α = 0.5: m = 2.5 → (10 + 4 + 0.5·3)/2.5 = 6.2
    assert cvar(C, 0.5)[0] == pytest.approx(6.2)
    # α = 0.9: m = 0.5 ≤ 1 → the maximum; α = 0 → the mean
    assert cvar(C, 0.9).tolist() == [10.0, 5.0]
    assert cvar(C, 0.0).tolist() == [4.0, 5.0]


def test_infeasible_rows_are_inf_and_never_evaluated():
    M = np.vstack([C, [1.0, np.inf, 1.0, 1.0, 1.0]])
    feas = np.isfinite(M).all(axis=1)
    out = robust_objective(M, parse_objective("cvar:0.9"), feas)
    assert out.tolist() == [10.0, 5.0, np.inf]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0, 1e3), min_size=1, max_size=40), st.floats(0, 0.99))
def test_cvar_between_quantile_and_max(values, alpha):
    x = np.array(values)
    c = cvar(x, alpha)
    assert x.mean() - 1e-9 * (1 + x.max()) <= c <= x.max() * (1 + 1e-12) + 1e-12
    # the mean of the worst share is at least the mean of any larger share
    assert c >= cvar(x, alpha / 2) - 1e-9 * (1 + x.max())


@pytest.mark.parametrize("bad", ["median", "cvar:1", "quantile:1.5", "cvar:x", ""])
def test_bad_objective(bad):
    with pytest.raises(LinterpError, match="^objective must be"):
        parse_objective(bad)
