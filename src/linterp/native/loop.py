"""The compiled closed loop from Python: the numpy engine's contract, packed for C.

:func:`simulate` has the arguments and the result of :func:`linterp.core.engine.simulate`
(the same checks, the same messages, the same :class:`~linterp.core.engine.SimulationResult`)
plus ``threads``; :func:`run_costs` is the costs-only run of a Monte Carlo chunk and
:func:`scenario_costs` that of robust tuning and validation (candidates × scenarios, each
scenario with its own reference, plant parameters and disturbance, every metric
accumulated online). Each returns ``None`` for what the C code does not cover
(:func:`unsupported` says why), so a caller writes ``loop.run_costs(...) or <numpy path>``.

Covered: the linear-interpolation controller (every V law, any p up to the compiled
``PMAX``, every anti-windup mode, ``saturate_output``, ``hold``), VFO and Kanayama; the
kinematic plant (also with the additive E_n of eq. 18), the Pioneer (also with parameters
per member) and MobileSim, each optionally under the actuator disturbance of Sec. 5.2;
shared or per-member references; the cost window, the metrics, the divergence test and
the freezing of diverged runs; costs-only and full-trace modes.

The C code follows the numpy reference operation by operation but calls the C library's
atan2, sin and cos, where numpy may use its own vectorised routines: results agree to
round-off, not bit for bit (tests/native states the tolerances). Members never interact,
so results do not depend on ``threads``, the batch around a member, or the chunking.
"""

from __future__ import annotations

import numpy as np

from ..core.baselines import VFO, Kanayama
from ..core.controllers import LinearInterpolation
from ..core.cost import CostWindow, finish
from ..core.engine import SimulationResult, _check_inputs
from ..errors import LinterpError
from ..plants import ActuatorDisturbance, Kinematic, MobileSim, Pioneer, UncertainKinematic
from ..plants.mismatch import AdditiveUncertainty
from . import extension
from .trackers import PATH_FOLLOWERS, TRACKER_CODES, tracker_gains

__all__ = [
    "BLOCK",
    "CompiledController",
    "closed_loop",
    "memory_from_state",
    "pioneer_rows",
    "run_costs",
    "scenario_costs",
    "simulate",
    "step",
    "unsupported",
    "with_compiled_step",
]

BLOCK = 64  # members per progress piece and thread: the granularity callers cut work into
_LAW = {"paper": 0, "arc": 1, "lsq": 2}
_AW = {"none": 0, "conditional": 1, "clamp": 2, "backcalc": 3}
_CTRL = {LinearInterpolation: 0, VFO: 1, Kanayama: 2}
_CTRL.update(TRACKER_CODES)
# the C module's metric rows (linterp_loop.h)
_M = {
    "cost": 0, "iae": 1, "ise": 2, "effort": 3, "cost_whole": 4, "iae_whole": 5,
    "effort_whole": 6, "saturated": 7, "reversing": 8, "controls": 9, "peak": 10, "jerk": 11,
}  # fmt: skip
_REF_FIELDS = ("x", "y", "dx", "dy", "ddx", "ddy")


def unsupported(controller, plant, reference=None) -> str | None:
    """Why the compiled loop cannot run this controller, plant and reference (None: it can)."""
    mod = extension()
    if mod is None:
        from . import why_unavailable

        return why_unavailable()
    if type(controller) not in _CTRL:
        return f"controller {type(controller).__name__} is not covered by the compiled loop"
    if type(controller) is LinearInterpolation and controller.p > mod.PMAX:
        return f"p = {controller.p} is above the compiled loop's {mod.PMAX} integrators"
    inner, extra = _peel(plant)
    if type(inner) not in (Kinematic, UncertainKinematic, Pioneer, MobileSim):
        return f"plant {type(inner).__name__} is not covered by the compiled loop"
    if type(plant) is ActuatorDisturbance and np.shape(plant.deltas)[-1] not in (
        1,
        controller.batch,
    ):
        # the numpy engine's own message names the mismatch
        return "disturbance deltas whose batch differs from the controller's"
    if extra is not None and np.ndim(extra.E) == 3 and np.shape(extra.E)[-1] != controller.batch:
        return "an additive E whose batch differs from the controller's"
    return None


