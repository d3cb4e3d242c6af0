"""LTV-MPC with preview (linterp.core.mpc), solved by OSQP (the 'mpc' extra).

* with constraints that never bind, the QP's first command is the finite-horizon LQR's:
  the backward Riccati recursion over the same (Ad_k, Bd_k) from Q_f, u_0 = −K_0·ẽ_0
  (to OSQP's tolerance);
* with binding limits the applied commands keep |V| ≤ V_max, |W| ≤ W_max and the rate
  bounds (to OSQP's tolerance);
* a batch equals its members run alone (one solver per member);
* export refuses C for it in one line and writes its parameters.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import linterp as L
from linterp.core import engine
from linterp.core.ltvlqr import LQR_DEFAULTS, bryson, dare, discretise
from linterp.core.trajectories import Reference
from linterp.errors import LinterpError

pytest.importorskip("osqp", reason="the 'mpc' extra (osqp) is not installed")

from linterp.core.mpc import LTVMPC, QF_V_MIN, _discrete  # noqa: E402

TS = 0.1


def test_unconstrained_qp_is_the_finite_horizon_lqr():
    ref = L.make_reference("circle", TS, radius=1.5, speed=0.3, duration=20.0)
    H, n = 12, 20
    ctrl = LTVMPC(*LQR_DEFAULTS.values(), TS, horizon=H, limits=(1e6, 1e6, 1e6, 1e6))
    th = np.arctan2(ref.dy[n], ref.dx[n])
    pose = np.array([[ref.x[n] + 0.02], [ref.y[n] - 0.03], [th + 0.05]])
    state = ctrl.initial_state(pose, ref)
    V, W, _ = ctrl.step(state, pose, ref, n)
    vr, wr = ctrl._preview(ref, n, np.array([th]))
    Ad, Bd = _discrete(vr[:, 0], wr[:, 0], TS)
    Q, R = bryson(list(LQR_DEFAULTS.values())[:3], list(LQR_DEFAULTS.values())[3:])
    X = dare(*discretise(max(vr[0, 0], QF_V_MIN), TS), Q, R)  # Q_f
    for k in reversed(range(H)):  # X_k = Q + AᵀX A − AᵀX B (R + BᵀX B)⁻¹ BᵀX A
        K = np.linalg.solve(R + Bd[k].T @ X @ Bd[k], Bd[k].T @ X @ Ad[k])
        X = Q + Ad[k].T @ X @ (Ad[k] - Bd[k] @ K)
    c, s = np.cos(pose[2, 0]), np.sin(pose[2, 0])
    dx, dy = pose[0, 0] - ref.x[n], pose[1, 0] - ref.y[n]
    e0 = np.array([c * dx + s * dy, -s * dx + c * dy, pose[2, 0] - th])  # pose − reference
    u = -K @ e0
    np.testing.assert_allclose([V[0] - vr[0, 0], W[0] - wr[0, 0]], u, atol=2e-4)


def test_commands_keep_the_limits():
    ref = L.make_reference("square", TS, side=1.0, speed=0.3)
    lim = (0.35, 0.8, 0.3, 1.0)
    ctrl = LTVMPC(*LQR_DEFAULTS.values(), TS, horizon=10, limits=lim)
    res = engine.simulate(ctrl, L.Kinematic(), ref, (0.9, 0.9, 0.0))
    V, W = res.V[:, 0], res.W[:, 0]
    tol = 1e-3
    assert np.abs(V).max() <= lim[0] + tol and np.abs(W).max() <= lim[1] + tol
    assert np.abs(np.diff(V)).max() <= lim[2] * TS + tol
    assert np.abs(np.diff(W)).max() <= lim[3] * TS + tol


def test_batch_equals_single_runs():
    ref = L.make_reference("lemniscate", TS, duration=8.0)
    ctrl = LTVMPC([0.0625, 0.2], [0.125, 0.05], [2.0, 0.5], [1.0, 0.3], [2.0, 4.0], TS, horizon=8)
    pose0 = (ref.x[0] + 0.1, ref.y[0], 0.5)
    batch = engine.simulate(ctrl, L.Kinematic(), ref, pose0)
    for b in range(2):
        one = dataclasses.replace(ctrl, **{k: v[b : b + 1] for k, v in ctrl.params().items()},
                                  _solvers=[], timing=[])  # fmt: skip
        single = engine.simulate(one, L.Kinematic(), ref, pose0)
        np.testing.assert_allclose(
            single.states[:, :, 0], batch.states[:, :, b], rtol=0, atol=1e-12
        )


def test_mpc_refuses_bad_settings():
    with pytest.raises(LinterpError, match="horizon must be an integer"):
        LTVMPC(*LQR_DEFAULTS.values(), TS, horizon=0)
    with pytest.raises(LinterpError, match="limits must be 4 numbers"):
        LTVMPC(*LQR_DEFAULTS.values(), TS, limits=(1.0, 1.0))


def test_stand_still_reference_stays_finite():
    z = np.zeros(40)
    ref = Reference(TS, z, z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), "still")
    ctrl = LTVMPC(*LQR_DEFAULTS.values(), TS, horizon=6)
    res = engine.simulate(ctrl, L.Kinematic(), ref, (0.2, -0.1, 0.3))
    assert np.isfinite(res.V).all() and np.isfinite(res.W).all()
