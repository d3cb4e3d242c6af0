"""Closed-loop engine: a batch of controllers against one reference and one plant.

The loop runs over time only; every operation inside it acts on arrays of shape
(batch,), so a batch of B runs equals B single runs. A run whose position error leaves
``divergence_distance`` or whose state or controls stop being finite is marked
``diverged`` at that sample and frozen (controls zero, state held); the other runs go on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LinterpError
from .cost import METRICS, CostAccumulator, CostWindow, cumulative_cost
from .trajectories import Reference

__all__ = ["SimulationResult", "simulate"]


@dataclass(frozen=True)
class SimulationResult:
    """What a batch of closed-loop runs produced.

    Arrays indexed (time, batch). ``states`` is (N+1, n_state, batch) and ``V``, ``W`` are
    (N, batch); all three are None in costs-only mode. ``status`` is "ok" or "diverged"
    per run, ``diverged_at`` the sample index (−1 if it did not diverge), ``window_start``
    the sample where the cost window opened (−1 if never). Metrics are +inf for runs
    that diverged or never reached the trajectory.

    ``cost``, ``iae``, ``ise`` and ``effort`` are a float for a single run (batch 1) and a
    (batch,) array otherwise; :meth:`metrics` always gives the arrays (what code handling
    batches of any size, the tuning among them, uses).
    """

    Ts: float
    n_steps: int
    x_ref: np.ndarray
    y_ref: np.ndarray
    states: np.ndarray | None
    V: np.ndarray | None
    W: np.ndarray | None
    diverged_at: np.ndarray
    window_start: np.ndarray
    values: dict  # {metric: (batch,) array}: core.cost.METRICS and RUN_METRICS

    def _metric(self, name: str):
        v = self.values[name]
        return float(v[0]) if v.size == 1 else v

    # a float for one run, a (batch,) array for a batch
    cost = property(lambda self: self._metric("cost"), doc="C^Φ of eq. (25) [m²].")
    iae = property(lambda self: self._metric("iae"), doc="Σ|e|·Ts [m·s].")
    ise = property(lambda self: self._metric("ise"), doc="Σ|e|²·Ts [m²·s].")
    effort = property(lambda self: self._metric("effort"), doc="Σ(V² + W²)·Ts.")

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n_steps + 1) * self.Ts

    @property
    def batch(self) -> int:
        return self.diverged_at.size

    def __repr__(self) -> str:
        """A summary, not the arrays: batch, steps, Ts, cost and status."""
        mode = "recorded" if self.states is not None else "costs only"
        div = int(self.diverged.sum())
        cost = self.values["cost"]
        if self.batch == 1:
            what = f"cost={cost[0]:.6g}, status={str(self.status[0])!r}"
        else:
            fin = cost[np.isfinite(cost)]
            best = f"{fin.min():.6g}" if fin.size else "inf"
            what = f"min cost={best}, diverged={div}/{self.batch}"
        return (
            f"SimulationResult(batch={self.batch}, n_steps={self.n_steps}, Ts={self.Ts:g}, "
            f"{what}, {mode})"
        )

    @property
    def diverged(self) -> np.ndarray:
        return self.diverged_at >= 0

    @property
    def status(self) -> np.ndarray:
        return np.where(self.diverged, "diverged", "ok")

    def _need_states(self):
        if self.states is None:
            raise LinterpError("this result was computed in costs-only mode (record=False)")

    @property
    def errors(self) -> tuple[np.ndarray, np.ndarray]:
        """(e_x, e_y) = reference − position, each (N+1, batch)."""
        self._need_states()
        return self._ref(self.x_ref) - self.states[:, 0], self._ref(self.y_ref) - self.states[:, 1]

    @staticmethod
    def _ref(r: np.ndarray) -> np.ndarray:
        # a shared reference (N+1,) broadcasts over the batch; a per-run one is (N+1, batch)
        return r if r.ndim == 2 else r[:, None]

    def cumulative_cost(self) -> np.ndarray:
        """Running C^Φ of eq. (25), (N+1, batch), zero before each run's window opens."""
        self._need_states()
        out = np.empty((self.n_steps + 1, self.batch))
        for b in range(self.batch):
            start = self.window_start[b] if self.window_start[b] >= 0 else self.n_steps + 1
            xr = self.x_ref[:, b] if self.x_ref.ndim == 2 else self.x_ref
            yr = self.y_ref[:, b] if self.y_ref.ndim == 2 else self.y_ref
            out[:, b] = cumulative_cost(self.states[:, 0, b], self.states[:, 1, b], xr, yr, start)
        return out

    def metrics(self) -> dict[str, np.ndarray]:
        """{metric: (batch,) array}, whatever the batch size."""
        return {m: self.values[m] for m in METRICS}

    def plot(self, run: int = 0, ax=None, title: str = ""):
        """Plot one recorded run (path, errors, commands) like python-control's
        ``TimeResponseData.plot``: returns the array of Axes. With ``ax`` (one Axes), only
        the path is drawn there. matplotlib is imported on call, with its current backend."""
        self._need_states()
        from .plotting import run_figure

        if ax is not None:
            ax.plot(self.states[:, 0, run], self.states[:, 1, run], label="robot")
            ax.plot(self.x_ref, self.y_ref, "k--", lw=1, label="reference", zorder=3)
            ax.set(xlabel="x [m]", ylabel="y [m]")
            ax.legend()
            return np.array([ax])
        fig = run_figure(self, run, title)
        return np.array(fig.axes[:3])

    def to_pandas(self, run: int = 0):
        """Per-step table of one run: t, x, y, theta, x_ref, y_ref, V, W, e_x, e_y, cost."""
        import pandas as pd

        self._need_states()
        ex, ey = self.errors
        V = np.append(self.V[:, run], np.nan)  # no control is applied at the last sample
        W = np.append(self.W[:, run], np.nan)
        return pd.DataFrame(
            {
                "t": self.t,
                "x": self.states[:, 0, run],
                "y": self.states[:, 1, run],
                "theta": self.states[:, 2, run],
                "x_ref": self.x_ref[:, run] if self.x_ref.ndim == 2 else self.x_ref,
                "y_ref": self.y_ref[:, run] if self.y_ref.ndim == 2 else self.y_ref,
                "V": V,
                "W": W,
                "e_x": ex[:, run],
                "e_y": ey[:, run],
                "cum_cost": self.cumulative_cost()[:, run],
            }
        )