def _peel(plant):
    """(the plant inside the wrappers, the AdditiveUncertainty or None): the compiled
    loop applies the disturbance before the plant and E after it, in either nesting."""
    extra = None
    if type(plant) is AdditiveUncertainty:
        extra, plant = plant, plant.plant
    inner = plant.plant if type(plant) is ActuatorDisturbance else plant
    if type(inner) is AdditiveUncertainty and extra is None:
        extra, inner = inner, inner.plant
    return inner, extra


def _controller_memory(ctrl, pose: np.ndarray, reference) -> np.ndarray:
    """The controller's memory at n = 0 (its own ``initial_state``), one value per member."""
    st = ctrl.initial_state(pose, reference)
    return np.ascontiguousarray(np.broadcast_to(st[0], (ctrl.batch,)), dtype=float)


def _controller_pack(ctrl) -> tuple[np.ndarray, list, list]:
    """(gains (B, ng), the LI ints [p, law, aw, saturate_output], the LI floats)."""
    if type(ctrl) is LinearInterpolation:
        G = np.column_stack([ctrl.k, ctrl.K])
        lim = ctrl.limits or (0.0, 0.0)
        acc = ctrl.accel_limits or (0.0, 0.0)
        ints = [ctrl.p, _LAW[ctrl.v_law], _AW[ctrl.antiwindup], int(bool(ctrl.saturate_output))]
        flts = [ctrl.hold or 0.0, lim[0], lim[1], ctrl.clamp or 0.0, ctrl.gate or 0.0]
        flts += [ctrl.k_aw or 0.0, acc[0], acc[1]]
    elif type(ctrl) is VFO:
        G, ints, flts = np.column_stack([ctrl.k_p, ctrl.k_a]), [0, 0, 0, 0], [0.0] * 8
    elif type(ctrl) in TRACKER_CODES:
        G, ints, flts = tracker_gains(ctrl), [0, 0, 0, 0], [0.0] * 8
    else:
        G = np.column_stack([ctrl.K_x, ctrl.K_y, ctrl.K_theta])
        ints, flts = [0, 0, 0, 0], [0.0] * 8
    return np.ascontiguousarray(G, dtype=float), ints, flts


def pioneer_rows(plant: Pioneer, Ts: float) -> np.ndarray:
    """The Pioneer's constants per parameter row, (rows, 17), in Pioneer.step's arithmetic."""
    t1, t2, t3, t4, t5, t6 = (np.atleast_1d(np.asarray(t, dtype=float)) for t in plant.theta)
    h = Ts / plant.substeps
    cols = [t1, t2, t3 / t1, t4 / t1, -(t5 / t2), t6 / t2]
    rest = [plant.a, plant.u_max, plant.w_max, plant.du_max, plant.dw_max]
    rest += [float(bool(plant.saturate)), float(bool(plant.saturate_accel)), plant.substeps]
    rest += [h, 0.5 * h, h / 6.0]
    rows = np.broadcast_arrays(*cols, *(np.full(t1.shape, v, dtype=float) for v in rest))
    return np.ascontiguousarray(np.stack(rows, axis=1))


def _plant_pack(plant, N: int, Ts: float):
    """(code, rows, E or None, disturbance rows (D, N, 2) or None, saturation limits)."""
    dist = None
    if type(plant) is AdditiveUncertainty:
        plant = plant.plant
    if type(plant) is ActuatorDisturbance and type(plant.plant) is AdditiveUncertainty:
        plant = ActuatorDisturbance(plant.plant.plant, plant.deltas)
    if type(plant) is ActuatorDisturbance:
        d = np.asarray(plant.deltas, dtype=float)
        if d.ndim != 3 or d.shape[0] < N or d.shape[1] != 2:
            raise LinterpError(
                f"disturbance deltas must have shape (>= {N}, 2, batch); got {d.shape}"
            )
        dist = np.ascontiguousarray(d[:N].transpose(2, 0, 1))
        plant = plant.plant
    kind = type(plant)
    if kind is Pioneer:
        return 1, pioneer_rows(plant, Ts), None, dist, (plant.u_max, plant.w_max)
    if kind is MobileSim:
        pp = [plant.v_max, plant.w_max, plant.accel, plant.decel, plant.rot_accel]
        pp += [plant.rot_decel, plant.substeps]
        return 2, np.array([pp], dtype=float), None, dist, (plant.v_max, plant.w_max)
    E = None
    if kind is UncertainKinematic:
        E = np.ascontiguousarray(np.stack([plant.uncertainty(n) for n in range(N)]))
    return 0, np.zeros((1, 1)), E, dist, (np.inf, np.inf)


