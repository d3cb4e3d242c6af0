"""One compiled closed-loop kernel: whole simulations in numba, the numpy engine's numbers.

:func:`simulate` has the contract of :func:`linterp.engine.simulate` (same arguments, same
:class:`~linterp.engine.SimulationResult`, same validation messages) plus ``threads``;
:func:`run_costs` is the costs-only entry point of Monte Carlo tuning. Both return
``None`` for a combination the kernel does not cover (:func:`unsupported` says why), so
a caller writes ``kernel.run_costs(...) or <the numpy path>``.

Covered: the linear-interpolation controller (every V law, any p, every anti-windup mode,
``saturate_output``), VFO and Kanayama; the kinematic (also with the additive uncertainty
of eq. 18), Pioneer and MobileSim plants, each optionally wrapped in the actuator
disturbance of Sec. 5.2; the cost window, the four metrics, the divergence test and the
freezing of diverged runs; costs-only and full-trace modes.

The numpy engine stays the reference implementation and the fallback without numba. The
kernel performs the same floating-point operations in the same order and calls numpy's
own arctan2 loop (see :mod:`linterp.plants._kernel_numba`), so its results are bit-identical to
the engine's (tests/test_kernel_*.py); :data:`EXACT` is False only if numpy's arctan2
loop could not be located, in which case libm's atan2 is used and results may differ by
rounding (1 ulp per arctan2).

Threads: the batch is cut into blocks of rows run by ``prange``; each row is computed
alone, with no reduction across rows, so the bytes of the result do not depend on
``threads`` or on the batch around a row. numba is imported on first use only; the
compiled code is cached on disk (numba ``cache=True``) by the first call.
"""

from __future__ import annotations

import ctypes
import os

import numpy as np

from linterp.core.baselines import H_MIN, SPEED_MIN, VFO, Kanayama
from linterp.core.controllers import ANTIWINDUP, V_LAWS, LinearInterpolation
from linterp.core.cost import METRICS, CostWindow
from linterp.core.engine import SimulationResult, _check_inputs
from linterp.errors import LinterpError
from linterp.plants import ActuatorDisturbance, Kinematic, MobileSim, Pioneer, UncertainKinematic

__all__ = ["available", "unsupported", "simulate", "run_costs", "BLOCK", "EXACT"]

BLOCK = 64  # rows per prange block: one numpy arctan2 call covers a block's sample
_LAW = {"paper": 0, "arc": 1, "lsq": 2}
_AW = {"none": 0, "conditional": 1, "clamp": 2}
# every V law is covered; of the anti-windup modes all but back-calculation (numpy only)
assert set(_LAW) == set(V_LAWS) and set(_AW) == set(ANTIWINDUP) - {"backcalc"}

_STATE: dict = {}  # "module": compiled module or None, "atan2": loop address (0 = libm)
EXACT = True  # updated once the kernel is loaded


def _arctan2_loop() -> int:
    """Address of numpy's float64 arctan2 inner loop (the one ``np.arctan2`` runs on
    float64 arrays), read from the public PyUFuncObject layout; 0 if it cannot be found."""
    if int(np.__version__.split(".")[0]) not in (1, 2):
        return 0
    base = id(np.arctan2)
    c_int, c_vp = ctypes.c_int, ctypes.c_void_p
    nargs = c_int.from_address(base + 24).value
    ntypes = c_int.from_address(base + 48).value
    name = ctypes.c_char_p.from_address(base + 56).value
    if name != b"arctan2" or nargs != 3 or not 0 < ntypes < 64:
        return 0
    codes = ctypes.string_at(c_vp.from_address(base + 64).value, ntypes * nargs)
    funcs = c_vp.from_address(base + 32).value
    data = c_vp.from_address(base + 40).value
    want = bytes([np.dtype(float).num] * 3)
    for i in range(ntypes):
        if codes[3 * i : 3 * i + 3] == want:
            if data and c_vp.from_address(data + 8 * i).value:
                return 0  # a loop that needs its data pointer: not the plain C loop
            return c_vp.from_address(funcs + 8 * i).value or 0
    return 0


