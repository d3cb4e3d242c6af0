"""Tracking costs: eq. (25) over a cost window, plus IAE, ISE and control effort.

All metrics are accumulated online, one sample at a time, so the engine's costs-only
mode keeps O(batch) memory. They share one window, which opens at the first sample
t_i ≥ ``start_time`` where the position error is at most ``reach_distance`` ("when the
robot reaches the desired trajectory", Sec. 4.1) and stays open to the end of the run.

* cost   C^Φ = Σ_i ½((x_i − x_ref,i)² + (y_i − y_ref,i)²)            (eq. 25)
* iae    Σ_i |e_i|·Ts,   |e_i| the Euclidean position error, in m·s
* ise    Σ_i |e_i|²·Ts,  in m²·s
* effort Σ_i (V_i² + W_i²)·Ts over the control samples in the window

A window may also close (``end_time``: a late window [t1, t2]) and open per run no
earlier than a given sample (``start_n``: the common window of a comparison, opened
where the last of the compared controllers reached). :data:`SHAPE_METRICS`: the peak
position error inside the window, and the jerk Σ_{n≥1} ((V_n − V_{n−1})² +
(W_n − W_{n−1})²)/Ts of the commands over the whole run (their smoothness).

Beside them, over the whole run (from t = 0 to the end, or to the sample a run diverged
at), :data:`RUN_METRICS`: the same sums without the window, and the shares of the applied
commands that exceed given limits (saturated) or drive backwards (V < 0). Robust tuning
and validation read these; both engines accumulate them the same way (the compiled one
in linterp_loop.c).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import LinterpError

__all__ = [
    "CostWindow",
    "CostAccumulator",
    "METRICS",
    "RUN_METRICS",
    "SHAPE_METRICS",
    "finish",
    "cumulative_cost",
]

METRICS = ("cost", "iae", "ise", "effort")
RUN_METRICS = ("cost_whole", "iae_whole", "effort_whole", "saturated_share", "reversing_share")
# beside them: the peak error inside the window and the jerk of the commands (whole run)
SHAPE_METRICS = ("peak_error", "jerk")
# the raw sums behind RUN_METRICS: counts of applied commands, then the shares' numerators
_SUMS = ("cost_whole", "iae_whole", "effort_whole", "saturated", "reversing", "controls")
_SUMS += ("peak", "jerk")


@dataclass(frozen=True)
class CostWindow:
    """Where the cost window opens: at ``start_time`` seconds, and, if ``reach_distance``
    is given, not before the position error first falls to that many metres."""

    start_time: float = 0.0
    reach_distance: float | None = None
    end_time: float | None = None  # the window closes after this time (a late window)
    start_n: object = None  # (batch,) ints: per run, the first sample it may open at

    def __post_init__(self):
        if self.end_time is not None and not (
            np.isfinite(self.end_time) and self.end_time >= self.start_time
        ):
            raise LinterpError(
                f"cost window end_time must be >= start_time s; got {self.end_time!r}"
            )
        if not (np.isfinite(self.start_time) and self.start_time >= 0):
            raise LinterpError(f"cost window start_time must be >= 0 s; got {self.start_time!r}")
        if self.reach_distance is not None and not (
            np.isfinite(self.reach_distance) and self.reach_distance > 0
        ):
            raise LinterpError(
                f"cost window reach_distance must be > 0 m or None; got {self.reach_distance!r}"
            )


class CostAccumulator:
    """Online accumulation of the metrics for a batch, sample by sample.

    ``saturation`` = (V_max, W_max): an applied command with |V| > V_max or |W| > W_max
    counts as saturated (default: none does).
    """

    def __init__(self, window: CostWindow, batch: int, Ts: float, saturation=None):
        self.window = window
        self.Ts = Ts
        self.saturation = saturation or (np.inf, np.inf)
        self.open = np.zeros(batch, dtype=bool)
        self.start = np.full(batch, -1, dtype=np.int64)
        self.values = {m: np.zeros(batch) for m in METRICS + _SUMS}
        self.prev = None  # the previous commands, for the jerk

    def add_sample(self, n: int, e2: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Add sample n with squared position errors e2; returns the mask counted."""
        ok = active & (n * self.Ts >= self.window.start_time - 1e-12)
        if self.window.reach_distance is not None:
            ok &= e2 <= self.window.reach_distance**2
        if self.window.start_n is not None:
            ok &= n >= np.asarray(self.window.start_n)
        newly = ok & ~self.open
        self.start[newly] = n
        self.open |= ok
        counted = self.open & active
        if self.window.end_time is not None and n * self.Ts > self.window.end_time + 1e-12:
            counted = np.zeros_like(counted)
        v = self.values
        v["peak"] = np.where(counted, np.maximum(v["peak"], np.sqrt(e2)), v["peak"])
        for mask, cost, iae in ((counted, "cost", "iae"), (active, "cost_whole", "iae_whole")):
            e2c = e2 if mask.all() else np.where(mask, e2, 0.0)
            v[cost] += 0.5 * e2c
            v[iae] += np.sqrt(e2c) * self.Ts
            if cost == "cost":
                v["ise"] += e2c * self.Ts
        return counted

    def add_control(self, counted: np.ndarray, V: np.ndarray, W: np.ndarray, active=None):
        """Add the applied commands (zero for frozen runs); ``active``: the runs applying one."""
        vw = V * V + W * W
        v = self.values
        v["effort"] += (vw if counted.all() else np.where(counted, vw, 0.0)) * self.Ts
        if active is None:
            return
        v["effort_whole"] += (vw if active.all() else np.where(active, vw, 0.0)) * self.Ts
        sat = (np.abs(V) > self.saturation[0]) | (np.abs(W) > self.saturation[1])
        v["saturated"] += sat & active
        v["reversing"] += (V < 0.0) & active
        if self.prev is not None:
            dv, dw = V - self.prev[0], W - self.prev[1]
            v["jerk"] += np.where(active, (dv * dv + dw * dw) / self.Ts, 0.0)
        self.prev = (V, W)
        v["controls"] += active

    def finish(self, diverged: np.ndarray) -> dict[str, np.ndarray]:
        """Final metrics (:func:`finish`)."""
        return finish(self.values, diverged, self.start)


def finish(sums: dict, diverged: np.ndarray, window_start: np.ndarray) -> dict[str, np.ndarray]:
    """The metrics from the online sums: the window's +inf for runs that diverged or never
    reached the trajectory, the whole run's +inf for runs that diverged, and the shares of
    the applied commands (0 for a run that applied none)."""
    bad = diverged | (window_start < 0)
    out = {m: np.where(bad, np.inf, sums[m]) for m in METRICS}
    for m in ("cost_whole", "iae_whole", "effort_whole"):
        out[m] = np.where(diverged, np.inf, sums[m])
    controls = np.maximum(sums["controls"], 1.0)
    out["saturated_share"] = sums["saturated"] / controls
    out["reversing_share"] = sums["reversing"] / controls
    if "peak" in sums:  # both engines give them; a caller's own sums may not
        out["peak_error"] = np.where(bad, np.inf, sums["peak"])
        out["jerk"] = np.where(diverged, np.inf, sums["jerk"])
    return out


def cumulative_cost(x, y, x_ref, y_ref, start: int = 0):
    """Running sum of eq. (25) along axis 0, zero before ``start`` (for Figs. 4–6 b)."""
    e2 = 0.5 * ((np.asarray(x) - x_ref) ** 2 + (np.asarray(y) - y_ref) ** 2)
    e2 = np.array(e2, dtype=float, copy=True)
    e2[:start] = 0.0
    return np.cumsum(e2, axis=0)
