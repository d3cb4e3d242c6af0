"""A closed-loop scenario: everything of a run except the controller.

The reference, the plant, the initial state, the cost window, the number of steps, the
divergence threshold and, for the Sec. 5.2 experiment, the actuator disturbance. Built
from a validated :class:`~linterp.scenario.config.Config` by :meth:`Scenario.from_config`,
or directly (the Sec. 5 experiments in :mod:`linterp.scenario.sec5`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.cost import CostWindow
from ..core.engine import SimulationResult
from ..core.trajectories import Reference, make_reference
from ..errors import LinterpError
from ..native.loop import closed_loop
from ..plants import make_plant
from ..plants.disturbance import ActuatorDisturbance, disturbance_deltas
from .config import Config, config_from_dict

__all__ = ["Disturbance", "Scenario"]


@dataclass(frozen=True)
class Disturbance:
    """Sec. 5.2: δ_V, δ_W ~ U(−bound, bound) per step, one seeded draw per run m."""

    bound: float
    runs: int
    seed: int = 0


@dataclass(frozen=True)
class Scenario:
    """Reference, plant, initial state, cost window and (optional) disturbance of a run."""

    Ts: float
    reference: Reference
    plant: object
    pose0: np.ndarray
    speeds0: np.ndarray
    window: CostWindow
    n_steps: int
    divergence_distance: float
    name: str = "scenario"
    disturbance: Disturbance | None = None
    segment: np.ndarray | None = None  # circles: the radius at each sample
    notes: dict = field(default_factory=dict)  # how the scenario was chosen, for metadata

    @classmethod
    def from_config(cls, cfg: Config | dict) -> Scenario:
        if isinstance(cfg, dict):
            cfg = config_from_dict(cfg)
        Ts = cfg.get("simulation.Ts")
        traj = cfg.section("trajectory")
        kind = traj.pop("kind")
        for k in ("start", "center"):
            if k in traj:
                traj[k] = tuple(traj[k])
        reference = make_reference(kind, Ts, **traj)
        plant_params = cfg.section("plant")
        plant = make_plant(plant_params.pop("kind"), **plant_params)
        n_steps = cfg.get("simulation.n_steps")
        if n_steps is None:
            n_steps = reference.n_steps
        elif n_steps > reference.n_steps:
            raise LinterpError(
                f"config key 'simulation.n_steps' must be in [1, {reference.n_steps}] for this "
                f"trajectory; got {n_steps}"
            )
        window = CostWindow(
            start_time=cfg.get("cost.start_time"),
            reach_distance=cfg.get("cost.reach_distance"),
        )
        return cls(
            Ts=Ts,
            reference=reference,
            plant=plant,
            pose0=np.array(cfg.get("initial.pose"), dtype=float),
            speeds0=np.array(cfg.get("initial.speeds"), dtype=float),
            window=window,
            n_steps=int(n_steps),
            divergence_distance=cfg.get("simulation.divergence_distance"),
            name=cfg.get("scenario.name"),
        )

    @property
    def batch(self) -> int | None:
        """The batch the scenario fixes (the disturbance's runs), or None for any."""
        return None if self.disturbance is None else self.disturbance.runs

    def run_plant(self):
        """The plant as simulated: wrapped in the seeded disturbance when there is one."""
        d = self.disturbance
        if d is None or d.bound <= 0:
            return self.plant
        return ActuatorDisturbance(
            self.plant, disturbance_deltas(d.seed, d.runs, self.n_steps, d.bound)
        )

    def run(self, controller, *, record: bool = True, on_step=None) -> SimulationResult:
        """Simulate a (batched) controller in this scenario: the compiled closed loop where
        it covers the run (:func:`linterp.native.loop.closed_loop`), else the numpy engine
        (``on_step``: see :func:`~linterp.core.engine.simulate`)."""
        return closed_loop(
            controller,
            self.run_plant(),
            self.reference,
            self.pose0,
            self.n_steps,
            speeds0=self.speeds0,
            record=record,
            window=self.window,
            divergence_distance=self.divergence_distance,
            on_step=on_step,
        )

    def describe(self) -> str:
        """One line for figure titles and summaries."""
        return (
            f"{self.name}: {self.reference.name}, {getattr(self.plant, 'name', 'plant')}, "
            f"Ts={self.Ts:g} s, {self.n_steps} steps"
        )