def _atan2_buffers(fp: int) -> np.ndarray:
    return np.array([fp, 0, 0, 0, 0, 0, 0, 0], dtype=np.intp)


def _load():
    """The compiled module (imported on first use) or None without numba / when disabled."""
    global EXACT
    if "module" not in _STATE:
        mod = None
        if (
            os.environ.get("LINTERP_KERNEL", "1") != "0"
            and os.environ.get("LINTERP_NUMBA", "1") != "0"
        ):
            try:
                from linterp.plants import _kernel_numba as mod
            except ImportError:
                mod = None
        fp = _arctan2_loop() if mod is not None else 0
        if fp:
            # check the loop on awkward inputs before trusting it (zeros, infinities, NaN)
            rng = np.random.default_rng(0)
            y = np.concatenate([rng.normal(0, 3, 61), [0.0, -0.0, np.inf, np.nan]])
            x = np.concatenate([rng.normal(0, 3, 61), [-0.0, -1.0, np.inf, 1.0]])
            out = np.empty_like(y)
            at = _atan2_buffers(fp)
            mod._atan2(fp, y, x, out, y.size, at[1:4], at[4:5], at[5:8])
            if out.tobytes() != np.arctan2(y, x).tobytes():
                fp = 0
        _STATE["module"], _STATE["atan2"] = mod, fp
        EXACT = bool(fp)
    return _STATE["module"]


def available() -> bool:
    """True when the compiled kernel can run (numba installed, not disabled by the
    environment variables LINTERP_KERNEL=0 or LINTERP_NUMBA=0)."""
    return _load() is not None


def _controller_args(ctrl, reference, pose, N: int):
    """(ipar[0:6], fpar[4:10] values, G, initial controller state, kan) of a controller,
    or a string saying why the kernel does not cover it."""
    kind = type(ctrl)
    kan = np.zeros((4, 1))
    lim = (0.0, 0.0)
    if kind is LinearInterpolation:
        lim = ctrl.limits or lim
        G = np.column_stack([ctrl.k, ctrl.K])
        cs0 = ctrl.initial_state(pose, reference).theta_ref
        ipar = [0, _LAW[ctrl.v_law], _AW[ctrl.antiwindup], ctrl.p]
        ipar += [int(bool(ctrl.saturate_output)), int(ctrl.gate is not None)]
        fpar = [ctrl.clamp or 0.0, lim[0], lim[1], ctrl.gate or 0.0]
    elif kind is VFO:
        G = np.column_stack([ctrl.k_p, ctrl.k_a])
        cs0 = ctrl.initial_state(pose, reference).theta_a
        ipar, fpar = [1, 0, 0, 0, 0, 0], [0.0, 0.0, 0.0, 0.0]
    elif kind is Kanayama:
        G = np.column_stack([ctrl.K_x, ctrl.K_y, ctrl.K_theta])
        cs0 = ctrl.initial_state(pose, reference).theta_r
        ipar, fpar = [2, 0, 0, 0, 0, 0], [0.0, 0.0, 0.0, 0.0]
        kan = _kanayama_reference(reference, N)
    else:
        return f"controller {kind.__name__} is not covered by the kernel"
    fpar.append(H_MIN * H_MIN)  # baselines.VFO's threshold, as it computes it
    hold = getattr(ctrl, "hold", None) if kind is LinearInterpolation else None
    # δ of LinearInterpolation._held, as it computes it (0: nothing is ever held)
    fpar.append(0.0 if hold is None else hold * reference.step_scale)
    G = np.ascontiguousarray(G, dtype=float)
    return ipar, fpar, G, np.ascontiguousarray(cs0, dtype=float), kan


def _kanayama_reference(reference, N: int) -> np.ndarray:
    """(speed defined, θ_r, ω_r, v_r) at n = 0..N−1: the reference part of
    Kanayama.step, computed with its own numpy operations (elementwise, so the same
    values as its per-sample scalars)."""
    dx, dy = reference.dx[:N], reference.dy[:N]
    vr = np.hypot(dx, dy)
    ok = vr > SPEED_MIN
    with np.errstate(all="ignore"):
        theta = np.arctan2(dy, dx)
        wr = (dx * reference.ddy[:N] - dy * reference.ddx[:N]) / (vr * vr)
    return np.ascontiguousarray(
        np.stack(
            [
                ok.astype(float),
                np.where(ok, theta, 0.0),
                np.where(ok, wr, 0.0),
                np.where(ok, vr, 0.0),
            ]
        )
    )