def _rows_index(rows: int, B: int, what: str) -> np.ndarray:
    """Member -> row: one shared row, or one row per member."""
    if rows == 1:
        return np.zeros(B, dtype=np.int64)
    if rows == B:
        return np.arange(B, dtype=np.int64)
    raise LinterpError(f"{what} has {rows} rows; the batch has {B} members")


def _references(reference, N: int) -> tuple[np.ndarray, np.ndarray]:
    """(rows (R, 6, N + 1), step scale (R,)) of a shared or per-member reference."""
    arrs = [np.asarray(getattr(reference, f), dtype=float)[: N + 1] for f in _REF_FIELDS]
    stack = np.stack(arrs)  # (6, N + 1) or (6, N + 1, B)
    if stack.ndim == 2:
        stack = stack[:, :, None]
    scale = np.atleast_1d(np.asarray(reference.step_scale, dtype=float))
    return np.ascontiguousarray(stack.transpose(2, 0, 1)), np.ascontiguousarray(scale)


class _Batch:
    """Everything one call of the C loop reads, as contiguous arrays."""

    def __init__(self, ctrl, state0, refs, ref_idx, ref_scale, plant_pack, pp_idx, N, Ts,
                 dist_idx=None):  # fmt: skip
        self.ctrl, self.N, self.Ts = ctrl, N, Ts
        self.state0 = np.ascontiguousarray(np.asarray(state0, dtype=float).T)  # (B, ns)
        self.refs, self.ref_idx, self.ref_scale = refs, ref_idx, ref_scale
        self.code, self.pp, self.E, self.dist, self.sat = plant_pack
        self.pp_idx = pp_idx
        self.dist_idx = np.zeros(0, dtype=np.int64)
        if self.dist is not None:
            self.dist_idx = dist_idx
            if dist_idx is None:
                self.dist_idx = _rows_index(self.dist.shape[0], ctrl.batch, "the disturbance")


def _call(batch: _Batch, cs0, window: CostWindow, divergence_distance, record, threads,
          ext: dict | None = None):  # fmt: skip
    """Run the C loop; (metrics (B, NMET), diverged_at, window_start, states, V, W).
    ``ext`` (:func:`_ext`): the persistent mismatch, run by ``run_ext``."""
    mod = extension()
    ctrl, N, Ts = batch.ctrl, batch.N, batch.Ts
    B, ns = ctrl.batch, batch.state0.shape[1]
    G, li_ints, li_flts = _controller_pack(ctrl)
    dist = batch.dist if batch.dist is not None else np.zeros((0, N, 2))
    E = batch.E if batch.E is not None else np.zeros((0, 3))
    ints = [N, B, ns, _CTRL[type(ctrl)], G.shape[1], batch.refs.shape[0], batch.code]
    ints += [batch.pp.shape[1], batch.pp.shape[0], dist.shape[0], int(batch.E is not None)]
    ints += [int(bool(record)), _threads(threads), *li_ints]
    reach2 = -1.0 if window.reach_distance is None else window.reach_distance**2
    flts = [Ts, window.start_time, reach2, divergence_distance**2, *batch.sat, *li_flts]
    met = np.zeros((B, mod.NMET))
    div, wstart = np.zeros(B, dtype=np.int64), np.zeros(B, dtype=np.int64)
    states = np.zeros((N + 1, ns, B) if record else 0)
    V = np.zeros((N, B) if record else 0)
    W = np.zeros((N, B) if record else 0)
    args = (np.array(ints, dtype=np.int64), np.array(flts, dtype=float), G, cs0,
            batch.state0, batch.refs, batch.ref_idx, batch.ref_scale, batch.pp, batch.pp_idx,
            np.ascontiguousarray(E), np.ascontiguousarray(dist), batch.dist_idx, met, div,
            wstart, states, V, W)  # fmt: skip
    x = _ext(ext, window, B)
    if x is None:
        mod.run(*args)
    else:
        mod.run_ext(*args, *x)
    return met, div, wstart, states, V, W


