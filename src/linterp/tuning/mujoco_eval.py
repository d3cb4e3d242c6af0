"""Candidates × scenarios of a scenario set on the MuJoCo Pioneer 3-AT (validation plant).

A scenario set spreads the analytic Pioneer's θ1..θ6: θ_i = θ_i,nominal·(1 + s·(2u_i − 1)),
u_i ~ U(0, 1) drawn per scenario, s the set's ``plant.spread``. On the MuJoCo plant the
same draws u_1..u_4 spread four physical parameters of the robot around the nominal
model, each by its own relative half-width (:data:`MUJOCO_SPREAD`):

    friction μ = 1.0·(1 + 0.4·(2u_1 − 1))     0.6 … 1.4   (floors: smooth to rough)
    chassis mass = 12·(1 + 0.25·(2u_2 − 1))    9 … 15 kg   (payload and batteries)
    wheel radius = 0.111·(1 + 0.03·(2u_3 − 1)) ± 3 %      (tyre wear and pressure)
    geometric track = 0.394·(1 + 0.03·(2u_4 − 1)) ± 3 %

u_i is recovered exactly from the drawn θ_i, so the MuJoCo scenarios are the set's own
scenarios (the same references, starts and actuator disturbances), and a set with
s = 0 gives the nominal robot. The firmware keeps its nominal radius and calibrated
effective track: a member's difference from the nominal robot is uncertainty the
controller has to reject. Each distinct member is one MjModel; all members advance
together through mujoco.rollout (:class:`~linterp.plants.mujoco_rollout.MujocoBatch`).
"""

from __future__ import annotations

import numpy as np

from ..core.cost import CostWindow
from ..core.engine import simulate
from ..plants import PIONEER_PARAMETERS, ActuatorDisturbance
from ..scenario.sets import ScenarioSet
from .robust import scenario_batch, scenario_columns

__all__ = ["MUJOCO_SPREAD", "mujoco_members", "run_block_mujoco"]

# parameter: (nominal, relative half-width at u = 0 or 1), in the order of θ1..θ4's draws
MUJOCO_SPREAD = {
    "friction": (1.0, 0.4),
    "mass": (12.0, 0.25),
    "wheel_radius": (0.111, 0.03),
    "track": (0.394, 0.03),
}


def mujoco_members(sset: ScenarioSet, scenarios: list, options: dict | None = None
                   ) -> dict[str, np.ndarray]:  # fmt: skip
    """Each scenario's MuJoCo parameters, (S,) arrays, from its drawn θ1..θ4; a parameter
    among the plant ``options`` (friction, mass, wheel_radius, track) is that value for
    every scenario instead (a what-if: the same scenarios on one floor, say)."""
    S = len(scenarios)
    fixed = {k: np.full(S, float(v)) for k, v in (options or {}).items() if k in MUJOCO_SPREAD}
    if sset.spread > 0:
        nominal = np.stack([np.asarray(PIONEER_PARAMETERS[sc.parameters]) for sc in scenarios])
        theta = np.stack([sc.theta for sc in scenarios])
        unit = (theta / nominal - 1.0) / sset.spread  # 2u − 1, in [−1, 1]
    else:
        unit = np.zeros((S, 6))
    spread = {
        k: nom * (1.0 + width * unit[:, i])
        for i, (k, (nom, width)) in enumerate(MUJOCO_SPREAD.items())
    }
    return spread | fixed


def run_block_mujoco(sset: ScenarioSet, scenarios: list, controller, reach_distance: float,
                     plant_options: dict | None = None) -> dict:  # fmt: skip
    """:func:`~linterp.tuning.robust.run_block` on the MuJoCo plant: member c·S + s is
    candidate c on scenario s with scenario s's MuJoCo parameters; the commands are the
    compiled controller step's where it covers the controller (the path followers, which
    read the whole reference, run their numpy step)."""
    from ..native.loop import with_compiled_step
    from ..plants.mujoco_rollout import MujocoBatch

    S = len(scenarios)
    reps = controller.batch // S
    ref, pose0, speeds0, pioneer = scenario_batch(sset, scenarios, reps)
    opts = dict(plant_options or {})
    members = {k: np.tile(v, reps) for k, v in mujoco_members(sset, scenarios, opts).items()}
    shared = {k: v for k, v in opts.items() if k not in members}
    plant = MujocoBatch(**members, **shared)
    run_plant = plant
    if isinstance(pioneer, ActuatorDisturbance):
        run_plant = ActuatorDisturbance(plant, pioneer.deltas)
    res = simulate(
        with_compiled_step(controller), run_plant, ref, pose0, sset.n_steps, speeds0=speeds0,
        record=False, window=CostWindow(0.0, reach_distance),
        divergence_distance=sset.divergence_distance, saturation=(plant.v_max, plant.w_max),
    )  # fmt: skip
    return scenario_columns(res.values, res.diverged_at, res.window_start)