def _plant_args(plant, N: int, B: int, Ts: float):
    """(plant code, parameters, E, disturbance deltas) or a reason string."""
    dist = np.zeros((0, 2, 1))
    if type(plant) is ActuatorDisturbance:
        dist = np.asarray(plant.deltas, dtype=float)
        if dist.ndim != 3 or dist.shape[0] < N or dist.shape[1] != 2 or dist.shape[2] not in (1, B):
            return "disturbance deltas do not fit this run (the numpy path reports it)"
        dist = np.ascontiguousarray(dist)
        plant = plant.plant
    E = np.zeros((0, 3))
    kind = type(plant)
    if kind is Pioneer:
        t1, t2, t3, t4, t5, t6 = plant.theta
        h = Ts / plant.substeps  # the constants of _pioneer_numba.pioneer_rk4, hoisted
        pp = [t1, t2, t3 / t1, t4 / t1, -(t5 / t2), t6 / t2, plant.a, plant.u_max, plant.w_max]
        pp += [plant.du_max, plant.dw_max, float(bool(plant.saturate))]
        pp += [float(bool(plant.saturate_accel)), plant.substeps, h, 0.5 * h, h / 6.0]
        return 1, np.array(pp, dtype=float), E, dist
    if kind is MobileSim:
        pp = [plant.v_max, plant.w_max, plant.accel, plant.decel, plant.rot_accel]
        pp += [plant.rot_decel, plant.substeps]
        return 2, np.array(pp, dtype=float), E, dist
    if kind is UncertainKinematic:
        E = np.ascontiguousarray(np.stack([plant.uncertainty(n) for n in range(N)]))
        return 0, np.zeros(1), E, dist
    if kind is Kinematic:
        return 0, np.zeros(1), E, dist
    return f"plant {kind.__name__} is not covered by the kernel"


def unsupported(controller, plant, reference=None) -> str | None:
    """Why the kernel cannot run this controller, plant and reference (None: it can).

    Not covered, so left to the numpy engine: the back-calculation anti-windup, Pioneer
    parameters per batch member (``theta_rows``) and references per batch member (2-D),
    all three of them from robust tuning on scenario sets.
    """
    if not available():
        return "the compiled kernel needs numba (pip install 'linterp[fast]') and is not disabled"
    if type(controller) not in (LinearInterpolation, VFO, Kanayama):
        return f"controller {type(controller).__name__} is not covered by the kernel"
    if type(controller) is LinearInterpolation and controller.antiwindup not in _AW:
        return f"anti-windup {controller.antiwindup!r} is not covered by the kernel"
    inner = plant.plant if type(plant) is ActuatorDisturbance else plant
    if type(inner) not in (Kinematic, UncertainKinematic, Pioneer, MobileSim):
        return f"plant {type(inner).__name__} is not covered by the kernel"
    if getattr(inner, "theta_rows", None) is not None:
        return "Pioneer parameters per batch member are not covered by the kernel"
    if reference is not None and np.ndim(reference.x) != 1:
        return "references per batch member are not covered by the kernel"
    return None


def _checked(controller, reference, pose0, n_steps, divergence_distance):
    """engine.simulate's own argument checks (the same function, so the same messages):
    (Ts, N, B, pose0 (3, B))."""
    Ts, N, pose0 = _check_inputs(controller, reference, pose0, n_steps, divergence_distance)
    return Ts, N, controller.batch, pose0


def _threads(threads):
    import numba

    if threads is None:
        return numba.get_num_threads()
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise LinterpError(f"threads must be an integer >= 1; got {threads!r}")
    return min(int(threads), numba.config.NUMBA_NUM_THREADS)


