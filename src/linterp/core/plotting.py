"""The figure of one recorded run, drawn with the current matplotlib backend.

Used by :meth:`~linterp.core.engine.SimulationResult.plot` (in a notebook: inline) and by
:mod:`linterp.report.plots` (files, on the Agg backend). matplotlib is imported inside the
function, on call only, as pandas is by ``SimulationResult.to_pandas``: importing the core
never loads it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["run_figure"]


def _zoom_inset(a, path, ref_path, t, err, robot: dict, ref: dict) -> None:
    """An inset of (a) a few errors wide around the largest error, samples marked. The
    window is a true zoom, at most 15 % of the path's smaller extent: when the largest
    error needs more (a robot that starts off the reference), the inset shows the largest
    error that fits, or, if none does, that window around the largest error; so the inset
    never spans more than the axes it sits in, and its connectors stay inside them."""
    x, y = path
    xr, yr = ref_path
    span = min(np.ptp(np.concatenate([x, xr])), np.ptp(np.concatenate([y, yr])))
    cap = max(0.075 * span, 1e-6)  # the largest half-width of a zoom
    fits = np.flatnonzero(3 * err <= cap)
    big = int(np.nanargmax(err)) if err.size else 0
    i = int(fits[np.argmax(err[fits])]) if fits.size and 3 * err[big] > cap else big
    half = min(max(3 * float(err[i]), 1e-6), cap)  # a few errors wide: the gap is visible
    box = a.inset_axes([0.62, 0.05, 0.3, 0.42])
    box.plot(x, y, **(robot | {"lw": 1.4, "marker": ".", "ms": 4}))
    box.plot(xr, yr, **(ref | {"marker": "x", "ms": 4}))
    box.set_xlim(xr[i] - half, xr[i] + half)
    box.set_ylim(yr[i] - half, yr[i] + half)
    box.set_aspect("equal", adjustable="box")
    box.tick_params(labelsize=6)
    box.set_title(f"t ≈ {t[i]:.1f} s, |e| = {err[i]:.2g} m", fontsize=7)
    a.indicate_inset_zoom(box, edgecolor="0.4")


def run_figure(result, run: int = 0, title: str = ""):
    """One recorded run, not saved: (a) reference and robot path with a zoomed inset where
    the error is largest, (b) the position error |e| on a log axis (where the robot and
    the reference cannot be told apart in (a)), (c) V and W. A diverged run's curves stop
    at the divergence."""
    import matplotlib.pyplot as plt

    k = int(result.diverged_at[run])
    end = k + 1 if k >= 0 else result.n_steps + 1
    x, y = result.states[:end, 0, run], result.states[:end, 1, run]
    xr, yr = result.x_ref[:end], result.y_ref[:end]
    ex, ey = (e[:end, run] for e in result.errors)
    t = result.t[:end]
    fig = plt.figure(figsize=(12, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.25, 1])
    a, b, c = fig.add_subplot(grid[0, :]), fig.add_subplot(grid[1, 0]), fig.add_subplot(grid[1, 1])
    robot = {"color": "tab:blue", "lw": 2.5, "alpha": 0.7, "label": "robot"}
    ref = {"color": "k", "ls": "--", "lw": 1, "zorder": 3, "label": "reference"}
    a.plot(x, y, **robot)
    a.plot(xr, yr, **ref)
    a.plot(x[0], y[0], "o", color="tab:green", mec="k", ms=6, zorder=4, label="robot start")
    n_ctrl = end - 1 if k >= 0 else result.n_steps
    back = np.flatnonzero(result.V[:n_ctrl, run] < 0)  # driven backwards: marked, not hidden
    if back.size:
        a.plot(x[back], y[back], ".", color="tab:orange", ms=4, zorder=5,
               label=f"reversing (V < 0): {back.size} of {n_ctrl} samples")  # fmt: skip
    a.set(xlabel="x [m]", ylabel="y [m]")
    a.set_aspect("equal", adjustable="datalim")
    a.grid(True, alpha=0.3)
    err = np.hypot(ex, ey)
    _zoom_inset(a, (x, y), (xr, yr), t, err, robot, ref)
    a.set_title("(a) path; inset: zoom around the largest error it can show", fontsize=9)
    # the legend outside the axes: inside it covered a peak of the path
    a.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    b.semilogy(t, np.maximum(err, 1e-9), color="tab:blue", label="|e|")
    b.semilogy(t, np.maximum(np.abs(ex), 1e-9), color="tab:orange", lw=0.8, label="|e_x|")
    b.semilogy(t, np.maximum(np.abs(ey), 1e-9), color="tab:green", lw=0.8, ls="--",
               label="|e_y|")  # fmt: skip
    status = f"diverged at t = {t[-1]:.1f} s" if k >= 0 else "ok"
    b.set(xlabel="t [s]", ylabel="error [m] (log)")
    b.set_title(f"(b) position error; $C^{{\\Phi}}$ = {result.metrics()['cost'][run]:.4g} ({status})",
                fontsize=9)  # fmt: skip
    b.legend(fontsize=8, loc="lower right")
    b.grid(True, which="both", alpha=0.3)
    c.plot(t[:n_ctrl], result.V[:n_ctrl, run], color="tab:purple", label="V [m/s]")
    c.plot(t[:n_ctrl], result.W[:n_ctrl, run], color="tab:brown", ls="--", label="W [rad/s]")
    c.set(xlabel="t [s]", ylabel="command")
    c.set_title("(c) commands V and W", fontsize=9)
    c.legend(fontsize=8, loc="lower right")
    c.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