def _ext(ext: dict | None, window: CostWindow, B: int):
    """The extra buffers of ``run_ext``, or None when the paper's loop is run: ``ext``
    may hold E_rows (RE, N, 3) + E_idx, noise (RN, N + 1, 3) + noise_idx, delay (B,)."""
    ext = dict(ext or {})
    start_n = window.start_n
    if not any(ext.get(k) is not None for k in ("E_rows", "noise", "delay")):
        if window.end_time is None and start_n is None:
            return None

    def arr(key, dtype=float):
        v = ext.get(key)
        return np.zeros(0, dtype=dtype) if v is None else np.ascontiguousarray(v, dtype=dtype)

    E, noise = arr("E_rows"), arr("noise")
    delay = ext.get("delay")
    if delay is not None:
        delay = np.ascontiguousarray(np.broadcast_to(np.asarray(delay), (B,)), dtype=np.int64)
        if delay.min() < 0 or delay.max() > extension().DMAX:
            raise LinterpError(
                f"delay must be in [0, {extension().DMAX}] samples; got {delay.max()}",
                param="delay",
            )
    starts = None if start_n is None else np.ascontiguousarray(start_n, dtype=np.int64)
    xi = [int(E.size > 0), E.shape[0] if E.size else 0, int(noise.size > 0)]
    xi += [noise.shape[0] if noise.size else 0, int(delay is not None), int(starts is not None)]
    end = -1.0 if window.end_time is None else float(window.end_time)
    return (np.array(xi, dtype=np.int64), np.array([end], dtype=float), E,
            arr("E_idx", np.int64), noise, arr("noise_idx", np.int64),
            delay if delay is not None else np.zeros(0, dtype=np.int64),
            starts if starts is not None else np.zeros(0, dtype=np.int64))  # fmt: skip


def _threads(threads) -> int:
    if threads is None:
        return 1
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise LinterpError(f"threads must be an integer >= 1; got {threads!r}", param="threads")
    return int(threads)


def _metrics(met: np.ndarray, div: np.ndarray, wstart: np.ndarray) -> dict:
    """The engine's metrics from the C sums, by the engine's own :func:`~linterp.core.cost.finish`."""
    sums = {m: met[:, q] for m, q in _M.items()}
    return finish(sums, div >= 0, wstart)


def simulate(
    controller,
    plant,
    reference,
    pose0,
    n_steps: int | None = None,
    *,
    speeds0=None,
    record: bool = True,
    window: CostWindow | None = None,
    divergence_distance: float = 10.0,
    threads: int | None = None,
    saturation=None,
    measurement_noise=None,
    delay=None,
) -> SimulationResult | None:
    """:func:`linterp.core.engine.simulate` in C, or None if not covered.

    ``threads``: threads for this call (default 1); the result is the same for every value.
    ``saturation``, ``measurement_noise``, ``delay``: as for the numpy engine.
    """
    Ts, N, pose0 = _check_inputs(controller, reference, pose0, n_steps, divergence_distance)
    if unsupported(controller, plant, reference) is not None:
        return None
    window = window or CostWindow()
    B = controller.batch
    state0 = plant.initial_state(pose0, speeds0)
    refs, scale = _references(reference, N)
    pack = _plant_pack(plant, N, Ts)[:4] + (saturation or (np.inf, np.inf),)
    batch = _Batch(controller, state0, refs, _rows_index(refs.shape[0], B, "the reference"),
                   scale, pack, _rows_index(pack[1].shape[0], B, "the plant"), N, Ts)  # fmt: skip
    ext = _mismatch_ext(plant, measurement_noise, delay, N, B)
    pose_seen = np.asarray(state0, dtype=float)[:3]
    if measurement_noise is not None:
        w0 = np.asarray(measurement_noise, dtype=float)[0]
        pose_seen = pose_seen + (w0 if w0.ndim == 2 else w0[:, None])
    cs0 = _controller_memory(controller, pose_seen, reference)
    met, div, wstart, states, V, W = _call(batch, cs0, window, divergence_distance, record,
                                           threads, ext)  # fmt: skip
    return SimulationResult(
        Ts=Ts,
        n_steps=N,
        x_ref=reference.x[: N + 1].copy(),
        y_ref=reference.y[: N + 1].copy(),
        states=states if record else None,
        V=V if record else None,
        W=W if record else None,
        diverged_at=div,
        window_start=wstart,
        values=_metrics(met, div, wstart),
    )