def _run(Ts, N, reference, cargs, pargs, state0, window, divergence_distance, record, threads):
    """Pack the arrays of the compiled kernel, run it on ``threads`` threads, unpack."""
    ipar, cf, G, cs0, kan = cargs
    code, pp, E, dist = pargs
    B = G.shape[0]
    ipar = np.array([*ipar, code], dtype=np.int64)
    reach2 = -1.0 if window.reach_distance is None else window.reach_distance**2
    fpar = np.array([Ts, window.start_time - 1e-12, reach2, divergence_distance**2, *cf])
    ref = np.ascontiguousarray(
        np.stack(
            [reference.x, reference.y, reference.dx, reference.dy, reference.ddx, reference.ddy]
        )
    )
    ns = state0.shape[0]
    met = np.empty((4, B))
    div = np.empty(B, dtype=np.int64)
    wstart = np.empty(B, dtype=np.int64)
    shape = ((N + 1, ns, B), (N, B)) if record else ((1, ns, 1), (1, 1))
    states, Vs, Ws = np.zeros(shape[0]), np.zeros(shape[1]), np.zeros(shape[1])
    mod = _load()
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(_threads(threads))
    try:
        mod.closed_loop(N, ref, kan, G, cs0, state0, ipar, fpar, pp, E, dist, met, div,
                        wstart, bool(record), states, Vs, Ws, _atan2_buffers(_STATE["atan2"]),
                        BLOCK)  # fmt: skip
    finally:
        numba.set_num_threads(old)
    return met, div, wstart, states, Vs, Ws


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
) -> SimulationResult | None:
    """:func:`linterp.engine.simulate` in the compiled kernel, or None if not covered.

    ``threads``: numba threads for this call (default: numba's current setting; at most
    NUMBA_NUM_THREADS). The result is the same, bit for bit, for every value.
    """
    Ts, N, B, pose0 = _checked(controller, reference, pose0, n_steps, divergence_distance)
    if unsupported(controller, plant, reference) is not None:
        return None
    window = window or CostWindow()
    state0 = np.ascontiguousarray(plant.initial_state(pose0, speeds0), dtype=float)
    cargs = _controller_args(controller, reference, state0[:3], N)
    pargs = _plant_args(plant, N, B, Ts)
    if isinstance(cargs, str) or isinstance(pargs, str):
        return None
    out = _run(Ts, N, reference, cargs, pargs, state0, window, divergence_distance, record, threads)
    met, div, wstart, states, Vs, Ws = out
    return SimulationResult(
        Ts=Ts,
        n_steps=N,
        x_ref=reference.x[: N + 1].copy(),
        y_ref=reference.y[: N + 1].copy(),
        states=states if record else None,
        V=Vs if record else None,
        W=Ws if record else None,
        diverged_at=div,
        window_start=wstart,
        values={m: met[q] for q, m in enumerate(METRICS)},
    )


def run_costs(scenario, controller, threads: int | None = None) -> dict[str, np.ndarray] | None:
    """Costs-only run of a :class:`linterp.scenario.Scenario`: the four metrics,
    ``diverged_at`` and ``window_start`` (arrays of shape (batch,)), as
    ``scenario.run(controller, record=False)`` computes them; None if not covered."""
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


def warm() -> float:
    """Compile the kernel now (or load it from numba's on-disk cache); the seconds it took.

    Every controller, plant and mode shares one compiled signature (their differences are
    runtime codes), so one tiny run compiles everything. The first run on a fresh install
    compiles (about 10 s on a 2-core machine) and writes the cache next to the module (or
    in NUMBA_CACHE_DIR); every later process loads it. ``python -m linterp.kernel`` runs
    this, e.g. right after ``pip install``.
    """
    import time

    from linterp.core.trajectories import line

    t0 = time.perf_counter()
    if not available():
        raise LinterpError(unsupported(None, None) or "the compiled kernel is not available")
    ctrl = LinearInterpolation.from_roots([[0.9, 0.9]], 0.1)
    simulate(ctrl, Pioneer(), line(0.1, 0.3), (0.0, 0.0, 0.0), record=True, threads=1)
    return time.perf_counter() - t0


if __name__ == "__main__":  # pragma: no cover - a command
    seconds = warm()
    cache = getattr(_load().closed_loop, "_cache", None)
    where = getattr(cache, "_cache_path", "?")
    print(f"linterp kernel ready in {seconds:.1f} s (numba cache: {where})")
