"""Persistent mismatch of a plant: an additive E_n of eq. (18) per run, wrapping any plant.

The paper's integrators (eqs. 20–23) exist to reject a polynomial uncertainty E_n added
to the discretised model (eq. 18). :class:`AdditiveUncertainty` adds, after any plant's
step, a per-run sequence E_n (a constant and a ramp term, drawn by a scenario set), so
the same uncertainty can sit on the Pioneer as on the kinematic plant. The actuator gain
error held for a run is :class:`~linterp.plants.disturbance.ActuatorDisturbance` with a
constant δ; the compiled loop runs both (linterp_loop.c).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LinterpError
from ._wrap import PlantWrapper

__all__ = ["AdditiveUncertainty", "polynomial_uncertainty"]


@dataclass(frozen=True)
class AdditiveUncertainty(PlantWrapper):
    """x_{n+1} = plant step + E_n, ``E`` of shape (n_steps, 3, batch) or (n_steps, 3)."""

    plant: object
    E: np.ndarray

    @property
    def name(self) -> str:
        return f"{self.plant.name}+E"

    def step(self, state, V, W, n, Ts):
        if n >= self.E.shape[0]:
            raise LinterpError(f"E has {self.E.shape[0]} steps; step {n} was requested")
        nxt = self.plant.step(state, V, W, n, Ts)
        e = self.E[n]
        add = e if e.ndim == 2 else e[:, None]
        return np.concatenate([nxt[:3] + add, nxt[3:]]) if nxt.shape[0] > 3 else nxt + add


def polynomial_uncertainty(constant, ramp, n_steps: int) -> np.ndarray:
    """E_n = constant + ramp·n for n = 0..n_steps − 1: (n_steps, 3) from two (3,) vectors
    (the degree-1 E_n of eq. 18, which p = 2 integrators reject; p = 1 rejects the constant)."""
    c = np.asarray(constant, dtype=float).reshape(3)
    r = np.asarray(ramp, dtype=float).reshape(3)
    n = np.arange(n_steps, dtype=float)[:, None]
    return c[None, :] + r[None, :] * n
