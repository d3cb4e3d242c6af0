"""LTV-MPC with preview on the robot-frame tracking error, solved by OSQP (optional extra).

The error ẽ = −(R(θ)ᵀ(p_r − p), wrap(θ_r − θ)) of a unicycle tracking a reference at
(v_r, ω_r), linearised about ẽ = 0 (as for :mod:`linterp.core.ltvlqr`), obeys
ẽ' = A(t)ẽ + B·u with A(t) = [[0, ω_r, 0], [−ω_r, 0, v_r], [0, 0, 0]], B = [[1, 0], [0, 0],
[0, 1]] and u = (V − v_r, W − ω_r). At every sample n the controller *previews* the
reference over the next N_h samples: A_k from (v_r, ω_r) at n + k, discretised at Ts to
second order (Ad = I + A·Ts + A²Ts²/2, Bd = (I·Ts + A·Ts²/2)·B), and solves

    min Σ_{k<N_h} (ẽ_kᵀQẽ_k + u_kᵀRu_k) + ẽ_{N_h}ᵀ Q_f ẽ_{N_h}
    s.t. ẽ_{k+1} = Ad_k ẽ_k + Bd_k u_k,  |v_r,k + u_1,k| ≤ V_max,  |ω_r,k + u_2,k| ≤ W_max,
         |V_k − V_{k−1}| ≤ dV_max·Ts,  |W_k − W_{k−1}| ≤ dW_max·Ts  (V_{−1}, W_{−1}: the last command),

a sparse QP in (u_0..u_{N_h−1}, ẽ_1..ẽ_{N_h}) whose pattern never changes, so one OSQP
solver per member is set up once and updated and warm-started (the previous solution
shifted by one sample) every sample. Q and R follow Bryson's rule from the tolerances
(as :class:`~linterp.core.ltvlqr.LTVLQR`); Q_f is the DARE's cost-to-go at the
reference's speed at the first sample (at least QF_V_MIN), fixed for the run. It applies V = v_r,0 + u_1,0, W = ω_r,0 + u_2,0.

It runs in the numpy engine (no compiled step); docs/trackers.md gives its cost per step.
Needs the ``mpc`` extra (``pip install linterp[mpc]``): ``osqp>=1.0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import LinterpError
from .gains import check_Ts
from .ltvlqr import LQR_DEFAULTS, bryson, dare, discretise
from .trackers import _broadcast, reference_motion, robot_frame_error
from .trajectories import Reference

__all__ = ["LTVMPC", "MPCState", "PIONEER_LIMITS"]

# the speed below which Q_f is the DARE's at this speed (near v = 0 it grows like 1/v)
QF_V_MIN = 0.05
# the Pioneer's limits of the paper's Sec. 5 (m/s, rad/s, m/s², rad/s²)
PIONEER_LIMITS = (0.75, 1.745, 0.3, 1.745)


class MPCState(NamedTuple):
    """Memory of the MPC: θ_r, and the last command (V, W) for the rate constraints."""

    theta_r: np.ndarray
    V: np.ndarray
    W: np.ndarray


def _osqp():
    try:
        import osqp
    except ImportError:
        raise LinterpError(
            "the ltvmpc controller needs OSQP: pip install 'linterp[mpc]'", param="controller"
        ) from None
    return osqp


def _column(a, b: int):
    a = np.asarray(a)
    return a if a.ndim == 1 else a[:, b]


class _Pattern:
    """The fixed sparsity of the QP's constraint matrix and where each value goes."""

    def __init__(self, H: int):
        self.H = H
        rows, cols = [], []
        nu = 2 * H

        def ex(k, i):  # column of ẽ_{k}, k = 1..H, component i
            return nu + 3 * (k - 1) + i

        for k in range(H):  # dynamics: ẽ_{k+1} − Ad_k ẽ_k − Bd_k u_k = (Ad_0 ẽ_0 at k = 0)
            for i in range(3):
                rows.append(3 * k + i), cols.append(ex(k + 1, i))
                if k:
                    for j in range(3):
                        rows.append(3 * k + i), cols.append(ex(k, j))
                for j in range(2):
                    rows.append(3 * k + i), cols.append(2 * k + j)
        base = 3 * H
        for k in range(H):  # command bounds, then rate bounds
            for j in range(2):
                rows.append(base + 2 * k + j), cols.append(2 * k + j)
                rows.append(base + 2 * H + 2 * k + j), cols.append(2 * k + j)
                if k:
                    rows.append(base + 2 * H + 2 * k + j), cols.append(2 * (k - 1) + j)
        self.rows, self.cols = np.array(rows), np.array(cols)
        self.m, self.n = 7 * H, 5 * H
        import scipy.sparse as sp

        probe = sp.coo_matrix((np.arange(1.0, len(rows) + 1), (self.rows, self.cols)),
                              shape=(self.m, self.n)).tocsc()  # fmt: skip
        self.order = probe.data.astype(np.int64) - 1
        self.indices, self.indptr = probe.indices, probe.indptr

    def values(self, Ad, Bd) -> np.ndarray:
        """The triplet values in the order of ``rows``/``cols`` for Ad (H, 3, 3), Bd (H, 3, 2)."""
        out = []
        for k in range(self.H):
            for i in range(3):
                out.append(1.0)
                if k:
                    out.extend(-Ad[k, i])
                out.extend(-Bd[k, i])
        for k in range(self.H):
            for _ in range(2):
                out.append(1.0)
                out.append(1.0)
                if k:
                    out.append(-1.0)
        return np.array(out)

    def csc(self, Ad, Bd):
        import scipy.sparse as sp

        data = self.values(Ad, Bd)[self.order]
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.m, self.n))


