"""Candidates × scenarios in one vectorised run, and their per-scenario costs.

Every candidate gain vector is simulated on every scenario of a scenario set
(:mod:`linterp.scenario.sets`) in one batch: batch member b = c·S + s is candidate c on
scenario s, with its own reference column, initial state, plant parameters θ1..θ6 and
disturbance. The loop runs over time only (the engine's), so the results do not depend
on how the candidates are cut into chunks, on the number of workers or on the backend.

Per scenario three costs are accumulated online, costs-only (the compiled loop's or the
numpy engine's :class:`~linterp.core.cost.CostAccumulator`, the same sums):

* ``cost_reach`` — C^Φ of eq. (25) from the first sample where the position error is at
  most ``reach_distance`` (the paper's "when the robot reaches the desired trajectory");
* ``cost_whole`` — C^Φ of eq. (25) over the whole run from t = 0;
* ``iae`` — Σ|e_i|·Ts over the whole run, in m·s.

A run that diverged (or, for ``cost_reach``, never reached) costs +inf. A candidate is
infeasible if it has an infinite cost in any scenario, or if its mean share of control
samples spent saturated exceeds an optional bound; its objective is then +inf. The
objectives are :mod:`linterp.tuning.objectives`, the validation statistics
:mod:`linterp.tuning.statistics`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..core.controllers import antiwindup_options
from ..core.cost import CostWindow
from ..core.engine import simulate
from ..core.families import family
from ..core.trajectories import Reference
from ..errors import LinterpError
from ..plants import ActuatorDisturbance, Pioneer
from ..plants.mismatch import AdditiveUncertainty
from ..scenario.config import config_from_dict
from ..scenario.sets import TUNING_STREAM, ScenarioSet
from .backends import check_backend, map_chunks
from .objectives import cost_column, parse_objective, robust_objective
from .strata import family_labels

__all__ = [
    "METRIC_COLUMNS",
    "check_run",
    "check_scenario_memory",
    "scenario_batch",
    "scenario_columns",
    "run_block",
    "run_block_numpy",
    "evaluate",
    "RobustResult",
    "set_plant",
    "antiwindup_for_set",
]

_REF_FIELDS = ("x", "y", "dx", "dy", "ddx", "ddy")


# ----------------------------------------------------------------------------- batches


def set_plant(sset: ScenarioSet, parameters: str | None = None, **kw) -> Pioneer:
    """The Pioneer every run of a scenario set drives: identified set ``parameters`` (the
    set's first by default), saturated as the set says; ``kw``: more Pioneer fields
    (``theta_rows``). Its ``u_max``, ``w_max``, ``du_max``, ``dw_max`` are the limits an
    anti-windup setting is parsed with (:func:`~linterp.core.controllers.antiwindup_options`)."""
    return Pioneer(
        parameters=parameters or sset.parameters[0],
        saturate=sset.saturate,
        saturate_accel=sset.saturate,
        **kw,
    )


def antiwindup_for_set(sset: ScenarioSet, text: str | None) -> tuple[dict, str]:
    """(LinearInterpolation options, file tag) of an anti-windup setting, parsed by the
    controller with the limits of the set's Pioneer (:func:`set_plant`)."""
    plant = set_plant(sset)
    return antiwindup_options(
        text, limits=(plant.u_max, plant.w_max), accel_limits=(plant.du_max, plant.dw_max)
    )


def scenario_batch(sset: ScenarioSet, scenarios: list, reps: int):
    """(reference, pose0, speeds0, plant) of ``reps`` candidates × these scenarios.

    Member b = c·S + s runs scenario s; the reference is (N+1, reps·S), the plant a
    Pioneer with per-member θ1..θ6, wrapped in the actuator disturbance when any drawn
    scenario has one (members without it get δ = 0, and V·(1 + 0) = V exactly).
    """
    N = sset.n_steps
    cols = {
        f: np.stack([getattr(sc.reference, f) for sc in scenarios], axis=1) for f in _REF_FIELDS
    }
    ref = Reference(sset.Ts, name=sset.name, **{f: np.tile(v, (1, reps)) for f, v in cols.items()})
    pose0 = np.tile(np.stack([sc.pose0 for sc in scenarios], axis=1), (1, reps))
    speeds0 = np.tile(np.stack([sc.speeds0 for sc in scenarios], axis=1), (1, reps))
    theta = np.tile(np.stack([sc.theta for sc in scenarios], axis=1), (1, reps))
    plant = set_plant(sset, scenarios[0].parameters, theta_rows=theta)
    if any(sc.actuated for sc in scenarios):
        deltas = np.stack([sc.deltas for sc in scenarios], axis=2)  # (N, 2, S)
        plant = ActuatorDisturbance(plant, np.tile(deltas, (1, 1, reps)))
    if any(sc.E is not None for sc in scenarios):  # the additive E_n of eq. (18), per member
        zero = np.zeros((N, 3))
        E = np.stack([zero if sc.E is None else sc.E for sc in scenarios], axis=2)
        plant = AdditiveUncertainty(plant, np.tile(E, (1, 1, reps)))
    if ref.n_steps != N:  # every drawn reference has exactly N + 1 samples (ScenarioSet._reference)
        raise LinterpError(
            f"scenario references have {ref.n_steps} steps; the set has {N}", param="scenarios"
        )
    return ref, pose0, speeds0, plant


def scenario_mismatch(scenarios: list, reps: int) -> dict:
    """The engine's ``measurement_noise`` (N + 1, 3, reps·S) and ``delay`` (reps·S,) of
    the scenarios, each None when no scenario has one."""
    out: dict = {"measurement_noise": None, "delay": None}
    if any(sc.noise is not None for sc in scenarios):
        n1 = next(sc.noise for sc in scenarios if sc.noise is not None).shape[0]
        w = [np.zeros((n1, 3)) if sc.noise is None else sc.noise for sc in scenarios]
        out["measurement_noise"] = np.tile(np.stack(w, axis=2), (1, 1, reps))
    if any(sc.delay for sc in scenarios):
        out["delay"] = np.tile(np.array([sc.delay for sc in scenarios], dtype=np.int64), reps)
    return out


def scenario_columns(values: dict, diverged_at: np.ndarray, window_start: np.ndarray) -> dict:
    """The per-member columns of the module docstring from a run's metrics (either
    engine's): the window opened at reach_distance gives ``cost_reach``."""
    return {
        "cost_reach": values["cost"],
        "cost_whole": values["cost_whole"],
        "iae": values["iae_whole"],
        "effort": values["effort_whole"],
        "reached_at": np.asarray(window_start, dtype=np.int64),
        "diverged_at": np.asarray(diverged_at, dtype=np.int64),
        "saturated_share": values["saturated_share"],
        "reversing_share": values["reversing_share"],
        "peak_error": values["peak_error"],
        "jerk": values["jerk"],
        "cost_window": values["cost"],  # run_block replaces it for a named window
    }


def run_block(sset: ScenarioSet, scenarios: list, controller, reach_distance: float,
              window=None, start_n=None) -> dict:  # fmt: skip
    """Simulate ``controller`` (batch = candidates·S, member c·S + s) on the scenarios,
    costs-only, every metric accumulated online.

    The compiled loop runs it (:func:`linterp.native.loop.scenario_costs`, each scenario's
    arrays passed once); where it cannot (no extension, or a controller it does not
    cover), the numpy engine does (:func:`run_block_numpy`). With a ``late`` or
    ``common`` :class:`~linterp.scenario.windows.NamedWindow` (``start_n``: the common
    window's start per scenario), a second run gives ``cost_window``; otherwise
    ``cost_window`` is the ``reach`` or ``whole`` cost.
    """
    out = _run_window(sset, scenarios, controller, CostWindow(0.0, reach_distance))
    kind = "reach" if window is None else window.kind
    if kind in ("reach", "whole"):
        out["cost_window"] = out["cost_reach" if kind == "reach" else "cost_whole"]
        return out
    starts = (
        None
        if start_n is None
        else np.tile(np.asarray(start_n), controller.batch // len(scenarios))
    )
    second = _run_window(sset, scenarios, controller, window.cost_window(reach_distance, starts))
    out["cost_window"] = second["cost_reach"]
    return out


def _run_window(sset: ScenarioSet, scenarios: list, controller, window: CostWindow) -> dict:
    """One costs-only run of the block under ``window`` (its cost is ``cost_reach``)."""
    S = len(scenarios)
    if controller.batch % S:
        raise LinterpError(
            f"controller batch {controller.batch} is not a multiple of S={S}", param="controller"
        )
    from .. import native

    native.notice_fallback()
    if native.available():
        from ..native import loop

        plant = set_plant(sset, scenarios[0].parameters)
        out = loop.scenario_costs(controller, scenarios, plant, sset.n_steps, sset.Ts,
                                  reach_distance=window.reach_distance or 0.0,
                                  divergence_distance=sset.divergence_distance,
                                  window=window)  # fmt: skip
        if out is not None:
            return scenario_columns(*out)
    return run_block_numpy(sset, scenarios, controller, window)


def run_block_numpy(sset: ScenarioSet, scenarios: list, controller, window):
    """:func:`run_block` on the numpy engine (the tiled batch of :func:`scenario_batch`);
    ``window`` a CostWindow, or a reach distance (m) for the window from reach."""
    S = len(scenarios)
    if not isinstance(window, CostWindow):
        window = CostWindow(0.0, window)
    ref, pose0, speeds0, plant = scenario_batch(sset, scenarios, controller.batch // S)
    pl = set_plant(sset, scenarios[0].parameters)
    res = simulate(
        controller, plant, ref, pose0, sset.n_steps, speeds0=speeds0, record=False,
        window=window, divergence_distance=sset.divergence_distance,
        saturation=(pl.u_max, pl.w_max), **scenario_mismatch(scenarios, controller.batch // S),
    )  # fmt: skip
    return scenario_columns(res.values, res.diverged_at, res.window_start)


# ----------------------------------------------------------------------------- evaluation


def build_candidates(controller: str, p: int, draws: np.ndarray, cfg, v_law: str, options: dict):
    """The batched controller of these draws (the family's build), with anti-windup options."""
    fam = family(controller)
    build_options = {"v_law": v_law, "theta_ref0": cfg.get("controller.theta_ref0")}
    ctrl = fam.build(np.asarray(draws, dtype=float), p, cfg.get("simulation.Ts"), build_options)
    if options:
        _check_options(controller, options)
        ctrl = dataclasses.replace(ctrl, **options)
    return ctrl


def _check_options(controller, options: dict | None) -> None:
    """Anti-windup options are the LI controller's: refused for another, before any work
    (:func:`build_candidates` says the same on a worker)."""
    if options and family(controller).name != "li":
        raise LinterpError(
            f"anti-windup options apply to the li controller only; got {controller!r}",
            param="antiwindup",
        )


def _block_task(sset, scenarios, controller, p, draws, config_dict, v_law, options, reach,
                window=None, start_n=None, mujoco=None):  # fmt: skip
    """One chunk of candidates on every scenario (module level: any joblib backend);
    ``mujoco``: the MuJoCo plant's options, to run on it instead of the Pioneer."""
    cfg = config_from_dict(config_dict)
    S = len(scenarios)
    ctrl = build_candidates(controller, p, np.repeat(draws, S, axis=0), cfg, v_law, options)
    if mujoco is not None:
        from .mujoco_eval import run_block_mujoco

        out = run_block_mujoco(sset, scenarios, ctrl, reach, mujoco)
    else:
        out = run_block(sset, scenarios, ctrl, reach, window, start_n)
    out.update({k: np.asarray(v, dtype=float).copy() for k, v in ctrl.params().items()})
    return out


@dataclass
class RobustResult:
    """Cost matrix (candidates × scenarios, long format) and how it was made."""

    controller: str
    p: int
    set_name: str
    n: int
    n_scenarios: int
    seed: int
    stream: int
    draw_columns: list
    draws: np.ndarray  # (n, d)
    columns: dict  # long format, n·S rows, member c·S + s
    gain_columns: list
    reach_distance: float
    wall_time: float = 0.0
    meta: dict = dataclasses.field(default_factory=dict)
    labels: np.ndarray | None = None  # (S,) each scenario's family (linterp.tuning.strata)

    def matrix(self, name: str) -> np.ndarray:
        """A per-scenario column as an (n, S) matrix."""
        return np.asarray(self.columns[name]).reshape(self.n, self.n_scenarios)

    def long_frame(self):
        import pandas as pd

        return pd.DataFrame(self.columns)

    def feasible(self, cost: str = "reach", max_saturated_share: float | None = None,
                 max_reversing_share: float | None = None):  # fmt: skip
        """Per candidate: a finite cost on every scenario and, with the bounds, a mean
        saturated share of at most ``max_saturated_share`` and a reversing share
        (V < 0) of at most ``max_reversing_share`` in every scenario."""
        ok = np.isfinite(self.matrix(cost_column(cost))).all(axis=1)
        return ok & self.constraints_met(max_saturated_share, max_reversing_share)

    def constraints_met(self, max_saturated_share=None, max_reversing_share=None) -> np.ndarray:
        """Per candidate: the bounds on the saturated and reversing shares hold."""
        ok = np.ones(self.n, dtype=bool)
        if max_saturated_share is not None:
            ok &= self.matrix("saturated_share").mean(axis=1) <= max_saturated_share
        if max_reversing_share is not None and "reversing_share" in self.columns:
            ok &= self.matrix("reversing_share").max(axis=1) <= max_reversing_share
        return ok

    def aggregates(self, cost: str = "reach", max_saturated_share: float | None = None,
                   max_reversing_share: float | None = None):  # fmt: skip
        """Per-candidate table: gains, feasibility, mean/median/q95/cvar0.9/max, saturation,
        reversing, time to reach, peak error after reach and jerk."""
        import pandas as pd

        C = self.matrix(cost_column(cost))
        share = self.matrix("saturated_share")
        feasible = self.feasible(cost, max_saturated_share, max_reversing_share)
        df = pd.DataFrame({"sim": np.arange(self.n)})
        for j, c in enumerate(self.draw_columns):
            df[c] = self.draws[:, j]
        for g in self.gain_columns:
            df[g] = self.matrix(g)[:, 0]
        df["n_diverged"] = (self.matrix("diverged_at") >= 0).sum(axis=1)
        df["n_unreached"] = (self.matrix("reached_at") < 0).sum(axis=1)
        df["feasible"] = feasible
        for obj in ("mean", "quantile:0.5", "quantile:0.95", "cvar:0.9", "max"):
            df[obj] = robust_objective(C, parse_objective(obj), feasible)
        df["saturated_share_mean"] = share.mean(axis=1)
        df["saturated_share_max"] = share.max(axis=1)
        if "reversing_share" in self.columns:
            _beside_the_cost(df, self)
        return df


def _beside_the_cost(df, res: RobustResult) -> None:
    """The metrics beside the cost, per candidate: reversing share (mean, max), median
    time to reach (s; inf if more than half never reach), median peak error after
    reach (m), mean jerk of the commands."""
    rev = res.matrix("reversing_share")
    df["reversing_share_mean"] = rev.mean(axis=1)
    df["reversing_share_max"] = rev.max(axis=1)
    reached = res.matrix("reached_at").astype(float)
    t_reach = np.where(reached >= 0, reached * res.meta.get("Ts", 0.1), np.inf)
    df["time_to_reach_median"] = np.quantile(t_reach, 0.5, axis=1, method="higher")
    df["peak_error_median"] = np.quantile(res.matrix("peak_error"), 0.5, axis=1, method="higher")
    df["jerk_mean"] = res.matrix("jerk").mean(axis=1)


def _run_blocks(tasks: list[tuple], jobs: int, backend: str, progress=None,
                scheduler: str | None = None) -> list[dict]:  # fmt: skip
    """The blocks' results in order, through :func:`~linterp.tuning.backends.map_chunks`
    (here, or on its workers: a failing block is a one-line :class:`~linterp.tuning.
    backends.ChunkFailed` naming its candidates); ``progress(k)`` hears the candidates of
    the finished leading blocks, in order, whatever order the workers finish them in."""
    if (jobs == 1 or len(tasks) == 1) and backend != "dask":
        backend = "sequential"  # no pool to start for one worker
    chunks, first = [], 0
    for i, task in enumerate(tasks):
        count = len(task[4])  # the block's candidates
        chunks.append((i, f"sims {first}..{first + count - 1}", task))
        first += count
    parts: dict[int, dict] = {}
    ready = done = 0
    for i, part in map_chunks(_block_task, chunks, backend=backend, jobs=jobs,
                              scheduler=scheduler):  # fmt: skip
        parts[i] = part
        while ready in parts:  # every block up to ``ready`` has finished
            done += len(tasks[ready][4])
            ready += 1
            if progress is not None:
                progress(done)
    return [parts[i] for i in range(len(tasks))]


def default_block(n: int, n_scenarios: int, jobs: int) -> int:
    """Candidates per block: at most 2048 simulations, and at least 4 blocks per worker,
    so a progress bar moves early (a 200-candidate run was 4 blocks, 0/200 for 15 of its
    20 s); the results do not depend on the chunking."""
    return max(1, min(2048 // n_scenarios, -(-n // (4 * max(int(jobs), 1)))))


def evaluate(
    sset: ScenarioSet,
    controller: str,
    p: int,
    draws: np.ndarray,
    cfg,
    *,
    n_scenarios: int,
    seed: int,
    stream: int = TUNING_STREAM,
    reach_distance: float = 0.05,
    chunk_size: int | None = None,
    jobs: int = 1,
    backend: str = "loky",
    v_law: str | None = None,
    options: dict | None = None,
    draw_columns: list | None = None,
    progress=None,
    scheduler: str | None = None,
    window=None,  # a NamedWindow, for the cost_window column
    start_n=None,  # the common window's start per scenario
    mujoco: dict | None = None,
) -> RobustResult:
    """Every row of ``draws`` on scenarios 0..n_scenarios−1 of ``stream``, ``chunk_size``
    candidates per task; identical for any chunking, jobs and backend (``dask``: with the
    ``scheduler`` tcp://HOST:PORT); ``progress(k)`` hears the candidates done so far;
    ``mujoco``: the MuJoCo plant's options, to run on it (:mod:`.mujoco_eval`)."""
    import time

    _check_evaluation(sset, cfg, controller, options, jobs, backend, chunk_size,
                      reach_distance, scheduler)  # fmt: skip
    draws = np.atleast_2d(np.asarray(draws, dtype=float))
    n = draws.shape[0]
    check_scenario_memory(sset, n, n_scenarios)
    t0 = time.perf_counter()
    scenarios = sset.draw(seed, n_scenarios, stream=stream)
    v_law = v_law or cfg.get("controller.v_law")
    chunk = chunk_size or default_block(n, n_scenarios, jobs)
    tasks = [(sset, scenarios, controller, p, draws[a : a + chunk], cfg.data, v_law, options or {},
              reach_distance, window, start_n, mujoco) for a in range(0, n, chunk)]  # fmt: skip
    parts = _run_blocks(tasks, int(jobs), backend, progress, scheduler)
    cols = {k: np.concatenate([q[k] for q in parts]) for k in parts[0]}
    gains = [k for k in parts[0] if k not in METRIC_COLUMNS]
    long = {
        "sim": np.repeat(np.arange(n), n_scenarios),
        "scenario": np.tile(np.arange(n_scenarios), n),
    }
    long.update({g: cols[g] for g in gains})
    long.update({k: cols[k] for k in METRIC_COLUMNS})
    long["status"] = np.where(cols["diverged_at"] >= 0, "diverged", "ok")
    return RobustResult(
        family(controller).name, p, sset.name, n, n_scenarios, seed, stream,
        list(draw_columns or [f"d{j}" for j in range(draws.shape[1])]), draws, long, gains,
        reach_distance, time.perf_counter() - t0, meta={"Ts": sset.Ts, "window": _label(window)},
        labels=family_labels(scenarios),
    )  # fmt: skip


def _check_evaluation(sset, cfg, controller, options, jobs, backend, chunk_size, reach_distance,
                      scheduler) -> None:  # fmt: skip
    """:func:`evaluate`'s inputs: the config's Ts is the set's, the run and options valid."""
    if abs(cfg.get("simulation.Ts") - sset.Ts) > 1e-12:
        raise LinterpError(
            f"config Ts={cfg.get('simulation.Ts')} differs from the scenario set's Ts={sset.Ts}",
            param="cfg",
        )
    check_run(jobs, backend, chunk_size, reach_distance, scheduler)
    _check_options(controller, options)


def _label(window) -> str:
    return "reach" if window is None else window.label


# A drawn scenario holds its reference (the arrays of n_steps + 1 samples) and a few small
# objects: measured 42 KB for 600 steps (nominal set), about 70 bytes per sample.
_SCENARIO_BYTES_PER_SAMPLE = 72
_SCENARIO_BYTES = 1024


def check_scenario_memory(sset: ScenarioSet, n: int, n_scenarios: int, available=None) -> int:
    """Refuse, before any work or file, an evaluation whose drawn scenarios and table of
    n × n_scenarios rows cannot fit in memory; returns the estimate in bytes."""
    from .plan import _TABLE_COPIES, available_memory, check_count

    check_count("n_scenarios", n_scenarios)
    scen = n_scenarios * (_SCENARIO_BYTES_PER_SAMPLE * (sset.n_steps + 1) + _SCENARIO_BYTES)
    table = n * n_scenarios * (len(METRIC_COLUMNS) + 8) * 8 * _TABLE_COPIES
    need = scen + table
    have = available_memory() if available is None else available
    if have is not None and need > have:
        raise LinterpError(
            f"n_scenarios = {n_scenarios} needs about {need / 1e9:.3g} GB of memory for its "
            f"scenarios and results ({n} × {n_scenarios} rows); {have / 1e9:.3g} GB are "
            "available. Lower `n_scenarios`",
            param="n_scenarios",
        )
    return need


def check_run(jobs, backend, chunk_size, reach_distance, scheduler: str | None = None) -> None:
    """How a robust evaluation is split, and its reach distance: checked before any work
    (``dask`` only with a ``scheduler``, checked as :func:`~linterp.tuning.backends.
    check_backend` checks it)."""
    if not (np.isfinite(reach_distance) and reach_distance > 0):
        raise LinterpError(
            f"reach_distance must be > 0 m; got {reach_distance!r}", param="reach_distance"
        )
    if isinstance(jobs, bool) or not isinstance(jobs, int | np.integer) or jobs < 1:
        raise LinterpError(f"jobs must be an integer >= 1; got {jobs!r}", param="jobs")
    if backend not in ("loky", "threads", "sequential") and not (backend == "dask" and scheduler):
        raise LinterpError(
            "backend must be loky, threads, sequential, or dask with a scheduler "
            f"tcp://HOST:PORT for robust tuning; got {backend!r}"
            + (" without a scheduler" if backend == "dask" else ""),
            param="backend",
        )
    check_backend(backend, int(jobs), scheduler)
    if chunk_size is not None and (isinstance(chunk_size, bool) or chunk_size < 1):
        raise LinterpError(
            f"chunk_size must be an integer >= 1; got {chunk_size!r}", param="chunk_size"
        )


METRIC_COLUMNS = (
    "cost_reach",
    "cost_whole",
    "iae",
    "effort",
    "reached_at",
    "diverged_at",
    "saturated_share",
    "reversing_share",
    "peak_error",
    "jerk",
    "cost_window",
)
