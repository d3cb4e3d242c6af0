"""LTV-LQR on the robot-frame tracking error, gains scheduled on v_r (WPILib style).

The error e = (e_x, e_y, e_θ) = (R(θ)ᵀ(p_r − p), wrap(θ_r − θ)) of a unicycle tracking a
reference moving at (v_r, ω_r) obeys, linearised about e = 0 (with u the command's
deviation from the reference's, sign as in the law below),

    ė = A e + B u,   A = [[0, ω_r, 0], [−ω_r, 0, v_r], [0, 0, 0]],   B = [[1, 0], [0, 0], [0, 1]].

As WPILib's LTVUnicycleController does, the gains are computed with ω_r = 0 (A then
depends on v_r alone and is nilpotent, so its zero-order-hold discretisation at Ts is
exact in closed form) and tabulated over v_r; each table entry is the infinite-horizon
discrete LQR gain K = (R + BdᵀXBd)⁻¹BdᵀXAd of the discrete algebraic Riccati equation
(DARE), with Q = diag(1/q²) and R = diag(1/r²) by Bryson's rule from the tolerances. At
|v_r| < 1e-4 the pair (Ad, Bd) loses controllability of e_y, and WPILib (and linterp)
solve the DARE at v_r = 1e-4 instead. The law is

    u = K(v_r)·e,   v = v_r·cos e_θ + u₁,   ω = ω_r + u₂,

K(v_r) interpolated linearly in the table and clamped at its ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import LinterpError
from .gains import check_Ts
from .trackers import (
    TrackerState,
    _broadcast,
    _initial_theta_r,
    reference_motion,
    robot_frame_error,
)
from .trajectories import Reference

__all__ = [
    "LTVLQR",
    "LQR_DEFAULTS",
    "LQR_MAX_VELOCITY",
    "LQR_TABLE_SIZE",
    "LQR_V_FLOOR",
    "bryson",
    "dare",
    "discretise",
    "gain_table",
    "lqr_gain",
]

LQR_V_FLOOR = 1e-4
# WPILib's LTVUnicycleController defaults: qelems (x m, y m, heading rad), relems (v m/s, ω rad/s)
LQR_DEFAULTS = {"q_x": 0.0625, "q_y": 0.125, "q_heading": 2.0, "r_v": 1.0, "r_omega": 2.0}
# The table over v_r: 0..LQR_MAX_VELOCITY in LQR_TABLE_SIZE points, linear in between,
# clamped beyond (WPILib: −v_max..v_max in 0.01 m/s steps with the same rule; linterp's
# references drive forward, and 0.05 m/s steps keep a member's table at 126 numbers).
LQR_MAX_VELOCITY = 1.0
LQR_TABLE_SIZE = 21
_SDA_ITERATIONS = 80


def bryson(q, r) -> tuple[np.ndarray, np.ndarray]:
    """Bryson's rule: Q = diag(1/q_i²), R = diag(1/r_i²); q (..., 3), r (..., 2)."""
    q, r = np.asarray(q, dtype=float), np.asarray(r, dtype=float)
    Q = np.einsum("...i,ij->...ij", 1.0 / (q * q), np.eye(3))
    R = np.einsum("...i,ij->...ij", 1.0 / (r * r), np.eye(2))
    return Q, R


