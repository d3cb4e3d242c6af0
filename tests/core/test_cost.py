"""Costs: eq. (25) C^Φ over the cost window, IAE, ISE and control effort."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import TABLE1_POSE0, TABLE1_SPEEDS0, TS

import linterp as L
from linterp.core.cost import CostAccumulator, cumulative_cost


def cost_eq25(x, y, x_ref, y_ref, start: int = 0):
    """Eq. (25) written out from recorded samples: the test's own oracle."""
    e2 = (np.asarray(x) - x_ref) ** 2 + (np.asarray(y) - y_ref) ** 2
    return 0.5 * e2[start:].sum(axis=0)


def direct_metrics(res, start):
    """The four metrics by direct numpy formulas from recorded states and controls."""
    ex, ey = res.errors
    e2 = ex**2 + ey**2
    out = {
        "cost": 0.5 * e2[start:].sum(axis=0),  # eq. (25)
        "iae": np.sqrt(e2[start:]).sum(axis=0) * res.Ts,
        "ise": e2[start:].sum(axis=0) * res.Ts,
        # controls exist for samples 0..N−1: those inside the window count
        "effort": (res.V[start:] ** 2 + res.W[start:] ** 2).sum(axis=0) * res.Ts,
    }
    return out


@pytest.fixture(scope="module")
def pioneer_run(table1_reference):
    roots = np.random.default_rng(9).uniform(0.88, 0.99, size=(5, 2))
    ctrl = L.LinearInterpolation.from_roots(roots, TS)
    return ctrl, table1_reference


def test_eq25_from_states_equals_online_accumulator(pioneer_run):
    ctrl, ref = pioneer_run
    res = L.simulate(ctrl, L.Pioneer(), ref, TABLE1_POSE0, 200, speeds0=TABLE1_SPEEDS0)
    assert (res.window_start == 0).all()
    direct = direct_metrics(res, 0)
    for m, v in direct.items():
        np.testing.assert_allclose(getattr(res, m), v, rtol=1e-12, err_msg=m)
    np.testing.assert_allclose(
        cost_eq25(res.states[:, 0], res.states[:, 1], res.x_ref[:, None], res.y_ref[:, None]),
        res.cost,
        rtol=1e-12,
    )
    np.testing.assert_allclose(res.cumulative_cost()[-1], res.cost, rtol=1e-12)
    # the running cost is non-decreasing (a sum of squares)
    assert (np.diff(res.cumulative_cost(), axis=0) >= 0).all()


@pytest.mark.parametrize(("start_time", "expected"), [(0.0, 0), (2.5, 25), (2.55, 26), (0.09, 1)])
def test_window_from_start_time(pioneer_run, start_time, expected):
    ctrl, ref = pioneer_run
    res = L.simulate(
        ctrl,
        L.Pioneer(),
        ref,
        TABLE1_POSE0,
        100,
        speeds0=TABLE1_SPEEDS0,
        window=L.CostWindow(start_time=start_time),
    )
    # the window opens at the first sample t_n = n·Ts ≥ start_time
    assert (res.window_start == expected).all()
    for m, v in direct_metrics(res, expected).items():
        np.testing.assert_allclose(getattr(res, m), v, rtol=1e-12, err_msg=m)
    ex, ey = res.errors
    half_e2 = 0.5 * (ex**2 + ey**2)
    half_e2[:expected] = 0.0
    np.testing.assert_allclose(res.cumulative_cost(), np.cumsum(half_e2, axis=0), rtol=1e-12)


