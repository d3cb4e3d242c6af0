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


def test_a_capped_ball_keeps_the_centre_and_the_axes_and_is_seeded():
    """Above the cap the ball is the centre, the 2d axis points and seeded corners; at or
    below it, the whole grid {-b, 0, b}^d as before."""
    from linterp.tuning.margin import ball_grid

    full = ball_grid(3, 0.005, max_points=81)
    assert full.shape == (27, 3)
    capped = ball_grid(7, 0.005, max_points=81, seed=3)
    assert capped.shape == (81, 7)
    assert np.all(capped[0] == 0)
    np.testing.assert_array_equal(capped[1:15], np.vstack([-0.005 * np.eye(7), 0.005 * np.eye(7)]))
    assert np.all(np.abs(capped[15:]) == 0.005)  # corners of the cube
    np.testing.assert_array_equal(capped, ball_grid(7, 0.005, max_points=81, seed=3))
    assert not np.array_equal(capped, ball_grid(7, 0.005, max_points=81, seed=4))


def test_a_capped_ball_still_flags_a_cliff_on_an_axis():
    """A cliff 0.3 % along the sixth of seven axes lies inside the 0.5 % ball: the capped
    probe's axis points find it."""
    x0 = np.full(7, 0.5)

    def cost(points):
        rel = points[:, 5] / x0[5] - 1.0
        return np.where(rel > 0.003, np.inf, 1.0 + np.sum((points - x0) ** 2, axis=1))

    m = margin(cost, x0, max_ball_points=81, seed=0)
    assert m.flagged and not np.isfinite(m.worst_in_ball)