def _mismatch_ext(plant, noise, delay, N: int, B: int) -> dict:
    """The ``run_ext`` arrays of a wrapped plant's E, a measurement noise and a delay."""
    ext: dict = {}
    extra = _peel(plant)[1]
    if extra is not None:
        E = np.asarray(extra.E, dtype=float)[:N]
        rows = E[None] if E.ndim == 2 else E.transpose(2, 0, 1)
        ext["E_rows"] = np.ascontiguousarray(rows)
        ext["E_idx"] = _rows_index(rows.shape[0], B, "the additive E")
    if noise is not None:
        w = np.asarray(noise, dtype=float)[: N + 1]
        rows = w[None] if w.ndim == 2 else w.transpose(2, 0, 1)
        ext["noise"] = np.ascontiguousarray(rows)
        ext["noise_idx"] = _rows_index(rows.shape[0], B, "the measurement noise")
    if delay is not None and np.any(np.asarray(delay)):
        ext["delay"] = delay
    return ext


def run_costs(scenario, controller, threads: int | None = None) -> dict[str, np.ndarray] | None:
    """Costs-only run of a :class:`linterp.scenario.Scenario`: the metrics, ``diverged_at``
    and ``window_start`` (arrays of shape (batch,)); None if not covered."""
    res = simulate(
        controller,
        scenario.run_plant(),
        scenario.reference,
        scenario.pose0,
        scenario.n_steps,
        speeds0=scenario.speeds0,
        record=False,
        window=scenario.window,
        divergence_distance=scenario.divergence_distance,
        threads=threads,
    )
    if res is None:
        return None
    out = res.metrics()
    out["diverged_at"] = res.diverged_at
    out["window_start"] = res.window_start
    return out


def scenario_costs(controller, scenarios, plant: Pioneer, N: int, Ts: float, *,
                   reach_distance: float, divergence_distance: float,
                   threads: int | None = None, window: CostWindow | None = None,
                   ) -> dict | None:  # fmt: skip
    """Robust tuning's per-member metrics, costs-only: member b = c·S + s runs scenario s.

    ``scenarios`` are drawn scenarios (reference, pose0, speeds0, theta, deltas,
    disturbance_bound); ``plant`` carries the settings they share (saturations, substeps).
    Each scenario's arrays are passed once, not once per candidate. The cost window opens
    where the error first falls to ``reach_distance``. Returns (metrics as
    :meth:`SimulationResult.values <linterp.core.engine.SimulationResult>` holds them,
    diverged_at, window_start), or None if not covered. ``window``, if given, replaces
    that window (a late or common one); each scenario's persistent mismatch (held gain,
    E rows, measurement noise, delay: :mod:`linterp.scenario.mismatch`) is run too.
    """
    S = len(scenarios)
    if unsupported(controller, plant) is not None or controller.batch % S:
        return None
    B = controller.batch
    idx = np.ascontiguousarray(np.arange(B, dtype=np.int64) % S)
    refs = np.ascontiguousarray(
        np.stack([[getattr(sc.reference, f)[: N + 1] for f in _REF_FIELDS] for sc in scenarios])
    )
    scale = np.array([sc.reference.step_scale for sc in scenarios], dtype=float)
    theta = np.stack([sc.theta for sc in scenarios], axis=1)
    rows = pioneer_rows(_with_theta(plant, theta), Ts)
    dist = None
    if any(sc.actuated for sc in scenarios):
        dist = np.ascontiguousarray(np.stack([sc.deltas[:N] for sc in scenarios]))
    pack = (1, rows, None, dist, (plant.u_max, plant.w_max))
    pose0 = np.stack([sc.pose0 for sc in scenarios], axis=1)[:, idx]
    speeds0 = np.stack([sc.speeds0 for sc in scenarios], axis=1)[:, idx]
    state0 = plant.initial_state(pose0, speeds0)
    batch = _Batch(controller, state0, refs, idx, scale, pack, idx, N, Ts, dist_idx=idx)
    ext = _scenario_ext(scenarios, idx, N)
    seen = np.asarray(state0, dtype=float)[:3]
    if "noise" in ext:
        seen = seen + ext["noise"][idx, 0, :].T
    cs0 = _scenario_memory(controller, seen, scenarios, idx)
    window = window or CostWindow(0.0, reach_distance)
    met, div, wstart, *_ = _call(batch, cs0, window, divergence_distance, False, threads, ext)
    return _metrics(met, div, wstart), div, wstart


