"""The velocity-input dynamic model of a unicycle robot (Pioneer), RK4 with saturations."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import LinterpError
from .kinematic import with_speeds

__all__ = ["Pioneer", "PIONEER_PARAMETERS", "PIONEER_BACKENDS"]


# θ1..θ6 of the velocity-input dynamic model (docs/reproduction.md; Martins et al. 2008, De La Cruz &
# Carelli 2008), as published in that group's public model library. No identified set
# exists for the Pioneer 3-AT: a P3-DX set stands in for it.
PIONEER_PARAMETERS: dict[str, tuple[float, ...]] = {
    "p3dx-laser": (0.2604, 0.2509, -0.000499, 0.9965, 0.00263, 1.0768),
    "p3dx": (0.5338, 0.2168, -0.0134, 0.9560, -0.0843, 1.0590),
    "pioneer2": (0.3037, 0.2768, -0.0004018, 0.9835, 0.003818, 1.0725),
}


# "auto" and "numpy" are the same numpy step; whole closed loops run compiled in
# linterp.native, which reads this plant's parameters (linterp_plants.c)
PIONEER_BACKENDS = ("auto", "numpy")


@dataclass(frozen=True)
class Pioneer:
    """Velocity-input dynamic model of a unicycle robot (docs/reproduction.md), state (x, y, ψ, u, ω).

        ẋ = u cos ψ − a ω sin ψ,   ẏ = u sin ψ + a ω cos ψ,   ψ̇ = ω
        u̇ = (θ3/θ1) ω² − (θ4/θ1) u + u_ref/θ1
        ω̇ = −(θ5/θ2) u ω − (θ6/θ2) ω + ω_ref/θ2

    The commands are clamped to |u_ref| ≤ u_max, |ω_ref| ≤ w_max, the accelerations to
    |u̇| ≤ du_max, |ω̇| ≤ dw_max and the speeds to the same limits as the commands (the
    library's saturations). Integrated by RK4 with ``substeps`` steps per Ts.

    :meth:`step` is the numpy implementation, vectorised over the batch (``backend``
    "auto" and "numpy" both name it). Whole closed loops on this plant run in the compiled
    loop of :mod:`linterp.native`, whose ``pioneer_step`` is the same RK4 in C.

    ``theta_rows``, an optional (6, batch) array, gives every batch member its own
    θ1..θ6 (plant uncertainty in a scenario set); ``parameters`` then only names the set
    they were drawn around. θ1, θ2 must be > 0.
    """

    parameters: str = "p3dx-laser"
    a: float = 0.0
    substeps: int = 10
    u_max: float = 0.75
    w_max: float = 1.745
    du_max: float = 0.3
    dw_max: float = 1.745
    saturate: bool = True
    saturate_accel: bool = True
    backend: str = "auto"
    name: str = "pioneer"
    n_state: int = 5
    theta: tuple = field(init=False, repr=False)
    theta_rows: object = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        if self.parameters not in PIONEER_PARAMETERS:
            raise LinterpError(
                f"pioneer parameters must be one of {sorted(PIONEER_PARAMETERS)}; "
                f"got {self.parameters!r}"
            )
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise LinterpError(f"substeps must be an integer >= 1; got {self.substeps!r}")
        for nm in ("u_max", "w_max", "du_max", "dw_max"):
            v = getattr(self, nm)
            if not (np.isfinite(v) and v > 0):
                raise LinterpError(f"{nm} must be a finite number > 0; got {v!r}")
        if self.backend not in PIONEER_BACKENDS:
            raise LinterpError(
                f"pioneer backend must be one of {PIONEER_BACKENDS}; got {self.backend!r}"
            )
        theta = PIONEER_PARAMETERS[self.parameters]
        if self.theta_rows is not None:
            rows = np.array(self.theta_rows, dtype=float)
            if rows.ndim != 2 or rows.shape[0] != 6 or not np.isfinite(rows).all():
                raise LinterpError(
                    f"theta_rows must be finite with shape (6, batch); got {rows.shape}",
                    param="theta_rows",
                )
            if (rows[:2] <= 0).any():
                raise LinterpError(
                    "`theta_rows`: θ1 and θ2 must be > 0 in every row", param="theta_rows"
                )
            rows.setflags(write=False)
            theta = tuple(rows)  # six arrays of shape (batch,): the same formulas, per row
        object.__setattr__(self, "theta", theta)

    def initial_state(self, pose, speeds=None):
        return with_speeds(pose, speeds)

    def _rhs(self, s, u_ref, w_ref):
        t1, t2, t3, t4, t5, t6 = self.theta
        _, _, psi, u, w = s
        c, sn = np.cos(psi), np.sin(psi)
        du = (t3 / t1) * w * w - (t4 / t1) * u + u_ref / t1
        dw = -(t5 / t2) * u * w - (t6 / t2) * w + w_ref / t2
        if self.saturate_accel:
            du = np.clip(du, -self.du_max, self.du_max)
            dw = np.clip(dw, -self.dw_max, self.dw_max)
        return np.stack([u * c - self.a * w * sn, u * sn + self.a * w * c, w, du, dw])

    def step_reference(self, state, V, W, n, Ts):
        """The plain RK4 of the full five-state system, stage by stage.

        Kept as the readable definition of the integrator; :meth:`step` computes the
        same numbers (bit for bit, tested) in far fewer array operations.
        """
        if self.saturate:
            V = np.clip(V, -self.u_max, self.u_max)
            W = np.clip(W, -self.w_max, self.w_max)
        h = Ts / self.substeps
        s = state
        for _ in range(self.substeps):
            k1 = self._rhs(s, V, W)
            k2 = self._rhs(s + 0.5 * h * k1, V, W)
            k3 = self._rhs(s + 0.5 * h * k2, V, W)
            k4 = self._rhs(s + h * k3, V, W)
            s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            if self.saturate:
                s[3] = np.clip(s[3], -self.u_max, self.u_max)
                s[4] = np.clip(s[4], -self.w_max, self.w_max)
        return s

    def step(self, state, V, W, n, Ts):
        """RK4 with ``substeps`` steps per Ts, restructured for speed (same arithmetic).

        The right-hand side of (u, ω, ψ) does not depend on (x, y), so the RK4 stages of
        (u, ω, ψ) are computed first, substep after substep, and the position stages
        are never formed. Then cos ψ and sin ψ of all 4·substeps stages are taken in one
        call each, and x, y advance by the RK4 weights substep by substep. Every
        floating-point operation is one that :meth:`step_reference` performs, in the same
        order, so the results are bit-identical (tested); the gain is far fewer and
        allocation-free array operations on contiguous rows (docs/performance.md).
        """
        return self.step_numpy(state, V, W, n, Ts)

    def step_numpy(self, state, V, W, n, Ts):
        """The numpy implementation of :meth:`step`, whatever ``backend`` says."""
        state = np.asarray(state, dtype=float)
        if state.ndim != 2:  # one unbatched state (5,) or more batch axes: use (5, B) rows
            flat = state.reshape(5, -1)
            V = np.broadcast_to(V, state.shape[1:]).reshape(-1)
            W = np.broadcast_to(W, state.shape[1:]).reshape(-1)
            return self.step_numpy(flat, V, W, n, Ts).reshape(state.shape)
        if self.saturate:
            V = np.clip(V, -self.u_max, self.u_max)
            W = np.clip(W, -self.w_max, self.w_max)
        S = self._velocity_stages(state, V, W, Ts)
        return self._advance_pose(state, S, Ts)

    def _rhs_inplace(self, V, W, shape):
        """d ← (u̇, ω̇, ω) at s = (u, ω, ψ), in place, with the accelerations clamped."""
        t1, t2, t3, t4, t5, t6 = self.theta
        drive_u = np.broadcast_to(np.asarray(V, dtype=float) / t1, shape)
        drive_w = np.broadcast_to(np.asarray(W, dtype=float) / t2, shape)
        c3, c4, c5, c6 = t3 / t1, t4 / t1, -(t5 / t2), t6 / t2
        sat_acc, du_max, dw_max = self.saturate_accel, self.du_max, self.dw_max
        mul, add, sub, vmax, vmin = np.multiply, np.add, np.subtract, np.maximum, np.minimum
        t = np.empty(shape)

        def rhs(s, d):
            u, w = s[0], s[1]
            du, dw = d[0], d[1]
            # (c3·ω)·ω − c4·u + V/θ1 and (−c5·u)·ω − c6·ω + W/θ2, in _rhs's order
            mul(c3, w, out=du)
            mul(du, w, out=du)
            mul(c4, u, out=t)
            sub(du, t, out=du)
            add(du, drive_u, out=du)
            mul(c5, u, out=dw)
            mul(dw, w, out=dw)
            mul(c6, w, out=t)
            sub(dw, t, out=dw)
            add(dw, drive_w, out=dw)
            if sat_acc:  # np.clip(x, lo, hi) is max(min(...)) elementwise: same values
                vmin(vmax(du, -du_max, out=du), du_max, out=du)
                vmin(vmax(dw, -dw_max, out=dw), dw_max, out=dw)
            d[2] = w

        return rhs

    def _velocity_stages(self, state, V, W, Ts):
        """S[4·j + i] = (u, ω, ψ) of RK4 stage i of substep j; S[4·m] the final state.

        Rows (u, ω, ψ) are contiguous so that the stage updates and the RK4 combination act
        on all three in one call each.
        """
        shape = state.shape[1:]
        m = self.substeps
        h = Ts / m
        half_h, sixth_h = 0.5 * h, h / 6.0
        sat, u_max, w_max = self.saturate, self.u_max, self.w_max
        mul, add, vmax, vmin = np.multiply, np.add, np.maximum, np.minimum
        rhs = self._rhs_inplace(V, W, shape)
        S = np.empty((4 * m + 1, 3) + shape)
        D = np.empty((4, 3) + shape)  # D[i]: the derivative (u̇, ω̇, ω) at stage i
        t3_ = np.empty((3,) + shape)
        t3b = np.empty((3,) + shape)
        S[0, 0], S[0, 1], S[0, 2] = state[3], state[4], state[2]
        for j in range(m):
            r = 4 * j
            s0 = S[r]
            rhs(s0, D[0])
            for i, c in ((1, half_h), (2, half_h), (3, h)):
                add(s0, mul(c, D[i - 1], out=t3_), out=S[r + i])
                rhs(S[r + i], D[i])
            # s + (h/6)·(((k1 + 2·k2) + 2·k3) + k4)
            mul(2.0, D[1], out=t3_)
            add(D[0], t3_, out=t3_)
            mul(2.0, D[2], out=t3b)
            add(t3_, t3b, out=t3_)
            add(t3_, D[3], out=t3_)
            mul(sixth_h, t3_, out=t3_)
            nxt = S[r + 4]
            add(s0, t3_, out=nxt)
            if sat:
                vmin(vmax(nxt[0], -u_max, out=nxt[0]), u_max, out=nxt[0])
                vmin(vmax(nxt[1], -w_max, out=nxt[1]), w_max, out=nxt[1])
        return S

    def _advance_pose(self, state, S, Ts):
        """x, y by the RK4 weights of every stage's (u, ω, ψ); ψ, u, ω from the last stage."""
        shape = state.shape[1:]
        m = self.substeps
        sixth_h = (Ts / m) / 6.0
        U, Om, Psi = S[:, 0], S[:, 1], S[:, 2]
        out = np.empty_like(state)
        out[2], out[3], out[4] = Psi[4 * m], U[4 * m], Om[4 * m]
        u, w, psi = U[: 4 * m], Om[: 4 * m], Psi[: 4 * m]
        cos, sin = np.cos(psi), np.sin(psi)
        for row, (first, second, sign) in enumerate(((cos, sin, -1.0), (sin, cos, 1.0))):
            # ẋ = u cos ψ − a ω sin ψ,  ẏ = u sin ψ + a ω cos ψ at every stage
            k = u * first
            if sign < 0:
                k -= (self.a * w) * second
            else:
                k += (self.a * w) * second
            k = k.reshape((m, 4) + shape)
            inc = k[:, 0] + 2.0 * k[:, 1]
            inc += 2.0 * k[:, 2]
            inc += k[:, 3]
            inc *= sixth_h
            pos = state[row].copy()
            for j in range(m):
                pos += inc[j]
            out[row] = pos
        return out