def _check_inputs(controller, reference: Reference, pose0, n_steps, divergence_distance):
    """(Ts, N, pose0 of shape (3, batch)), each checked."""
    Ts = float(controller.Ts)
    if abs(reference.Ts - Ts) > 1e-12:
        raise LinterpError(f"reference Ts={reference.Ts} differs from controller Ts={Ts}")
    N = reference.n_steps if n_steps is None else int(n_steps)
    if not 1 <= N <= reference.n_steps:
        raise LinterpError(
            f"n_steps must be in [1, {reference.n_steps}] for this reference; got {N}",
            param="n_steps",
        )
    if not (np.isfinite(divergence_distance) and divergence_distance > 0):
        raise LinterpError(
            f"divergence_distance must be > 0 m; got {divergence_distance!r}",
            param="divergence_distance",
        )
    B = controller.batch
    if reference.x.ndim == 2 and reference.x.shape[1] != B:
        raise LinterpError(
            f"a per-run `reference` must have shape (samples, {B}); got {reference.x.shape}",
            param="reference",
        )
    pose0 = np.asarray(pose0, dtype=float)
    if pose0.shape not in ((3,), (3, B)):
        raise LinterpError(
            f"pose0 must have shape (3,) or (3, {B}); got {pose0.shape}", param="pose0"
        )
    if not np.isfinite(pose0).all():
        raise LinterpError("pose0 must be finite", param="pose0")
    return Ts, N, np.broadcast_to(pose0.reshape(3, -1), (3, B)).copy()


class _Trace:
    """States and controls of a recorded run (record=True), or nothing (costs-only)."""

    def __init__(self, record: bool, N: int, state: np.ndarray):
        self.record = record
        if record:
            self.states = np.empty((N + 1,) + state.shape)
            self.V = np.empty((N, state.shape[1]))
            self.W = np.empty((N, state.shape[1]))

    def state(self, n, state):
        if self.record:
            self.states[n] = state

    def control(self, n, V, W):
        if self.record:
            self.V[n] = V
            self.W[n] = W

    def arrays(self) -> dict:
        keys = ("states", "V", "W")
        return {k: getattr(self, k) if self.record else None for k in keys}


def _flag(diverged_at: np.ndarray, active: np.ndarray, bad: np.ndarray, n: int) -> None:
    """Mark the active runs that went bad at step n diverged; ``active`` is updated."""
    if bad.any():
        diverged_at[bad & active] = n
        active &= ~bad


class _Mismatch:
    """What the controller sees and what the plant gets: the pose plus a measurement
    noise (N+1, 3, batch) or (N+1, 3), and the commands delayed by d samples per run
    (before sample d, the plant gets the state's initial speeds, zero for a kinematic
    plant). Both absent: the paper's loop, unchanged."""

    def __init__(self, noise, delay, state):
        self.noise = None if noise is None else np.asarray(noise, dtype=float)
        B = state.shape[1]
        self.delay = None if delay is None else np.broadcast_to(np.asarray(delay), (B,))
        if self.delay is not None and not self.delay.any():
            self.delay = None
        if self.delay is not None:
            self.ring = np.zeros((int(self.delay.max()) + 1, 2, B))
            speeds = state[3:5] if state.shape[0] >= 5 else np.zeros((2, B))
            self.hold = speeds.copy()

    def pose(self, n, state):
        if self.noise is None:
            return state[:3]
        w = self.noise[n]
        return state[:3] + (w if w.ndim == 2 else w[:, None])

    def command(self, n, V, W):
        if self.delay is None:
            return V, W
        R = self.ring.shape[0]
        self.ring[n % R] = np.stack([np.broadcast_to(V, self.hold[0].shape), W])
        old = self.ring[(n - self.delay) % R, :, np.arange(self.delay.size)].T  # (2, B)
        early = n < self.delay
        return np.where(early, self.hold[0], old[0]), np.where(early, self.hold[1], old[1])


