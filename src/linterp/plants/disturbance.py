"""Multiplicative actuator disturbance (paper Sec. 5.2), wrapping any plant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LinterpError
from ._wrap import PlantWrapper

__all__ = ["ActuatorDisturbance", "disturbance_deltas"]


@dataclass(frozen=True)
class ActuatorDisturbance(PlantWrapper):
    """Multiplicative actuator noise of Sec. 5.2: V ← V(1 + δ_V), W ← W(1 + δ_W).

    ``deltas`` has shape (n_steps, 2, batch) or (n_steps, 2, 1) (one draw shared by every
    batch member, so controllers compared in one batch see the same disturbance). Build
    it from a generator with :meth:`from_rng`. Wraps any plant.
    """

    plant: object
    deltas: np.ndarray

    @classmethod
    def from_rng(
        cls, plant, rng: np.random.Generator, n_steps: int, bound: float = 0.2, batch: int = 1
    ) -> ActuatorDisturbance:
        if not (np.isfinite(bound) and 0 <= bound < 1):
            raise LinterpError(f"disturbance bound must be in [0, 1); got {bound!r}")
        return cls(plant, rng.uniform(-bound, bound, size=(n_steps, 2, batch)))

    @property
    def name(self) -> str:
        return f"{self.plant.name}+disturbance"

    def step(self, state, V, W, n, Ts):
        if n >= self.deltas.shape[0]:
            raise LinterpError(
                f"disturbance has {self.deltas.shape[0]} steps; step {n} was requested"
            )
        dv, dw = self.deltas[n]
        if dv.size not in (1, np.size(V)):
            raise LinterpError(
                f"disturbance deltas have batch {dv.size}; the simulation has batch "
                f"{np.size(V)} (use batch=1 to share one draw, or batch={np.size(V)})"
            )
        return self.plant.step(state, V * (1.0 + dv), W * (1.0 + dw), n, Ts)


def disturbance_deltas(seed: int, runs: int, n_steps: int, bound: float = 0.2) -> np.ndarray:
    """(δ_V, δ_W) ~ U(−bound, bound) of Sec. 5.2, shape (n_steps, 2, runs).

    Run m draws from ``SeedSequence(seed, spawn_key=(m,))``: its disturbance depends on
    (seed, m) only — not on the number of runs, nor on the controller, which all see the
    same array.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise LinterpError(f"seed must be an integer >= 0; got {seed!r}", param="seed")
    if isinstance(runs, bool) or not isinstance(runs, int | np.integer) or runs < 1:
        raise LinterpError(f"runs must be an integer >= 1; got {runs!r}", param="runs")
    if not (np.isfinite(bound) and 0 <= bound < 1):
        raise LinterpError(f"bound must be in [0, 1); got {bound!r}", param="bound")
    out = np.empty((n_steps, 2, runs))
    for m in range(runs):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(m,)))
        out[:, :, m] = rng.uniform(-bound, bound, size=(n_steps, 2))
    return out
