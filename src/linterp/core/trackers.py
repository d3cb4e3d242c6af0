"""The field's trajectory trackers, batched like the LI controller: RAMSETE (LTV-LQR is
in :mod:`linterp.core.ltvlqr`).

* :class:`Ramsete` — the nonlinear unicycle tracker of WPILib's RamseteController
  (Samson's law as in de Luca, Oriolo & Vendittelli 2001, with WPILib's b and ζ).
* :class:`LTVLQR` — the linear time-varying LQR on the robot-frame tracking error, with
  its gains scheduled on the reference speed from a table, as WPILib's
  LTVUnicycleController builds it; Q and R by Bryson's rule from tolerances.

Both are continuous-time laws sampled with a zero-order hold, as the baselines of
:mod:`linterp.core.baselines`, with the same interface (``initial_state``, ``step``,
``Ts``, ``batch``, ``name``, ``params()``). The compiled step is
``native/csrc/linterp_trackers.c``, written operation by operation like this file.
docs/trackers.md gives the formulas, the parameters and where they come from.

The reference's own unicycle motion, (θ_r, v_r, ω_r), is that of Kanayama's baseline:
θ_r = atan2(ẏ_r, ẋ_r), v_r = |q̇_r|, ω_r = (ẋ_r ÿ_r − ẏ_r ẍ_r)/v_r², and at a reference
standing still θ_r keeps its last defined value and v_r = ω_r = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import LinterpError
from .baselines import SPEED_MIN, _gains
from .controllers import wrap_angle
from .gains import check_Ts
from .trajectories import Reference

__all__ = [
    "Ramsete",
    "TrackerState",
    "reference_motion",
    "robot_frame_error",
    "sinc",
]

# |x| below which sinc(x) = sin(x)/x is its series 1 − x²/6 + x⁴/120 (error < x⁶/5040).
SINC_SERIES = 1e-3


class TrackerState(NamedTuple):
    """Memory of RAMSETE and LTV-LQR: the last defined reference heading θ_r."""

    theta_r: np.ndarray  # shape (batch,)


def sinc(x):
    """sin(x)/x, by its series 1 − x²/6 + x⁴/120 for |x| < SINC_SERIES (no 0/0)."""
    x2 = x * x
    small = np.abs(x) < SINC_SERIES
    series = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
    return np.where(small, series, np.sin(x) / np.where(small, 1.0, x))


def reference_motion(reference: Reference, n: int, theta_prev):
    """(θ_r, v_r, ω_r) of the reference at sample n (Kanayama's rule at standstill)."""
    dx, dy = reference.dx[n], reference.dy[n]
    vr = np.hypot(dx, dy)
    moving = vr > SPEED_MIN
    theta_r = np.where(moving, np.arctan2(dy, dx), theta_prev)
    num = dx * reference.ddy[n] - dy * reference.ddx[n]
    wr = np.where(moving, num / np.where(moving, vr * vr, 1.0), 0.0)
    return theta_r, np.where(moving, vr, 0.0), wr


def robot_frame_error(pose, reference: Reference, n: int, theta_r):
    """e = (e_x, e_y, e_θ): R(θ)ᵀ(p_r − p) and wrap(θ_r − θ)."""
    x, y, th = pose[0], pose[1], pose[2]
    ex, ey = reference.x[n] - x, reference.y[n] - y
    c, s = np.cos(th), np.sin(th)
    return c * ex + s * ey, -s * ex + c * ey, wrap_angle(theta_r - th)


def _initial_theta_r(batch: int, pose, reference: Reference) -> TrackerState:
    theta = np.broadcast_to(np.asarray(pose, dtype=float)[2], (batch,)).astype(float)
    dx, dy = reference.dx[0], reference.dy[0]
    theta = np.where(np.hypot(dx, dy) > SPEED_MIN, np.arctan2(dy, dx), theta)
    return TrackerState(np.broadcast_to(theta, (batch,)).astype(float).copy())


def _broadcast(names, values) -> list[np.ndarray]:
    arrs = [_gains(nm, v) for nm, v in zip(names, values, strict=True)]
    batch = max(a.size for a in arrs)
    for nm, a in zip(names, arrs, strict=True):
        if a.size not in (1, batch):
            raise LinterpError(
                f"{nm} must have shape ({batch},) like the other gains; got {a.shape}"
            )
    return [np.broadcast_to(a, (batch,)).copy() for a in arrs]


@dataclass(frozen=True)
class Ramsete:
    """RAMSETE (WPILib RamseteController; docs/trackers.md).

    With e = (e_x, e_y, e_θ) the robot-frame error (:func:`robot_frame_error`) and the
    reference's (v_d, ω_d) (:func:`reference_motion`),

        k = 2ζ·√(ω_d² + b·v_d²),
        v = v_d·cos e_θ + k·e_x,        ω = ω_d + k·e_θ + b·v_d·sinc(e_θ)·e_y.

    Parameters
    ----------
    b : rad²/m², > 0 (WPILib's default 2.0); larger b converges more aggressively.
    zeta : 1/rad, in (0, 1) for WPILib (default 0.7); the damping of the e_y, e_θ pair.
    Ts : sampling period in seconds (zero-order hold).
    """

    b: np.ndarray
    zeta: np.ndarray
    Ts: float
    name: str = field(default="RAMSETE", compare=False)

    def __post_init__(self):
        b, zeta = _broadcast(("b", "zeta"), (self.b, self.zeta))
        check_Ts(self.Ts)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "zeta", zeta)

    @property
    def batch(self) -> int:
        return self.b.size

    def params(self) -> dict[str, np.ndarray]:
        return {"b": self.b, "zeta": self.zeta}

    def gain(self, vd, wd):
        """RAMSETE's k = 2ζ√(ω_d² + b·v_d²)."""
        return 2.0 * self.zeta * np.sqrt(wd * wd + self.b * (vd * vd))

    def initial_state(self, pose: np.ndarray, reference: Reference) -> TrackerState:
        return _initial_theta_r(self.batch, pose, reference)

    def step(self, state: TrackerState, pose: np.ndarray, reference: Reference, n: int):
        theta_r, vd, wd = reference_motion(reference, n, state.theta_r)
        ex, ey, et = robot_frame_error(pose, reference, n, theta_r)
        k = self.gain(vd, wd)
        V = vd * np.cos(et) + k * ex
        W = wd + k * et + self.b * vd * sinc(et) * ey
        return V, W, TrackerState(theta_r)
