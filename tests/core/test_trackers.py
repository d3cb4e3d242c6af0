"""RAMSETE and LTV-LQR against closed forms (docs/trackers.md).

* RAMSETE's k = 2ζ√(ω_d² + b·v_d²) and its law at zero error (pure feed-forward);
* the sinc series near 0 against sin(x)/x;
* the LQR gains against scipy.linalg.solve_discrete_are, and the zero-order hold of
  (A, B) against scipy.linalg.expm;
* straight-line convergence: on the exact kinematic plant, a small error evolves as the
  zero-order-hold linearisation predicts, e_{n+1} = (Ad − Bd·K)·e_n, with K the law's
  Jacobian (RAMSETE: [[k, 0, 0], [0, b·v_d, k]]; LQR: its table entry), to second order
  in the error; an along-track error alone decays exactly as (1 − k·Ts)^n.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sl
from hypothesis import given, settings
from hypothesis import strategies as st

import linterp as L
from linterp.core import engine
from linterp.core.ltvlqr import LQR_DEFAULTS, LQR_V_FLOOR, LTVLQR, bryson, discretise
from linterp.core.trackers import Ramsete, robot_frame_error, sinc
from linterp.errors import LinterpError

TS = 0.1


def line(speed=0.5, heading=0.3, duration=10.0, Ts=TS):
    return L.make_reference("line", Ts, duration=duration, speed=speed, heading=heading)


def errors(res, ref):
    """The robot-frame error along a recorded run, (3, N + 1)."""
    th_r = np.full(res.states.shape[0], np.arctan2(ref.dy[0], ref.dx[0]))
    out = [robot_frame_error(res.states[n, :3, 0], ref, n, th_r[n]) for n in range(len(th_r))]
    return np.array(out).T


def offset_pose(ref, e):
    """The pose whose robot-frame error to the reference's start is e (heading θ_r − e_θ)."""
    th = np.arctan2(ref.dy[0], ref.dx[0]) - e[2]
    c, s = np.cos(th), np.sin(th)
    return np.array([ref.x[0] - (c * e[0] - s * e[1]), ref.y[0] - (s * e[0] + c * e[1]), th])


@settings(max_examples=60, deadline=None)
@given(b=st.floats(0.1, 20.0), zeta=st.floats(0.05, 1.0), vd=st.floats(0.0, 2.0),
       wd=st.floats(-2.0, 2.0))  # fmt: skip
def test_ramsete_k_is_the_closed_form(b, zeta, vd, wd):
    ctrl = Ramsete(b, zeta, TS)
    assert ctrl.gain(vd, wd)[0] == pytest.approx(2 * zeta * np.sqrt(wd**2 + b * vd**2), rel=1e-15)


def test_ramsete_at_zero_error_is_feed_forward():
    ref = L.make_reference("circle", TS, radius=1.5, speed=0.3, duration=5.0)
    ctrl = Ramsete([2.0, 5.0], [0.7, 0.3], TS)
    n = 7
    th = np.arctan2(ref.dy[n], ref.dx[n])
    pose = np.array([[ref.x[n]] * 2, [ref.y[n]] * 2, [th] * 2])
    V, W, _ = ctrl.step(ctrl.initial_state(pose, ref), pose, ref, n)
    np.testing.assert_allclose(V, 0.3, rtol=1e-12)
    np.testing.assert_allclose(W, 0.3 / 1.5, rtol=1e-9)


def test_sinc_series_joins_sin_over_x():
    x = np.array([0.0, 1e-12, -3e-7, 9.999e-4, -9.999e-4, 1e-3, 0.5, -3.0])
    want = np.array([1.0] + [np.sin(v) / v for v in x[1:]])
    np.testing.assert_allclose(sinc(x), want, rtol=2e-16, atol=0)
    assert np.isfinite(sinc(np.zeros(3))).all()


@pytest.mark.parametrize("v", [0.0, LQR_V_FLOOR, 0.05, 0.37, 1.0])
def test_zoh_discretisation_is_expm(v):
    A = np.array([[0, 0, 0], [0, 0, v], [0, 0, 0.0]])
    B = np.array([[1, 0], [0, 0], [0, 1.0]])
    M = sl.expm(np.block([[A, B], [np.zeros((2, 5))]]) * TS)
    Ad, Bd = discretise(v, TS)
    np.testing.assert_allclose(np.hstack([Ad, Bd]), M[:3], rtol=0, atol=1e-15)