def discretise(v, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order hold of (A(v), B) with ω_r = 0: Ad = I + A·Ts, Bd = B·Ts + A·B·Ts²/2
    (A² = 0). v of any shape; returns (..., 3, 3) and (..., 3, 2)."""
    v = np.asarray(v, dtype=float)
    Ad = np.broadcast_to(np.eye(3), v.shape + (3, 3)).copy()
    Ad[..., 1, 2] = v * Ts
    Bd = np.zeros(v.shape + (3, 2))
    Bd[..., 0, 0] = Ts
    Bd[..., 2, 1] = Ts
    Bd[..., 1, 1] = v * (Ts * Ts / 2.0)
    return Ad, Bd


def dare(A, B, Q, R) -> np.ndarray:
    """The stabilising solution X of the DARE, batched over leading axes, by the
    structured doubling algorithm (quadratic convergence; Chu, Fan & Lin 2005)."""
    Ak = np.array(A, dtype=float)
    Gk = B @ np.linalg.solve(R, np.swapaxes(B, -1, -2))
    Hk = np.array(Q, dtype=float)
    eye = np.eye(A.shape[-1])
    for _ in range(_SDA_ITERATIONS):
        W = eye + Gk @ Hk
        WA = np.linalg.solve(W, Ak)
        WG = np.linalg.solve(W, Gk)
        AT = np.swapaxes(Ak, -1, -2)
        H_next = Hk + AT @ Hk @ WA
        Gk = Gk + Ak @ WG @ AT
        Ak = Ak @ WA
        done = np.abs(H_next - Hk).max() <= 1e-14 * max(1.0, np.abs(H_next).max())
        Hk = H_next
        if done:
            break
    return 0.5 * (Hk + np.swapaxes(Hk, -1, -2))


def lqr_gain(Ad, Bd, Q, R) -> np.ndarray:
    """K = (R + BdᵀXBd)⁻¹BdᵀXAd with X the DARE's solution; (..., 2, 3)."""
    X = dare(Ad, Bd, Q, R)
    BT = np.swapaxes(Bd, -1, -2)
    return np.linalg.solve(R + BT @ X @ Bd, BT @ X @ Ad)


def gain_table(q, r, Ts: float, v_max: float = LQR_MAX_VELOCITY, size: int = LQR_TABLE_SIZE):
    """K at v_j = j·v_max/(size − 1), j = 0..size−1, per member: (batch, size, 2, 3).

    Members with the same tolerances share one computation."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    r = np.atleast_2d(np.asarray(r, dtype=float))
    rows, inverse = np.unique(np.concatenate([q, r], axis=1), axis=0, return_inverse=True)
    v = np.linspace(0.0, v_max, size)
    v = np.where(np.abs(v) < LQR_V_FLOOR, LQR_V_FLOOR, v)
    Ad, Bd = discretise(v, Ts)
    Q, R = bryson(rows[:, :3], rows[:, 3:])
    K = lqr_gain(Ad[None], Bd[None], Q[:, None], R[:, None])  # (rows, size, 2, 3)
    return K[np.asarray(inverse).reshape(-1)]


@dataclass(frozen=True)
class LTVLQR:
    """LTV-LQR tracking with a gains table over v_r (module docstring; docs/trackers.md).

    Parameters
    ----------
    q_x, q_y, q_heading : tolerances of e_x (m), e_y (m), e_θ (rad), > 0 (WPILib's qelems).
    r_v, r_omega : tolerances of the command deviations, m/s and rad/s (WPILib's relems).
    Ts : sampling period in seconds (zero-order hold).
    v_max, size : the table's span over v_r (m/s) and its number of points.
    """

    q_x: np.ndarray
    q_y: np.ndarray
    q_heading: np.ndarray
    r_v: np.ndarray
    r_omega: np.ndarray
    Ts: float
    v_max: float = LQR_MAX_VELOCITY
    size: int = LQR_TABLE_SIZE
    name: str = field(default="LTV-LQR", compare=False)
    table: np.ndarray = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        names = tuple(LQR_DEFAULTS)
        arrs = _broadcast(names, [getattr(self, nm) for nm in names])
        for nm, a in zip(names, arrs, strict=True):
            object.__setattr__(self, nm, a)
        check_Ts(self.Ts)
        if not (np.isfinite(self.v_max) and self.v_max > 0 and int(self.size) >= 2):
            raise LinterpError(
                f"LTV-LQR needs v_max > 0 and size >= 2; got {self.v_max}, {self.size}"
            )
        q = np.stack(arrs[:3], axis=1)
        r = np.stack(arrs[3:], axis=1)
        object.__setattr__(self, "table", gain_table(q, r, self.Ts, self.v_max, int(self.size)))

    @property
    def batch(self) -> int:
        return self.q_x.size

    def params(self) -> dict[str, np.ndarray]:
        return {nm: getattr(self, nm) for nm in LQR_DEFAULTS}

    def gains(self, vr) -> np.ndarray:
        """K(v_r) per member, (2, 3, batch): linear in the table, clamped at its ends."""
        dv = self.v_max / (self.size - 1)
        pos = np.clip(np.asarray(vr, dtype=float) / dv, 0.0, self.size - 1.0)
        j = np.minimum(np.floor(pos), self.size - 2.0)
        frac = pos - j
        j = np.broadcast_to(j.astype(np.int64), (self.batch,))
        idx = np.arange(self.batch)
        lo, hi = self.table[idx, j], self.table[idx, j + 1]  # (batch, 2, 3)
        K = lo + np.broadcast_to(frac, (self.batch,))[:, None, None] * (hi - lo)
        return K.transpose(1, 2, 0)

    def initial_state(self, pose: np.ndarray, reference: Reference) -> TrackerState:
        return _initial_theta_r(self.batch, pose, reference)

    def step(self, state: TrackerState, pose: np.ndarray, reference: Reference, n: int):
        theta_r, vr, wr = reference_motion(reference, n, state.theta_r)
        ex, ey, et = robot_frame_error(pose, reference, n, theta_r)
        K = self.gains(vr)
        u1 = K[0, 0] * ex + K[0, 1] * ey + K[0, 2] * et
        u2 = K[1, 0] * ex + K[1, 1] * ey + K[1, 2] * et
        V = vr * np.cos(et) + u1
        W = wr + u2
        return V, W, TrackerState(theta_r)