def _closed_loop(controller, plant, reference, state, N, acc, trace, divergence_distance, on_step,
                 mismatch=None):  # fmt: skip
    """Steps 0..N of every run; returns the step each run diverged at (−1: never)."""
    Ts = float(controller.Ts)
    mm = mismatch or _Mismatch(None, None, state)
    cstate = controller.initial_state(mm.pose(0, state), reference)
    diverged_at = np.full(controller.batch, -1, dtype=np.int64)
    thr2 = divergence_distance**2
    with np.errstate(all="ignore"):  # diverging runs may overflow; they are masked below
        for n in range(N + 1):
            trace.state(n, state)
            ex = reference.x[n] - state[0]
            ey = reference.y[n] - state[1]
            e2 = ex * ex + ey * ey
            active = diverged_at < 0
            _flag(diverged_at, active, ~(np.isfinite(state).all(axis=0) & (e2 <= thr2)), n)
            counted = acc.add_sample(n, e2, active)
            if n == N:
                break
            V, W, cstate = controller.step(cstate, mm.pose(n, state), reference, n)
            _flag(diverged_at, active, ~(np.isfinite(V) & np.isfinite(W)), n)
            # the masks below are skipped while every run is active (the usual case):
            # np.where(True, a, b) is a, so the numbers are the same either way
            everyone = active.all()
            if not everyone:
                V = np.where(active, V, 0.0)
                W = np.where(active, W, 0.0)
            acc.add_control(counted, V, W, active)
            trace.control(n, V, W)
            nxt = plant.step(state, *mm.command(n, V, W), n, Ts)
            state = nxt if everyone else np.where(active, nxt, state)
            if on_step is not None:
                on_step(n + 1, N)
    return diverged_at


def simulate(
    controller,
    plant,
    reference: Reference,
    pose0,
    n_steps: int | None = None,
    *,
    speeds0=None,
    record: bool = True,
    window: CostWindow | None = None,
    divergence_distance: float = 10.0,
    on_step=None,
    saturation=None,
    measurement_noise=None,
    delay=None,
) -> SimulationResult:
    """Run ``controller.batch`` closed loops for ``n_steps`` sampling periods.

    Parameters
    ----------
    controller : any linterp controller (``initial_state``/``step``, attributes Ts, batch).
    plant : any linterp plant (``initial_state``/``step``).
    reference : sampled at the controller's Ts; must have at least n_steps + 1 samples;
        its arrays are (samples,) (shared) or (samples, batch) (one reference per run).
    pose0 : initial pose (x, y, θ), shape (3,) or (3, batch).
    speeds0 : initial (V, W) for plants with velocity states (default: at rest).
    n_steps : number of control steps N (default: all the reference allows).
    record : keep states and controls; False is the costs-only mode with O(batch) memory.
    window : the cost window (default: from t = 0).
    divergence_distance : position error in metres beyond which a run is diverged; a
        diverged run is flagged with its step, frozen, and never aborts the batch.
    on_step : called as ``on_step(n, N)`` after each step n = 1..N, for progress reports
        (it sees no state; the results are the same with or without it).
    saturation : (V_max, W_max) above which an applied command counts as saturated in
        the ``saturated_share`` of :data:`~linterp.core.cost.RUN_METRICS` (default: none).
    measurement_noise : (N+1, 3) or (N+1, 3, batch) added to the pose the controller
        sees at each sample (the cost uses the true pose); default none.
    delay : control delay in samples, an int or (batch,) ints: the plant gets the
        command computed d samples earlier (the state's initial speeds before that).
    """
    Ts, N, pose0 = _check_inputs(controller, reference, pose0, n_steps, divergence_distance)
    acc = CostAccumulator(window or CostWindow(), controller.batch, Ts, saturation)
    state = plant.initial_state(pose0, speeds0)
    trace = _Trace(record, N, state)
    mm = _Mismatch(measurement_noise, delay, state)
    diverged_at = _closed_loop(
        controller, plant, reference, state, N, acc, trace, divergence_distance, on_step, mm
    )
    return SimulationResult(
        Ts=Ts,
        n_steps=N,
        x_ref=reference.x[: N + 1].copy(),
        y_ref=reference.y[: N + 1].copy(),
        diverged_at=diverged_at,
        window_start=acc.start,
        **trace.arrays(),
        values=acc.finish(diverged_at >= 0),
    )