def _scenario_ext(scenarios, idx: np.ndarray, N: int) -> dict:
    """The ``run_ext`` arrays of the scenarios' E rows, noise and delays (member -> idx)."""
    ext: dict = {}
    if any(sc.E is not None for sc in scenarios):
        zero = np.zeros((N, 3))
        ext["E_rows"] = np.stack([zero if sc.E is None else sc.E[:N] for sc in scenarios])
        ext["E_idx"] = idx
    if any(sc.noise is not None for sc in scenarios):
        zero = np.zeros((N + 1, 3))
        ext["noise"] = np.stack(
            [zero if sc.noise is None else sc.noise[: N + 1] for sc in scenarios]
        )
        ext["noise_idx"] = idx
    if any(sc.delay for sc in scenarios):
        ext["delay"] = np.array([sc.delay for sc in scenarios], dtype=np.int64)[idx]
    return ext


def _with_theta(plant: Pioneer, theta: np.ndarray) -> Pioneer:
    import dataclasses

    return dataclasses.replace(plant, theta_rows=theta)


def _scenario_memory(ctrl, state0, scenarios, idx) -> np.ndarray:
    """Each member's initial controller memory, from its own scenario's reference."""
    from ..core.trajectories import Reference

    cols = {f: np.stack([getattr(sc.reference, f)[:2] for sc in scenarios], axis=1)[:, idx]
            for f in _REF_FIELDS}  # fmt: skip
    head = Reference(scenarios[0].reference.Ts, name="head", **cols)
    return _controller_memory(ctrl, np.asarray(state0, dtype=float)[:3], head)


# ----------------------------------------------------------------------------- one sample


def memory_from_state(ctrl, state) -> np.ndarray:
    """A controller's numpy state (LIState, VFOState, ...) as the C memory (B, NMEM)."""
    mod = extension()
    mem = np.zeros((ctrl.batch, mod.NMEM))
    mem[:, 0] = np.broadcast_to(state[0], (ctrl.batch,))
    if type(ctrl) is LinearInterpolation:
        U = np.asarray(state.U, dtype=float)  # (p, 3, B)
        mem[:, 1 : 1 + 3 * ctrl.p] = U.transpose(2, 0, 1).reshape(ctrl.batch, -1)
        feas = getattr(state, "feasible", None)
        if feas is not None:
            off = 1 + 3 * mod.PMAX
            mem[:, off], mem[:, off + 1], mem[:, off + 2] = feas[0], feas[1], 1.0
    return mem