def test_window_from_reach_distance():
    # start 1 m beside a straight line: the p = 0 controller's error shrinks by k per
    # step (e_n = k^n e_0 on the kinematic plant), so it first falls to 0.2 m at
    # n = ceil(ln 0.2 / ln k); the window then stays open
    ref = L.line(TS, 10.0, speed=0.2)
    ks = np.array([0.5, 0.8, 0.9])
    ctrl = L.LinearInterpolation(k=ks, K=np.zeros((3, 0)), Ts=TS)
    window = L.CostWindow(reach_distance=0.2)
    res = L.simulate(ctrl, L.Kinematic(), ref, (0.0, 1.0, 0.0), window=window)
    expected = np.ceil(np.log(0.2) / np.log(ks) - 1e-9).astype(int)
    np.testing.assert_array_equal(res.window_start, expected)
    ex, ey = res.errors
    dist = np.hypot(ex, ey)
    for b, s in enumerate(expected):
        assert dist[s, b] <= 0.2 < dist[s - 1, b]
        assert res.cost[b] == pytest.approx(0.5 * (dist[s:, b] ** 2).sum(), rel=1e-12)
    for m, v in direct_metrics(res, 0).items():  # sanity: the full sum is larger
        assert (v >= getattr(res, m)).all()


def test_window_stays_open_when_error_grows_again():
    acc = CostAccumulator(L.CostWindow(reach_distance=0.1), 1, TS)
    e2 = [0.04, 0.005, 0.04, 0.09]  # errors 0.2, 0.07, 0.2, 0.3 m
    for n, e in enumerate(e2):
        acc.add_sample(n, np.array([e]), np.array([True]))
    assert acc.start[0] == 1
    out = acc.finish(np.array([False]))
    assert out["cost"][0] == pytest.approx(0.5 * (0.005 + 0.04 + 0.09), rel=1e-15)
    assert out["iae"][0] == pytest.approx(TS * np.sqrt(e2[1:]).sum(), rel=1e-15)


def test_window_start_time_and_reach_distance_combined():
    ref = L.line(TS, 10.0, speed=0.2)
    ctrl = L.LinearInterpolation(k=[0.5], K=np.zeros((1, 0)), Ts=TS)
    # reach 0.2 m happens at n = 3, but not before t = 1 s: the window opens at n = 10
    res = L.simulate(
        ctrl,
        L.Kinematic(),
        ref,
        (0.0, 1.0, 0.0),
        window=L.CostWindow(start_time=1.0, reach_distance=0.2),
    )
    assert res.window_start[0] == 10
    ex, ey = res.errors
    assert res.cost == pytest.approx(0.5 * (ex[10:, 0] ** 2 + ey[10:, 0] ** 2).sum(), rel=1e-12)


def test_never_reached_gives_inf_and_minus_one():
    ref = L.line(TS, 2.0, speed=0.2)
    ctrl = L.LinearInterpolation(k=[0.99], K=np.zeros((1, 0)), Ts=TS)
    res = L.simulate(
        ctrl, L.Kinematic(), ref, (0.0, 1.0, 0.0), window=L.CostWindow(reach_distance=1e-3)
    )
    assert res.window_start[0] == -1 and not res.diverged[0]
    for m in ("cost", "iae", "ise", "effort"):
        assert getattr(res, m) == np.inf
    assert (res.cumulative_cost()[:, 0] == 0).all()


def test_cost_helpers_direct():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 0.0, 1.0, 1.0])
    xr = np.array([0.0, 1.5, 2.0, 2.0])
    yr = np.zeros(4)
    assert cost_eq25(x, y, xr, yr) == pytest.approx(0.5 * (0.25 + 1.0 + 2.0))
    assert cost_eq25(x, y, xr, yr, start=2) == pytest.approx(0.5 * (1.0 + 2.0))
    np.testing.assert_allclose(cumulative_cost(x, y, xr, yr, start=1), [0, 0.125, 0.625, 1.625])


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"start_time": -1.0}, "start_time"),
        ({"start_time": np.nan}, "start_time"),
        ({"reach_distance": 0.0}, "reach_distance"),
        ({"reach_distance": np.inf}, "reach_distance"),
    ],
)
def test_cost_window_validation(kw, msg):
    with pytest.raises(L.LinterpError, match=msg):
        L.CostWindow(**kw)