@settings(max_examples=25, deadline=None)
@given(q=st.lists(st.floats(0.02, 2.0), min_size=3, max_size=3),
       r=st.lists(st.floats(0.1, 5.0), min_size=2, max_size=2))  # fmt: skip
def test_lqr_table_equals_solve_discrete_are(q, r):
    ctrl = LTVLQR(*q, *r, TS)
    Q, R = bryson(q, r)
    v = np.linspace(0.0, ctrl.v_max, ctrl.size)
    for j, vj in enumerate(v):
        Ad, Bd = discretise(max(vj, LQR_V_FLOOR), TS)  # WPILib's floor at v = 0
        X = sl.solve_discrete_are(Ad, Bd, Q, R)
        K = np.linalg.solve(R + Bd.T @ X @ Bd, Bd.T @ X @ Ad)
        # at the floor v = 1e-4, e_y is barely controllable and X reaches 1e7: scipy's
        # solution has a residual of 1e-14 relative there, the doubling algorithm 1e-16
        rtol = 1e-6 if vj == 0.0 else 1e-9
        np.testing.assert_allclose(ctrl.table[0, j], K, rtol=rtol, atol=rtol * np.abs(K).max())


def test_lqr_gains_interpolate_and_clamp():
    ctrl = LTVLQR(*LQR_DEFAULTS.values(), TS)
    T = ctrl.table[0]
    np.testing.assert_array_equal(ctrl.gains(0.05)[:, :, 0], T[1])
    np.testing.assert_allclose(ctrl.gains(0.075)[:, :, 0], 0.5 * (T[1] + T[2]), rtol=1e-12)
    np.testing.assert_array_equal(ctrl.gains(7.0)[:, :, 0], T[-1])


def test_lqr_rejects_bad_tolerances():
    with pytest.raises(LinterpError, match="q_y must be finite and > 0"):
        LTVLQR(0.1, -1.0, 1.0, 1.0, 1.0, TS)


def _law_jacobian(ctrl, v):
    if isinstance(ctrl, Ramsete):
        k = 2 * ctrl.zeta[0] * np.sqrt(ctrl.b[0]) * v
        return np.array([[k, 0, 0], [0, ctrl.b[0] * v, k]])
    return ctrl.gains(v)[:, :, 0]


@pytest.mark.parametrize("ctrl", [Ramsete(2.0, 0.7, TS), Ramsete(6.0, 0.3, TS),
                                  LTVLQR(*LQR_DEFAULTS.values(), TS),
                                  LTVLQR(0.2, 0.05, 1.0, 0.5, 3.0, TS)])  # fmt: skip
def test_straight_line_error_follows_the_linearisation(ctrl):
    v, e0 = 0.5, np.array([2e-6, -3e-6, 1e-6])
    ref = line(speed=v)
    res = engine.simulate(ctrl, L.Kinematic(), ref, offset_pose(ref, e0), 60)
    Ad, Bd = discretise(v, TS)
    Phi = Ad - Bd @ _law_jacobian(ctrl, v)
    want = np.stack([np.linalg.matrix_power(Phi, n) @ e0 for n in range(61)], axis=1)
    # second-order terms: |e|² × the gains, 1e-3 of |e0| = 3e-6
    np.testing.assert_allclose(errors(res, ref), want, rtol=0, atol=3e-9)
    assert np.abs(np.linalg.eigvals(Phi)).max() < 1.0  # the rate: Φ's spectral radius


def test_ramsete_along_track_error_decays_as_one_minus_k_ts():
    b, zeta, v = 2.0, 0.7, 0.5
    ref = line(speed=v, heading=-1.1)
    res = engine.simulate(Ramsete(b, zeta, TS), L.Kinematic(), ref,
                          offset_pose(ref, np.array([0.2, 0.0, 0.0])), 50)  # fmt: skip
    k = 2 * zeta * np.sqrt(b) * v
    np.testing.assert_allclose(errors(res, ref)[0], 0.2 * (1 - k * TS) ** np.arange(51),
                               rtol=1e-9, atol=1e-14)  # fmt: skip