def _sample_refs(reference, n: int, B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rows (R, 6, 2) at n and n + 1, index (B,), step scale (R,)) of a reference."""
    cols = [np.asarray(getattr(reference, f), dtype=float)[n : n + 2] for f in _REF_FIELDS]
    stack = np.stack(cols)  # (6, 2) or (6, 2, B)
    if stack.ndim == 2:
        stack = stack[:, :, None]
    rows = np.ascontiguousarray(stack.transpose(2, 0, 1))
    scale = np.ascontiguousarray(np.atleast_1d(np.asarray(reference.step_scale, dtype=float)))
    return rows, _rows_index(rows.shape[0], B, "the reference"), scale


def step(ctrl, mem, state, reference, n: int, plant=None):
    """One sample in C from the given states: (V, W, new memory, next state or None).

    ``mem`` is the C memory (:func:`memory_from_state`), ``state`` (ns, B). With ``plant``,
    the plant is stepped too (its disturbance and E_n at sample n). The closed loop calls
    the same C functions; tests compare this with the numpy step at every kind of state.
    """
    mod = extension()
    B = ctrl.batch
    G, li_ints, li_flts = _controller_pack(ctrl)
    refs, ref_idx, scale = _sample_refs(reference, n, B)
    state = np.asarray(state, dtype=float)
    code, pp, E, dist, sat = 0, np.zeros((1, 1)), None, None, (np.inf, np.inf)
    if plant is not None:
        code, pp, E, dist, sat = _plant_pack(plant, n + 1, ctrl.Ts)
    E_n = np.ascontiguousarray(E[n]) if E is not None else np.zeros(0)
    dist_n = np.ascontiguousarray(dist[:, n]) if dist is not None else np.zeros((0, 2))
    dist_idx = _rows_index(dist_n.shape[0], B, "the disturbance") if dist is not None else None
    ints = [1, B, state.shape[0], _CTRL[type(ctrl)], G.shape[1], refs.shape[0], code]
    ints += [pp.shape[1], pp.shape[0], dist_n.shape[0], int(E is not None)]
    ints += [int(plant is not None), 1, *li_ints]
    flts = [ctrl.Ts, 0.0, -1.0, 1.0, *sat, *li_flts]
    mem = np.ascontiguousarray(mem, dtype=float).copy()
    V, W = np.zeros(B), np.zeros(B)
    nxt = np.zeros((B, state.shape[0]) if plant is not None else 0)
    mod.step(np.array(ints, dtype=np.int64), np.array(flts, dtype=float), G, mem,
             np.ascontiguousarray(state.T), refs, ref_idx, scale,
             np.ascontiguousarray(pp), _rows_index(pp.shape[0], B, "the plant"), E_n,
             dist_n, dist_idx if dist_idx is not None else np.zeros(0, dtype=np.int64),
             V, W, nxt)  # fmt: skip
    return V, W, mem, (nxt.T.copy() if plant is not None else None)


class CompiledController:
    """A linterp controller whose step is the compiled C step of ``controller``.

    It has the controller interface (``initial_state``, ``step``, ``Ts``, ``batch``,
    ``params``), so the numpy engine can close the loop around it with any plant, the
    MuJoCo plant among them: the commands are those of the C code that tuning ran.
    """

    def __init__(self, controller):
        why = unsupported(controller, Kinematic())
        if why is None and type(controller) in PATH_FOLLOWERS:
            why = "a path follower reads the whole reference, not one sample"
        if why is not None:
            raise LinterpError(f"no compiled step for this controller: {why}")
        self.controller = controller
        self.Ts, self.batch = controller.Ts, controller.batch
        self.name = getattr(controller, "name", type(controller).__name__)

    def params(self) -> dict:
        return self.controller.params()

    def initial_state(self, pose, reference) -> np.ndarray:
        return memory_from_state(self.controller, self.controller.initial_state(pose, reference))

    def step(self, state, pose, reference, n: int):
        V, W, mem, _ = step(self.controller, state, np.asarray(pose), reference, n)
        return V, W, mem


def with_compiled_step(controller):
    """The controller as :class:`CompiledController` where the C step covers it, else
    itself: the numpy controller for what C does not cover and for the path followers,
    which read the whole reference (the numpy engine steps any plant with either)."""
    if unsupported(controller, Kinematic()) is None and type(controller) not in PATH_FOLLOWERS:
        return CompiledController(controller)
    return controller


def closed_loop(controller, plant, reference, pose0, n_steps=None, *, on_step=None,
                threads=None, **kw):  # fmt: skip
    """Every workload's closed loop: the compiled one where it covers the run; else the
    numpy engine, with the compiled controller step where only the plant is not covered
    (the MuJoCo plant), and the numpy controller where the controller is not.

    With ``on_step`` (progress after every step) the numpy engine runs, as before.
    Arguments and result: those of :func:`linterp.core.engine.simulate`, plus
    ``threads`` for the compiled loop.
    """
    from ..core.engine import simulate as numpy_simulate
    from . import notice_fallback

    notice_fallback()
    if on_step is None and extension() is not None:
        res = simulate(controller, plant, reference, pose0, n_steps, threads=threads, **kw)
        if res is not None:
            return res
        controller = with_compiled_step(controller)
    return numpy_simulate(controller, plant, reference, pose0, n_steps, on_step=on_step, **kw)
