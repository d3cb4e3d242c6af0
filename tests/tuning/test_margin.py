"""The margin of an optimum flags a synthetic cliff, and finds its distance."""

from __future__ import annotations

import numpy as np
import pytest

from linterp.errors import LinterpError
from linterp.tuning.margin import STEPS, margin


def cliff(edge: float):
    """A bowl at (0.5, 0.8) with a cliff (divergence) where x0 exceeds ``edge``."""

    def cost(x):
        x = np.atleast_2d(x)
        bowl = 1e-2 + (x[:, 0] - 0.5) ** 2 + (x[:, 1] - 0.8) ** 2
        return np.where(x[:, 0] > edge, np.inf, bowl)

    return cost


def test_a_cliff_inside_the_ball_is_flagged():
    m = margin(cliff(0.502), [0.5, 0.8], ball=0.005)  # the ball reaches 0.5025
    assert m.flagged and np.isinf(m.worst_in_ball)
    down, up = m.distance["x0"]
    assert np.isinf(down)
    # the first probed step beyond 0.502/0.5 − 1 = 0.4 %
    assert up == STEPS[np.flatnonzero(STEPS > 0.004)[0]]
    assert m.distance["x1"] == (np.inf, np.inf)
    assert m.nearest() == up


def test_a_cliff_outside_the_ball_is_measured_not_flagged():
    m = margin(cliff(0.55), [0.5, 0.8], ball=0.005)
    assert not m.flagged and np.isfinite(m.worst_in_ball)
    assert m.worst_in_ball == pytest.approx(1e-2 + 0.0025**2 + 0.004**2)
    assert 0.09 <= m.distance["x0"][1] <= 0.12  # the cliff at +10 %


def test_a_jump_counts_as_a_cliff():
    def jump(x):
        x = np.atleast_2d(x)
        return np.where(x[:, 0] < 0.499, 5.0, 1e-3)

    m = margin(jump, [0.5], ball=0.005, cliff_factor=10.0)
    assert m.flagged and m.cliff_cost["x0"][0] == 5.0


def test_bad_arguments():
    with pytest.raises(LinterpError, match="ball"):
        margin(cliff(1.0), [0.5, 0.8], ball=0.0)
    with pytest.raises(LinterpError, match="no finite cost"):
        margin(cliff(0.4), [0.5, 0.8])
