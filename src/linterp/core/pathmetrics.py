"""Geometric metrics of a run against the reference's path (docs/benchmark-protocol.md).

Eq. (25) judges a run by its time-indexed error |z_ref(t_n) − z_n|, which charges a path
follower for every centimetre it lags the clock. These metrics judge the path instead.
Each recorded position is projected onto the reference's polyline as the path followers
do (:func:`linterp.core.paths.project`: the nearest point of the 50 segments from the
previous projection on, so progress along a closed path is monotone), and

* cross-track error: the signed distance to the projection (positive: the path lies to
  the robot's left), its RMS and 95th percentile of |·|;
* heading error: wrap(θ − θ_segment), RMS and 95th percentile of |·|;
* along-track lag: s_ref(t_n) − s*(n), the arc length the robot trails the reference's
  own sample at the same time (negative: ahead), its mean and its largest value;
* time to complete: the first t_n at which the projection is within ``finish_distance``
  of the path's end in arc length and the robot within it of the end point (inf if never).
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError
from .controllers import wrap_angle
from .paths import project
from .trajectories import Reference

__all__ = ["path_metrics", "PATH_METRICS"]

PATH_METRICS = (
    "cross_track_rms", "cross_track_p95", "heading_rms", "heading_p95",
    "lag_mean", "lag_max", "time_to_complete",
)  # fmt: skip


def path_metrics(states: np.ndarray, reference: Reference, finish_distance: float = 0.05) -> dict:
    """The metrics above for recorded states (N + 1, ns, B) against a shared reference."""
    if np.ndim(reference.x) != 1:
        raise LinterpError("path metrics need one reference shared by the batch")
    N1, B = states.shape[0], states.shape[2]
    x, y = np.asarray(reference.x[:N1], float), np.asarray(reference.y[:N1], float)
    ref = Reference(reference.Ts, x, y, *(np.asarray(getattr(reference, f)[:N1], float)
                                          for f in ("dx", "dy", "ddx", "ddy")))  # fmt: skip
    seglen = np.hypot(np.diff(x), np.diff(y))
    S = np.concatenate([[0.0], np.cumsum(seglen)])
    seg = np.zeros(B)
    cross, head, lag = (np.empty((N1, B)) for _ in range(3))
    done = np.full(B, np.inf)
    for n in range(N1):
        px, py, th = states[n, 0], states[n, 1], states[n, 2]
        j, t, qx, qy = project(ref, px, py, seg)
        seg = j.astype(float)
        hx, hy = x[j + 1] - x[j], y[j + 1] - y[j]
        hd = np.arctan2(hy, hx)
        cross[n] = -(qx - px) * np.sin(hd) + (qy - py) * np.cos(hd)
        head[n] = wrap_angle(th - hd)
        s_star = S[j] + t * seglen[j]
        lag[n] = S[n] - s_star
        at_end = (S[-1] - s_star <= finish_distance) & (
            np.hypot(px - x[-1], py - y[-1]) <= finish_distance
        )
        done = np.where(np.isinf(done) & at_end, n * reference.Ts, done)
    return {
        "cross_track_rms": np.sqrt(np.mean(cross**2, axis=0)),
        "cross_track_p95": np.percentile(np.abs(cross), 95, axis=0),
        "heading_rms": np.sqrt(np.mean(head**2, axis=0)),
        "heading_p95": np.percentile(np.abs(head), 95, axis=0),
        "lag_mean": lag.mean(axis=0),
        "lag_max": lag.max(axis=0),
        "time_to_complete": done,
    }
