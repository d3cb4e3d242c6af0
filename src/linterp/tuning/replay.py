"""Rebuild one scenario of a scenario set and run one row of a gains file on it, recorded.

``linterp validate`` gives each fresh scenario an index i; scenario i is drawn from
``SeedSequence(seed, (1000, stream, i))`` alone (:meth:`ScenarioSet.draw_one`), so it can
be rebuilt without the others. :func:`replay_scenarios` runs the gains on those scenarios
twice: costs-only on the path validation takes (:func:`linterp.tuning.robust.run_block`,
so its costs are the validation table's), and recorded on the numpy engine for a figure
(the same closed loop; the compiled loop agrees with it to about 1e-12,
docs/compiled-loop.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.cost import CostWindow
from ..core.engine import SimulationResult, simulate
from ..errors import LinterpError
from ..io.kinds import GAINS_KINDS, read_table
from ..io.results import family_of
from ..plants import ActuatorDisturbance
from ..scenario.config import config_from_dict
from ..scenario.sets import TUNING_STREAM, VALIDATION_STREAM, DrawnScenario, load_scenario_set
from .robust import build_candidates, run_block, set_plant
from .validation import _pick_row

__all__ = ["STREAMS", "Replay", "replay_scenarios", "scenario_status", "describe_scenario"]

STREAMS = {"tuning": TUNING_STREAM, "validation": VALIDATION_STREAM}


@dataclass(frozen=True)
class Replay:
    """One scenario rebuilt: the drawn scenario, the costs of the validation path
    (``cost_reach``, ``cost_whole``, ``iae``, ``reached_at``, ``diverged_at``, …, scalars)
    and the recorded run."""

    index: int
    scenario: DrawnScenario
    costs: dict
    result: SimulationResult
    controller: object
    p: int
    row: str


def scenario_status(diverged_at: int, reached_at: int) -> str:
    """``diverged`` (left the divergence distance), ``never_reached`` (never came within
    the reach distance: the reach cost is ∞) or ``ok``."""
    if diverged_at >= 0:
        return "diverged"
    return "never_reached" if reached_at < 0 else "ok"


def describe_scenario(sc: DrawnScenario) -> str:
    """Family and its parameters, the start and the plant of a drawn scenario, one line."""
    params = ", ".join(
        f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={Path(str(v)).name}"
        for k, v in sc.params.items()
    )
    x, y, th = sc.pose0
    start = f"start ({x:.3g}, {y:.3g}, {th:.3g} rad), {sc.offset:.3g} m off, " + (
        "at rest" if sc.at_rest else f"moving ({sc.speeds0[0]:.3g} m/s, {sc.speeds0[1]:.3g} rad/s)"
    )
    plant = f"plant {sc.parameters}" + (
        f", disturbance ±{sc.disturbance_bound:.3g}" if sc.disturbance_bound > 0 else ""
    )
    return f"{sc.kind} ({params}); {start}; {plant}"


def _recorded(sset, sc: DrawnScenario, ctrl, reach_distance: float) -> SimulationResult:
    """One recorded run of ``ctrl`` (batch 1) on scenario ``sc``: the numpy engine with the
    scenario's plant, start, disturbance and divergence distance, the reach window."""
    plant = set_plant(sset, sc.parameters, theta_rows=sc.theta[:, None])
    pl = plant
    if sc.disturbance_bound > 0:
        plant = ActuatorDisturbance(plant, sc.deltas[:, :, None])
    return simulate(
        ctrl, plant, sc.reference, sc.pose0, sset.n_steps, speeds0=sc.speeds0, record=True,
        window=CostWindow(0.0, reach_distance), divergence_distance=sset.divergence_distance,
        saturation=(pl.u_max, pl.w_max),
    )  # fmt: skip


def replay_scenarios(gains, scenario_set, indices, *, sim: int | None = None, seed: int = 0,
                     stream: str = "validation", reach_distance: float = 0.05) -> list[Replay]:  # fmt: skip
    """Row ``sim`` of ``gains`` (default the best, as ``validate`` picks it) on scenarios
    ``indices`` of ``stream`` of ``scenario_set`` with ``seed``: one :class:`Replay` each."""
    if stream not in STREAMS:
        raise LinterpError(f"--stream must be tuning or validation; got {stream!r}", param="stream")
    if not (np.isfinite(reach_distance) and reach_distance > 0):
        raise LinterpError(
            f"--reach-distance must be > 0 m; got {reach_distance}", param="reach_distance"
        )
    gains = Path(gains)
    table = read_table(gains, GAINS_KINDS, "gains")  # the reader and the row of validate
    df, meta = table.df, table.meta
    sset = load_scenario_set(scenario_set)
    p, fam = int(meta["p"]), family_of(meta)
    row, how = _pick_row(table, sim)
    draws = df[fam.draw_columns(p)].to_numpy(dtype=float)[row : row + 1]
    cfg = config_from_dict(meta["config"])
    options = meta.get("antiwindup_options") or {}
    options = {k: tuple(v) if isinstance(v, list) else v for k, v in options.items()}
    ctrl = build_candidates(meta["controller"], p, draws, cfg, meta.get("v_law"), options)
    out = []
    for i in indices:
        sc = sset.draw_one(seed, int(i), STREAMS[stream])
        costs = {
            k: np.asarray(v).ravel()[0]
            for k, v in run_block(sset, [sc], ctrl, reach_distance).items()
        }
        res = _recorded(sset, sc, ctrl, reach_distance)
        out.append(Replay(int(i), sc, costs, res, ctrl, p, how))
    return out