def _discrete(vr, wr, Ts: float):
    """(Ad, Bd) of A(v_r, ω_r) to second order in Ts, batched over the leading axes."""
    z = np.zeros_like(vr)
    A = np.stack(
        [np.stack([z, wr, z], -1), np.stack([-wr, z, vr], -1), np.stack([z, z, z], -1)], -2
    )
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    A2 = A @ A
    eye = np.eye(3)
    Ad = eye + A * Ts + A2 * (Ts * Ts / 2.0)
    Bd = (eye * Ts + A * (Ts * Ts / 2.0)) @ B
    return Ad, Bd


@dataclass(frozen=True)
class LTVMPC:
    """LTV-MPC with preview (module docstring; docs/trackers.md), solved by OSQP.

    Parameters
    ----------
    q_x, q_y, q_heading, r_v, r_omega : Bryson tolerances (m, m, rad, m/s, rad/s), > 0,
        as :class:`~linterp.core.ltvlqr.LTVLQR` (WPILib's defaults).
    Ts : sampling period in seconds.
    horizon : N_h samples of preview (default 15: 1.5 s at Ts = 0.1 s).
    limits : (V_max, W_max, dV_max, dW_max), default the Pioneer's of the paper's Sec. 5.
    """

    q_x: np.ndarray
    q_y: np.ndarray
    q_heading: np.ndarray
    r_v: np.ndarray
    r_omega: np.ndarray
    Ts: float
    horizon: int = 15
    limits: tuple = PIONEER_LIMITS
    name: str = field(default="LTV-MPC", compare=False)
    _solvers: list = field(default_factory=list, compare=False, repr=False)
    timing: list = field(default_factory=list, compare=False, repr=False)

    def __post_init__(self):
        names = tuple(LQR_DEFAULTS)
        arrs = _broadcast(names, [getattr(self, nm) for nm in names])
        for nm, a in zip(names, arrs, strict=True):
            object.__setattr__(self, nm, a)
        check_Ts(self.Ts)
        if not (isinstance(self.horizon, int | np.integer) and 1 <= self.horizon <= 200):
            raise LinterpError(f"horizon must be an integer in [1, 200]; got {self.horizon!r}")
        lim = tuple(float(v) for v in self.limits)
        if len(lim) != 4 or not all(np.isfinite(v) and v > 0 for v in lim):
            raise LinterpError(f"limits must be 4 numbers > 0 (V, W, dV, dW); got {self.limits!r}")
        object.__setattr__(self, "limits", lim)

    @property
    def batch(self) -> int:
        return self.q_x.size

    def params(self) -> dict[str, np.ndarray]:
        return {nm: getattr(self, nm) for nm in LQR_DEFAULTS}

    def initial_state(self, pose: np.ndarray, reference: Reference) -> MPCState:
        from .trackers import _initial_theta_r

        self._solvers.clear()  # a new run: new solvers, nothing warm
        th = _initial_theta_r(self.batch, pose, reference).theta_r
        nan = np.full(self.batch, np.nan)  # no last command yet: no rate bound at n = 0
        return MPCState(th, nan, nan.copy())

    def _preview(self, reference: Reference, n: int, theta_r):
        last = reference.x.shape[0] - 1
        vr, wr, th = [], [], theta_r
        for k in range(self.horizon):
            th, v, w = reference_motion(reference, min(n + k, last), th)
            vr.append(np.broadcast_to(v, (self.batch,)))
            wr.append(np.broadcast_to(w, (self.batch,)))
        return np.stack(vr), np.stack(wr)  # (H, B)

    def _bounds(self, e0, Ad0, vr, wr, V_prev, W_prev):
        H, (Vm, Wm, dV, dW) = self.horizon, self.limits
        big = 1e30
        dyn = np.zeros(3 * H)
        dyn[:3] = Ad0 @ e0
        cmd_l = np.stack([-Vm - vr, -Wm - wr], 1).ravel()
        cmd_u = np.stack([Vm - vr, Wm - wr], 1).ravel()
        step_v = np.diff(vr, prepend=np.nan)
        step_w = np.diff(wr, prepend=np.nan)
        step_v[0] = vr[0] - V_prev if np.isfinite(V_prev) else 0.0
        step_w[0] = wr[0] - W_prev if np.isfinite(W_prev) else 0.0
        rate_l = np.stack([-dV * self.Ts - step_v, -dW * self.Ts - step_w], 1).ravel()
        rate_u = np.stack([dV * self.Ts - step_v, dW * self.Ts - step_w], 1).ravel()
        if not np.isfinite(V_prev):
            rate_l[:2], rate_u[:2] = -big, big
        return np.concatenate([dyn, cmd_l, rate_l]), np.concatenate([dyn, cmd_u, rate_u])

    def _setup(self, b: int, Ad, Bd, vr0):
        import scipy.sparse as sp

        H = self.horizon
        pattern = _Pattern(H)
        Q, R = bryson([self.q_x[b], self.q_y[b], self.q_heading[b]], [self.r_v[b], self.r_omega[b]])
        v_f = max(float(vr0), QF_V_MIN)
        Qf = dare(*discretise(v_f, self.Ts), Q, R)
        P = sp.block_diag([R] * H + [Q] * (H - 1) + [Qf], format="csc")
        solver = _osqp().OSQP()
        A = pattern.csc(Ad, Bd)
        inf = np.full(pattern.m, 1e30)
        solver.setup(sp.triu(P, format="csc"), np.zeros(pattern.n), A, -inf, inf, verbose=False,
                     warm_starting=True, eps_abs=1e-6, eps_rel=1e-6, max_iter=4000, polishing=False)  # fmt: skip
        return {"solver": solver, "pattern": pattern, "x": None}

    def _solve(self, b, e0, vr, wr, V_prev, W_prev):
        Ad, Bd = _discrete(vr, wr, self.Ts)
        if len(self._solvers) <= b:
            self._solvers.append(self._setup(b, Ad, Bd, vr[0]))
        s = self._solvers[b]
        lo, hi = self._bounds(e0, Ad[0], vr, wr, V_prev, W_prev)
        s["solver"].update(Ax=s["pattern"].values(Ad, Bd)[s["pattern"].order], l=lo, u=hi)
        if s["x"] is not None:  # warm start: the last solution shifted by one sample
            x = s["x"]
            H = self.horizon
            u, e = x[: 2 * H], x[2 * H :]
            s["solver"].warm_start(x=np.concatenate([u[2:], u[-2:], e[3:], e[-3:]]))
        res = s["solver"].solve(raise_error=False)  # a failed solve is handled below
        x = res.x
        if x is None or not np.all(np.isfinite(x)):
            s["x"] = None
            return np.zeros(2)  # no solution: the reference's own command, feed-forward
        s["x"] = x
        return x[:2]

    def step(self, state: MPCState, pose: np.ndarray, reference: Reference, n: int):
        import time

        t0 = time.perf_counter()
        theta_r, _, _ = reference_motion(reference, n, state.theta_r)
        theta_r = np.broadcast_to(theta_r, (self.batch,))
        ex, ey, et = robot_frame_error(pose, reference, n, theta_r)
        e0 = -np.stack(np.broadcast_arrays(ex, ey, et))  # ẽ = pose − reference
        vr, wr = self._preview(reference, n, theta_r)
        V, W = np.empty(self.batch), np.empty(self.batch)
        for b in range(self.batch):
            u = self._solve(b, e0[:, b], vr[:, b], wr[:, b], state.V[b], state.W[b])
            V[b], W[b] = vr[0, b] + u[0], wr[0, b] + u[1]
        self.timing.append((time.perf_counter() - t0) / self.batch)
        return V, W, MPCState(theta_r.copy(), V.copy(), W.copy())
