"""The linear-interpolation controller family (paper Secs. 2.2–3, docs/reproduction.md), batched.

A controller is a frozen dataclass of gains (one row per batch member) with two pure
methods over arrays of shape (batch,):

* ``initial_state(pose, reference)`` returns the controller's memory at n = 0;
* ``step(state, pose, reference, n)`` returns ``(V, W, new_state)`` for sample n.

Every controller in linterp (the baselines of :mod:`linterp.baselines` too) has this
interface, so the engine, costs and plots treat them alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .._choices import V_LAWS
from ..errors import LinterpError
from .gains import check_Ts, gains_from_roots
from .trajectories import Reference

__all__ = [
    "V_LAWS",
    "ANTIWINDUP",
    "HOLD",
    "LinearInterpolation",
    "LIState",
    "LIBackcalcState",
    "wrap_angle",
    "linear_velocity",
    "hard_controller",
    "antiwindup_options",
]

# Anti-windup modes of LinearInterpolation: our extension, not in the paper (see its docstring).
ANTIWINDUP = ("none", "conditional", "clamp", "backcalc")

# Below this the geometry is degenerate (zero displacement, zero turn) and the explicit
# limit is used instead of the formula.
_TINY = 1e-12
# Default stand-still fraction of LinearInterpolation (``hold``, see its docstring).
HOLD = 0.05


def wrap_angle(a):
    """Wrap angles to [−π, π]."""
    return a - 2.0 * np.pi * np.round(a / (2.0 * np.pi))


def _sinc(h):
    """sin(h)/h with the limit 1 at h = 0.

    The arithmetic of ``np.sinc(h / π)`` (so results are unchanged), without its
    ``np.where`` when no element is zero, which is the usual case.
    """
    x = np.true_divide(h, np.pi)
    zero = x == 0
    if zero.any():
        x = np.where(zero, 1.0e-20, x)
    y = np.multiply(np.pi, x)
    return np.sin(y) / y


def linear_velocity(law: str, d, alpha, half_turn, sigma, dtheta, Ts: float):
    """Linear velocity V for one of the three laws of docs/reproduction.md.

    Parameters (arrays of one shape)
    --------------------------------
    d : distance to the target z_d,n+1.
    alpha : bearing of the target relative to the heading, wrapped to [−π, π].
    half_turn : α' = wrap(2α)/2 ∈ [−π/2, π/2], half the turn of the arc through the
        target that is tangent to the current heading (θ_ref,n+1 − θ_n = 2α', eq. 9).
    sigma : +1 when the target is ahead (|α| ≤ π/2), −1 when it is behind, in which
        case that arc is driven in reverse.
    dtheta : the commanded turn Δθ_n = W·Ts (step 5 of Sec. 2.3).
    """
    if law == "arc":
        # arc length to the target, from the un-smoothed turn 2α'; α'/sin α' ≤ π/2
        return sigma * d / (Ts * _sinc(half_turn))
    if law == "lsq":
        # least-squares V of the first two rows of eq. (4) for the turn Δθ:
        # V = [Δx, Δy]·u / (Ts·sinc(Δθ/2)), u the mean heading; min-norm 0 when singular
        h = 0.5 * dtheta
        s = _sinc(h)
        num = d * np.cos(alpha - h)
        regular = np.abs(s) > 1e-9
        if regular.all():  # the usual case: no masking needed, same values
            return num / (Ts * s)
        return np.where(regular, num / (Ts * np.where(s == 0, 1.0, s)), 0.0)
    if law == "paper":
        # eq. (10) read literally: V = (Δx² + Δy²)·W / (2(Δy cos θ − Δx sin θ))
        #                            = σ·d·Δθ / (2·Ts·sin α').
        # At sin α' = 0 the formula is 0/0 when Δθ = 0 (limit σ·d/Ts) and infinite
        # otherwise; the denominator is floored so that V is huge but finite and the
        # engine flags the run as diverged instead of spreading inf.
        s = 2.0 * np.sin(half_turn)
        eps = 1e-9
        small = np.abs(s) < eps
        ratio = np.where(
            small,
            np.where(np.abs(dtheta) < eps, 1.0, dtheta / np.where(s < 0, -eps, eps)),
            dtheta / np.where(small, 1.0, s),
        )
        return sigma * d * ratio / Ts
    raise LinterpError(f"v_law must be one of {V_LAWS}; got {law!r}")


class LIState(NamedTuple):
    """Memory of the linear-interpolation controller between samples."""

    theta_ref: np.ndarray  # θ_ref,n, shape (batch,)
    U: np.ndarray  # integrators U_1..U_p of (e_x, e_y, e_θ), shape (p, 3, batch)


class LIBackcalcState(NamedTuple):
    """Memory of the "backcalc" mode: LIState plus the last feasible command."""

    theta_ref: np.ndarray
    U: np.ndarray
    feasible: tuple | None  # (V, W), each (batch,); None before the first step


@dataclass(frozen=True)
class LinearInterpolation:
    """Linear-interpolation controller with p integrators (eqs. 11, 12, 20–23).

    Parameters
    ----------
    k : array, shape (batch,) — proportional gain (eq. 11), 0 ≤ k < 1.
    K : array, shape (batch, p) — integral gains K_1..K_p (eqs. 21, 23).
    Ts : sampling period in seconds.
    v_law : "lsq" (default), "arc" or "paper" (docs/reproduction.md).
    theta_ref0 : θ_ref,0, "state" (the robot's initial heading, e_θ,0 = 0) or "tangent"
        (the reference's initial tangent).
    antiwindup : "none" (default: the paper's controller, bit for bit), "conditional" or
        "clamp". **Our extension, not part of the paper**, which has no anti-windup.
        It exists because on the Pioneer model with its saturations (|u| ≤ 0.75 m/s,
        |u̇| ≤ 0.3 m/s² …) a robot starting at rest 1.4–1.5 m from the reference (the
        Sec. 5 experiments) cannot follow the commands of the approach; the integrators
        U_j of eqs. (20), (23) keep summing the large error, the correction Σ K_j U_j grows
        and the commanded V reaches thousands of m/s (docs/experiments.md).

        * "conditional" (conditional integration): on a sample whose command (V, W),
          computed with the updated integrators, exceeds ``limits`` (|V| > V_max or
          |W| > W_max), every integrator of that batch member keeps its previous value
          (all p × 3 components) and the command is recomputed with those frozen values.
          With ``gate`` = r, the integrators are also frozen while the position error
          |(e_x, e_y)| exceeds r m (integrate only near the reference).
        * "clamp": every component of the correction Σ K_j U_j added to the target
          (eqs. 21, 23) is clipped to [−clamp, clamp] (m for x, y; rad for θ); the
          integrators themselves are not changed.
        * "backcalc" (back-calculation, the standard scheme of Åström & Hägglund, here
          mapped onto the LI integrators by us): the command (V, W) is compared with the
          feasible one over one Ts — clipped to ``limits`` and, with ``accel_limits``
          (du_max, dw_max), to within du_max·Ts, dw_max·Ts of the previous feasible
          command — and the deficit, as a displacement (δV·Ts·cos θ, δV·Ts·sin θ, δW·Ts),
          is fed back into U_1 scaled so that the correction K_1·U_1 moves by ``k_aw``
          times it: U_1 += k_aw·δ/K_1. k_aw ∈ (0, 1]; 1 removes the whole excess in one
          step. The command itself is not changed (the plant saturates it).

        p = 0 has no integrator: every mode is then the paper's controller.
    limits : (V_max m/s, W_max rad/s), needed by "conditional" and by ``saturate_output``.
    clamp : bound of the "clamp" mode, > 0.
    gate : optional distance r > 0 in m of the "conditional" mode (above).
    k_aw : back-calculation gain of the "backcalc" mode, in (0, 1].
    accel_limits : optional (du_max m/s², dw_max rad/s²) of the "backcalc" mode.
    saturate_output : clip the returned (V, W) to ``limits`` (the plant's own clamp then
        has nothing to do; our extension too). Default False.
    hold : the stand-still fraction η (default 0.05; None: eq. 9 everywhere, the old
        behaviour). **Our decision, not the paper's**: at a reference that stands still
        the paper's steps leave the heading undefined. Eq. (9) points θ_ref,n+1 along the
        displacement (Δx_n, Δy_n) to the target of eq. (11), and once the reference stops
        that displacement is (1 − k)·e_n + ΣK_j U_j, the residual error, whose direction
        has nothing to do with the path: the robot turns by up to π in one Ts
        (|W| ≈ 28 rad/s at Ts = 0.1 s) to cover micrometres. With δ = η · s, s the
        reference's largest step max_n ‖z_ref,n+1 − z_ref,n‖ (its top speed × Ts,
        :attr:`~linterp.core.trajectories.Reference.step_scale`), a sample where

            ‖z_ref,n+1 − z_ref,n‖ < δ   and   ‖(e_x,n, e_y,n)‖ < δ

        (the reference stands still and the robot is on it, both at the scale of the
        problem) is *held*:

        * the heading reference keeps its last well-defined value instead of eq. (9):
          θ_ref,n+1 = θ_ref,n. Then Δθ_n = θ_d,n+1 − θ_n = (1 − k)·e_θ,n + ΣK_j U_j,θ
          (step 6 and eq. 12 unchanged), so |W_n| is what the heading error asks for in
          one Ts and nothing more;
        * V_n is the least-squares V of the first two rows of eq. (4) for that turn,
          towards z_d,n+1 of eqs. (11), (21), (23) (the "lsq" law, whatever ``v_law``:
          eq. 10 assumes the turn of eq. 9);
        * the integrators keep their values, U_j,n+1 = U_j,n (eqs. 20, 23 skipped): the
          lateral part of a residual error below δ cannot be removed without turning,
          and integrating it would wind the U_j up until the target leaves δ and the
          robot turns again.

        Elsewhere (on any moving reference, e.g. the Table 1 sinusoid, whose step never
        falls below 0.7·s) the command is eq. (9)'s, bit for bit. A reference that never
        moves has s = 0, so nothing is held.
    """

    k: np.ndarray
    K: np.ndarray
    Ts: float
    v_law: str = "lsq"
    theta_ref0: str = "state"
    name: str = field(default="LI", compare=False)
    antiwindup: str = "none"
    limits: tuple | None = None
    clamp: float | None = None
    saturate_output: bool = False
    gate: float | None = None
    k_aw: float | None = None
    accel_limits: tuple | None = None
    hold: float | None = HOLD

    def __post_init__(self):
        k = np.atleast_1d(np.asarray(self.k, dtype=float))
        K = np.asarray(self.K, dtype=float)
        if K.ndim == 1 and K.size == 0:
            K = np.zeros((k.size, 0))  # p = 0 for every batch member
        elif K.ndim == 1 and k.size == 1:
            K = K.reshape(1, -1)
        if K.ndim != 2 or K.shape[0] != k.size:
            raise LinterpError(f"K must have shape (batch, p) with batch={k.size}; got {K.shape}")
        if self.v_law not in V_LAWS:
            raise LinterpError(f"v_law must be one of {V_LAWS}; got {self.v_law!r}")
        if self.theta_ref0 not in ("state", "tangent"):
            raise LinterpError(f"theta_ref0 must be 'state' or 'tangent'; got {self.theta_ref0!r}")
        check_Ts(self.Ts)
        if self.antiwindup not in ANTIWINDUP:
            raise LinterpError(f"antiwindup must be one of {ANTIWINDUP}; got {self.antiwindup!r}")
        if self.limits is not None:
            lim = tuple(float(v) for v in np.ravel(self.limits))
            if len(lim) != 2 or not all(np.isfinite(v) and v > 0 for v in lim):
                raise LinterpError(
                    f"limits must be (V_max m/s, W_max rad/s), two finite numbers > 0; got {self.limits!r}"
                )
            object.__setattr__(self, "limits", lim)
        if (self.antiwindup in ("conditional", "backcalc") or self.saturate_output) and (
            self.limits is None
        ):
            raise LinterpError(
                "limits (V_max m/s, W_max rad/s) are required by antiwindup='conditional', "
                "'backcalc' and saturate_output",
                param="limits",
            )
        self._check_backcalc()
        self._check_hold()
        if self.antiwindup == "clamp" and not (
            self.clamp is not None and np.isfinite(self.clamp) and self.clamp > 0
        ):
            raise LinterpError(
                f"clamp must be a finite number > 0 (m, rad) for antiwindup='clamp'; got {self.clamp!r}"
            )
        if self.gate is not None and not (
            self.antiwindup == "conditional" and np.isfinite(self.gate) and self.gate > 0
        ):
            raise LinterpError(
                f"gate must be a finite number > 0 m, with antiwindup='conditional'; got {self.gate!r}"
            )
        object.__setattr__(self, "k", k)
        object.__setattr__(self, "K", K)

    def _check_hold(self):
        if self.hold is not None and not (np.isfinite(self.hold) and 0 <= self.hold < 1):
            raise LinterpError(
                f"hold must be a number in [0, 1) or None; got {self.hold!r}", param="hold"
            )

    def _check_backcalc(self):
        if self.antiwindup != "backcalc":
            return
        if not (self.k_aw is not None and np.isfinite(self.k_aw) and 0 < self.k_aw <= 1):
            raise LinterpError(
                f"k_aw must be in (0, 1] for antiwindup='backcalc'; got {self.k_aw!r}",
                param="k_aw",
            )
        if self.accel_limits is not None:
            acc = tuple(float(v) for v in np.ravel(self.accel_limits))
            if len(acc) != 2 or not all(np.isfinite(v) and v > 0 for v in acc):
                raise LinterpError(
                    f"accel_limits must be (du_max m/s², dw_max rad/s²), two numbers > 0; "
                    f"got {self.accel_limits!r}",
                    param="accel_limits",
                )
            object.__setattr__(self, "accel_limits", acc)

    @classmethod
    def from_roots(cls, roots, Ts: float, **kw) -> LinearInterpolation:
        """Controller whose error polynomial has the given roots (eqs. 26–27)."""
        k, K = gains_from_roots(np.atleast_2d(roots), Ts)
        return cls(k=k, K=K, Ts=Ts, **kw)

    @property
    def batch(self) -> int:
        return self.k.size

    @property
    def p(self) -> int:
        return self.K.shape[1]

    def params(self) -> dict[str, np.ndarray]:
        out = {"k": self.k}
        for j in range(self.p):
            out[f"K{j + 1}"] = self.K[:, j]
        return out

    def initial_state(self, pose: np.ndarray, reference: Reference) -> LIState:
        theta = np.broadcast_to(pose[2], (self.batch,)).astype(float)
        if self.theta_ref0 == "tangent":
            t0 = np.arctan2(reference.dy[0], reference.dx[0])
            theta_ref = theta + wrap_angle(t0 - theta)
        else:
            theta_ref = theta.copy()
        return LIState(theta_ref, np.zeros((self.p, 3, self.batch)))

    def step(self, state: LIState, pose: np.ndarray, reference: Reference, n: int):
        """Control (V_n, W_n) at sample n (Sec. 2.3 steps 1–6 with eqs. 20–23)."""
        x, y, th = pose[0], pose[1], pose[2]
        Ts = self.Ts
        # the arithmetic below is the literal one of steps 1–6 (results are unchanged by
        # the rewrite, tested bit for bit); it only avoids temporaries and masks
        e = np.empty((3,) + np.shape(x))
        np.subtract(reference.x[n], x, out=e[0])
        np.subtract(reference.y[n], y, out=e[1])
        np.subtract(state.theta_ref, th, out=e[2])
        U = state.U.copy()
        target = np.multiply(self.k, e)
        np.subtract(reference.x[n + 1], target[0], out=target[0])
        np.subtract(reference.y[n + 1], target[1], out=target[1])
        np.subtract(0.0, target[2], out=target[2])
        base = target.copy() if (self.p and self.antiwindup == "conditional") else None
        held = self._held(state, reference, n, e)  # None on a moving reference
        if self.p:
            U[0] += Ts * e  # eq. (20)
            for j in range(1, self.p):
                U[j] += Ts * U[j - 1]  # eq. (23), generalised
            if held is not None:
                U = np.where(held, state.U, U)  # held: nothing is integrated
            corr = np.einsum("bj,jcb->cb", self.K, U)
            if self.antiwindup == "clamp":
                corr = np.clip(corr, -self.clamp, self.clamp)
            target += corr
        else:
            target += 0.0  # as the literal formula does (keeps the sign of zeros)
        # target: eqs. (11), (21), (23); third row: −k·e_θ + ΣK_j U_j,θ
        hold = None if held is None else (held, state.theta_ref)
        V, W, theta_ref_next = self._command(x, y, th, target, hold)
        if base is not None:
            Vmax, Wmax = self.limits
            sat = (np.abs(V) > Vmax) | (np.abs(W) > Wmax)
            if self.gate is not None:
                sat |= np.hypot(e[0], e[1]) > self.gate
            if sat.any():
                # conditional integration (our extension): freeze U where saturated and
                # recompute the command with the previous integrators
                base += np.einsum("bj,jcb->cb", self.K, state.U)
                V0, W0, th0 = self._command(x, y, th, base, hold)
                V, W = np.where(sat, V0, V), np.where(sat, W0, W)
                theta_ref_next = np.where(sat, th0, theta_ref_next)
                U = np.where(sat, state.U, U)
        if self.antiwindup == "backcalc" and self.p:
            U, feasible = self._back_calculate(U, V, W, th, getattr(state, "feasible", None))
        if self.saturate_output:
            V = np.clip(V, -self.limits[0], self.limits[0])
            W = np.clip(W, -self.limits[1], self.limits[1])
        if self.antiwindup == "backcalc" and self.p:
            return V, W, LIBackcalcState(theta_ref_next, U, feasible)
        return V, W, LIState(theta_ref_next, U)

    def _back_calculate(self, U, V, W, th, previous):
        """Back-calculation (see the class docstring): U_1 += k_aw·δ/K_1."""
        Vs, Ws = V, W
        if self.accel_limits is not None and previous is not None:
            dv, dw = self.accel_limits[0] * self.Ts, self.accel_limits[1] * self.Ts
            Vs = np.clip(Vs, previous[0] - dv, previous[0] + dv)
            Ws = np.clip(Ws, previous[1] - dw, previous[1] + dw)
        Vs = np.clip(Vs, -self.limits[0], self.limits[0])
        Ws = np.clip(Ws, -self.limits[1], self.limits[1])
        dV, dW = Vs - V, Ws - W
        delta = np.stack([dV * self.Ts * np.cos(th), dV * self.Ts * np.sin(th), dW * self.Ts])
        U = U.copy()
        K1 = self.K[:, 0]
        # K_1 = 0 (no first integrator gain): nothing to feed back into
        U[0] += np.divide(self.k_aw * delta, K1, out=np.zeros_like(delta), where=K1 != 0)
        return U, (Vs, Ws)

    def _held(self, state, reference, n, e):
        """The batch members held at sample n (``hold`` in the class docstring): the
        reference moves less than δ = hold · reference.step_scale over the sample and the
        position error is below δ; None where no member is held (always on a moving
        reference, whose command is then eq. 9's, bit for bit)."""
        if self.hold is None:
            return None
        delta = self.hold * reference.step_scale
        step = np.hypot(reference.x[n + 1] - reference.x[n], reference.y[n + 1] - reference.y[n])
        still = step < delta
        if not np.any(still):
            return None
        held = still & (np.hypot(e[0], e[1]) < delta)
        return held if np.any(held) else None

    def _command(self, x, y, th, target, hold=None):
        """(V, W, θ_ref,n+1) that drive the robot to the target (steps 3–6, eqs. 9, 10, 12);
        ``hold`` = (held mask, θ_ref,n): the held members keep θ_ref,n (``hold`` in the
        class docstring)."""
        Ts = self.Ts
        dx, dy = target[0] - x, target[1] - y
        d = np.hypot(dx, dy)
        moving = d > _TINY
        # bearing of the target; with zero displacement there is nothing to reach (α = 0)
        alpha = wrap_angle(np.arctan2(dy, dx) - th)
        if not moving.all():
            alpha = np.where(moving, alpha, 0.0)
        turn = wrap_angle(2.0 * alpha)  # θ_ref,n+1 − θ_n = 2φ − 2θ_n, unwrapped near θ_n
        half = 0.5 * turn
        sigma = np.where(np.abs(alpha - half) < 1.0, 1.0, -1.0)
        theta_ref_next = th + turn  # eq. (9)
        dtheta = turn + target[2]  # θ_d,n+1 − θ_n, step 5
        W = dtheta / Ts  # eq. (12)
        V = linear_velocity(self.v_law, d, alpha, half, sigma, dtheta, Ts)
        if hold is not None:
            held, theta_ref = hold
            # θ_ref,n+1 = θ_ref,n; Δθ = (θ_ref,n − θ_n) − k·e_θ + ΣK_j U_j,θ (eq. 12)
            dtheta_h = (theta_ref - th) + target[2]
            V_h = linear_velocity("lsq", d, alpha, half, sigma, dtheta_h, Ts)
            V = np.where(held, V_h, V)
            W = np.where(held, dtheta_h / Ts, W)
            theta_ref_next = np.where(held, theta_ref, theta_ref_next)
        return V, W, theta_ref_next


def hard_controller(Ts: float, batch: int = 1, v_law: str = "lsq") -> LinearInterpolation:
    """The ideal controller of Sec. 2.2.1: k = 0, p = 0."""
    return LinearInterpolation(k=np.zeros(batch), K=np.zeros((batch, 0)), Ts=Ts, v_law=v_law)


def antiwindup_options(text: str | None, *, limits, accel_limits) -> tuple[dict, str]:
    """``none``, ``conditional[:gate_m]``, ``clamp:bound`` or ``backcalc[:K_aw]`` →
    (:class:`LinearInterpolation` options, file tag), checked by the controller itself.

    ``limits`` (V_max m/s, W_max rad/s) and, for backcalc, ``accel_limits`` (du_max m/s²,
    dw_max rad/s²) are the plant's (e.g. a :class:`~linterp.plants.Pioneer`'s ``u_max``,
    ``w_max``, ``du_max``, ``dw_max``); the modes are those of the class docstring (our
    extension, not in the paper). The tag names the files: ``""`` for none,
    ``_conditional``, ``_clamp05`` for ``clamp:0.5``, ``_backcalc03`` for ``backcalc:0.3``.
    """
    t = (text or "none").strip().lower()
    kind, _, arg = t.partition(":")
    if kind not in ANTIWINDUP:
        raise LinterpError(
            f"antiwindup must be one of {', '.join(ANTIWINDUP)} (with :value); got {text!r}",
            param="antiwindup",
        )
    if kind == "none":
        return {}, ""
    try:
        val = float(arg) if arg else None
    except ValueError:
        raise LinterpError(
            f"antiwindup value must be a number; got {text!r}", param="antiwindup"
        ) from None
    opts = _antiwindup_mode(kind, val, limits, accel_limits)
    try:  # the controller's own checks, on a one-member p = 1 controller, before any work
        LinearInterpolation.from_roots(np.array([[0.9, 0.9]]), 0.1, **opts)
    except LinterpError as exc:
        raise LinterpError(f"antiwindup {text!r}: {exc}", param="antiwindup") from None
    return opts, "_" + t.replace(":", "").replace(".", "")


def _antiwindup_mode(kind: str, val: float | None, limits, accel_limits) -> dict:
    """The options of one anti-windup mode (``val``: the number after the colon, if any)."""
    if kind == "conditional":
        return {"antiwindup": "conditional", "limits": tuple(limits), "gate": val}
    if kind == "clamp":
        if val is None:
            raise LinterpError(
                "antiwindup clamp needs a bound in m/rad, e.g. clamp:0.5", param="antiwindup"
            )
        return {"antiwindup": "clamp", "clamp": val}
    k_aw = 1.0 if val is None else val
    return {"antiwindup": "backcalc", "limits": tuple(limits), "k_aw": k_aw,
            "accel_limits": tuple(accel_limits)}  # fmt: skip
