"""The worst scenarios of a validation, rebuilt and drawn: one path panel each, titled with
the scenario's index, family, start, plant, cost and status."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .plots import pyplot, save_figure

__all__ = ["worst_scenarios", "plot_replays"]


def worst_scenarios(table, cost: str, k: int) -> list[int]:
    """The ``k`` scenario indices of a validation table with the highest ``cost`` (reach,
    whole or iae): diverged runs first, then the other infinite costs (never reached),
    then the finite ones from the highest; ties by index."""
    from ..tuning.objectives import cost_column

    c = table[cost_column(cost)].to_numpy(dtype=float)
    diverged = table["diverged_at"].to_numpy() >= 0
    order = np.lexsort((table["scenario"].to_numpy(), -np.where(np.isfinite(c), c, np.inf),
                        ~diverged))  # fmt: skip
    return [int(table["scenario"].iloc[i]) for i in order[:k]]


def _panel(ax, rep, cost: str) -> None:
    from ..tuning.replay import describe_scenario, scenario_status

    res, c = rep.result, rep.costs
    k = int(res.diverged_at[0])
    end = k + 1 if k >= 0 else res.n_steps + 1
    ax.plot(res.x_ref[:end], res.y_ref[:end], "k--", lw=1, label="reference")
    ax.plot(res.states[:end, 0, 0], res.states[:end, 1, 0], color="tab:blue", lw=1.6,
            alpha=0.8, label="robot")  # fmt: skip
    ax.plot(*res.states[0, :2, 0], "o", color="tab:green", mec="k", ms=6, label="robot start")
    ax.plot(res.x_ref[0], res.y_ref[0], "s", color="0.5", mec="k", ms=5, label="reference start")
    back = np.flatnonzero(res.V[: end - 1, 0] < 0)  # samples driven backwards
    if back.size:
        ax.plot(res.states[back, 0, 0], res.states[back, 1, 0], ".", color="tab:orange", ms=3,
                label="reversing (V < 0)")  # fmt: skip
    if k >= 0:
        ax.plot(*res.states[k, :2, 0], "x", color="tab:red", ms=9, mew=2, label="diverged")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set(xlabel="x [m]", ylabel="y [m]")
    status = scenario_status(int(c["diverged_at"]), int(c["reached_at"])).replace("_", " ")
    from ..tuning.objectives import cost_column

    v = float(c[cost_column(cost)])
    desc = describe_scenario(rep.scenario).replace("; ", "\n")
    ax.set_title(
        f"scenario {rep.index}: {cost} cost {'∞' if not math.isfinite(v) else f'{v:.3g}'} ({status})\n{desc}",
        fontsize=7,
    )


def plot_replays(reps: list, path: str | Path, title: str, cost: str = "reach") -> Path:
    """One panel per rebuilt scenario (path, reference, both starts, divergence point)."""
    plt = pyplot()
    ncols = min(len(reps), 3)
    nrows = math.ceil(len(reps) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 4.4 * nrows), squeeze=False)
    for ax, rep in zip(axes.flat, reps, strict=False):
        _panel(ax, rep, cost)
    for ax in list(axes.flat)[len(reps) :]:
        ax.set_visible(False)
    legend = {}
    for ax in axes.flat[: len(reps)]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(lab, h)
    fig.legend(legend.values(), legend.keys(), loc="lower center", ncols=5, fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return save_figure(fig, Path(path), dpi=110)
