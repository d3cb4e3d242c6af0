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

    def step(self, state, V, W, n, Ts):
        """RK4 of the full five-state system, stage by stage, ``substeps`` steps per Ts.

        The readable definition of the integrator, vectorised over the batch; the compiled
        closed loop's ``pioneer_step`` (linterp_plants.c) is the same arithmetic in C.
        A single state (5,) or more batch axes are accepted too.
        """
        state = np.asarray(state, dtype=float)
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
