"""The leaderboard's figures, one panel per test set and plant (Agg, closed after saving).

- :func:`ecdf_figure`: the empirical CDF of the per-scenario cost per controller, log
  cost axis, every failed run in the ∞ column at the right, so a curve ends at
  1 − failure rate before it;
- :func:`failure_figure`: the failure rate with its two-sided Clopper–Pearson interval;
- :func:`pareto_figure`: median cost against median effort, the Pareto front marked;
- :func:`heatmap_figure`: controllers × scenario families, the median cost, log colour;
- :func:`winloss_figure`: the paired verdicts, row against column.
docs/leaderboard.md says how to read each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .plots import pyplot, save_figure
from .robust import ecdf_steps

__all__ = [
    "ecdf_figure",
    "failure_figure",
    "heatmap_figure",
    "pareto_figure",
    "pareto_front",
    "winloss_figure",
    "winloss_grid",
]

_COLOURS = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00",
            "#CC79A7", "#999999", "#882255", "#44AA99", "#117733")  # fmt: skip
_MARKERS = "osD^vP*Xh<>p"


def _groups(df) -> list[tuple[tuple[str, str], object]]:
    return [(key, part) for key, part in df.groupby(["test_set", "plant"], sort=True)]


def _panels(n: int, width: float, height: float):
    plt = pyplot()
    fig, axes = plt.subplots(1, n, figsize=(width * n, height), squeeze=False)
    return fig, list(axes[0])


def _style(names: list[str]) -> dict[str, tuple[str, str]]:
    return {c: (_COLOURS[i % len(_COLOURS)], _MARKERS[i % len(_MARKERS)])
            for i, c in enumerate(names)}  # fmt: skip


def _finite_range(c: np.ndarray) -> tuple[float, float]:
    pos = c[np.isfinite(c) & (c > 0)]
    return (float(pos.min()), float(pos.max())) if pos.size else (1e-3, 1.0)


def _ecdf_panel(ax, part, style, failed_cost) -> None:
    lo, hi = _finite_range(failed_cost(part))
    x_inf = hi * 30  # the ∞ column, right of every finite cost
    for ctrl, one in part.groupby("controller", sort=True):
        c = failed_cost(one)
        x, y = ecdf_steps(np.where(c > 0, c, lo), x_inf)
        colour, _ = style[ctrl]
        k = int((~np.isfinite(c)).sum())
        ax.step(x, y, where="post", color=colour, lw=1.4,
                label=f"{one['label'].iloc[0]}: failed {k}/{c.size}")  # fmt: skip
    ax.axvspan(hi * 3, x_inf * 1.5, color="0.9", zorder=0)
    ax.axhline(0.5, color="0.5", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlim(lo / 2, x_inf * 1.5)
    ticks = [t for t in ax.get_xticks() if lo / 2 <= t <= hi * 3]
    labels = [f"$10^{{{int(round(np.log10(t)))}}}$" for t in ticks]
    ax.set_xticks([*ticks, x_inf], [*labels, "∞"])
    ax.minorticks_off()
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("cost per scenario (log; ∞: diverged or never reached)")
    ax.set_ylabel("share of scenarios with cost ≤ x")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", frameon=False)


def ecdf_figure(matrix, target: Path) -> Path:
    """ECDF per controller of the per-scenario cost, one panel per test set and plant."""
    from .board_stats import failed_cost

    groups = _groups(matrix)
    style = _style(sorted(matrix["controller"].astype(str).unique()))
    fig, axes = _panels(len(groups), 6.5, 4.6)
    for ax, ((ts, plant), part) in zip(axes, groups, strict=True):
        _ecdf_panel(ax, part, style, failed_cost)
        ax.set_title(f"{ts} ({plant}): {part['scenario'].nunique()} scenarios", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, target, dpi=110)


def failure_figure(board, target: Path, confidence: float = 0.95) -> Path:
    """The failure rate per controller (all families) with its two-sided Clopper–Pearson
    interval at ``confidence``."""
    groups = _groups(board[board["family"] == "all"])
    fig, axes = _panels(len(groups), 5.5, 0.8 + 0.35 * board["controller"].nunique())
    for ax, ((ts, plant), part) in zip(axes, groups, strict=True):
        part = part.sort_values("failure_rate", kind="stable")
        y = np.arange(len(part))
        rate = part["failure_rate"].to_numpy()
        err = [rate - part["failure_low"].to_numpy(), part["failure_high"].to_numpy() - rate]
        ax.errorbar(rate, y, xerr=err, fmt="o", color="#0072B2", capsize=3)
        ax.set_yticks(y, part["label"].tolist(), fontsize=8)
        ax.set_xlim(-0.02, 1.02)
        ax.set_xlabel(f"failure rate, exact {confidence:.0%} interval (Clopper–Pearson)")
        ax.set_title(f"{ts} ({plant}), n = {int(part['n'].iloc[0])}", fontsize=10)
        ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, target, dpi=110)


def pareto_front(effort: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Mask of the points no other point dominates (effort and cost both no larger, one
    smaller); points with a non-finite coordinate are never on the front."""
    e, c = np.asarray(effort, dtype=float), np.asarray(cost, dtype=float)
    ok = np.isfinite(e) & np.isfinite(c)
    front = np.zeros(e.size, dtype=bool)
    for i in np.flatnonzero(ok):
        le = ok & (e <= e[i]) & (c <= c[i])
        front[i] = not np.any(le & ((e < e[i]) | (c < c[i])))
    return front


def _pareto_panel(ax, part) -> None:
    e, c = part["effort"].to_numpy(dtype=float), part["median"].to_numpy(dtype=float)
    front = pareto_front(e, c)
    lo, hi = _finite_range(c)
    top = hi * 4  # the ∞ row: a median cost of ∞ (more than half of the runs failed)
    y = np.where(np.isfinite(c), c, top)
    ax.scatter(e[~front], y[~front], color="0.45", s=24, zorder=2)
    ax.scatter(e[front], y[front], color="#D55E00", s=40, zorder=3, label="Pareto front")
    order = np.argsort(e[front])
    ax.plot(e[front][order], y[front][order], color="#D55E00", lw=1, zorder=2)
    for xi, yi, name in zip(e, y, part["label"], strict=True):
        if np.isfinite(xi):
            ax.annotate(name, (xi, yi), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.axhspan(hi * 2, top * 2, color="0.9", zorder=0)
    ax.text(0.01, 0.97, "median ∞", transform=ax.transAxes, fontsize=7, va="top", color="0.4")
    ax.set_yscale("log")
    ax.set_ylim(lo / 2, top * 2)
    ax.set_xlabel("median effort of the runs that did not fail")
    ax.set_ylabel("median cost (log; shaded: ∞)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", frameon=False)


def pareto_figure(board, target: Path) -> Path:
    """Median cost against median effort per controller (all families); the front of
    the controllers no other beats on both is marked."""
    groups = _groups(board[board["family"] == "all"])
    fig, axes = _panels(len(groups), 6.0, 4.6)
    for ax, ((ts, plant), part) in zip(axes, groups, strict=True):
        _pareto_panel(ax, part)
        ax.set_title(f"{ts} ({plant}): error against effort", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, target, dpi=110)


def _heat_panel(ax, part, fig) -> None:
    from matplotlib.colors import LogNorm

    fams = [f for f in dict.fromkeys(part["family"]) if f != "all"] + ["all"]
    top = part[part["family"] == "all"]  # ranked overall
    names = top["controller"].tolist()
    grid = np.full((len(names), len(fams)), np.nan)
    for r in part.itertuples():
        grid[names.index(r.controller), fams.index(r.family)] = r.median
    finite = grid[np.isfinite(grid) & (grid > 0)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (1e-3, 1.0)
    shown = np.ma.masked_invalid(np.where(np.isfinite(grid), grid, np.nan))
    im = ax.imshow(shown, cmap="viridis", norm=LogNorm(lo, max(hi, lo * 1.01)), aspect="auto")
    ax.set_facecolor("0.85")  # a median of ∞ shows the background, marked ∞
    for i in range(len(names)):
        for j in range(len(fams)):
            v = grid[i, j]
            text = "∞" if np.isinf(v) else f"{v:.3g}"
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="k" if np.isinf(v) or v > np.sqrt(lo * hi) else "w")  # fmt: skip
    ax.set_xticks(range(len(fams)), fams, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), top["label"].tolist(), fontsize=8)
    fig.colorbar(im, ax=ax, label="median cost (log)")


def heatmap_figure(board, target: Path) -> Path:
    """Median cost per controller (rows, ranked overall) and scenario family (columns)."""
    groups = _groups(board)
    n_fam = board["family"].nunique()
    fig, axes = _panels(len(groups), 2.5 + 0.9 * n_fam, 0.9 + 0.4 * board["controller"].nunique())
    for ax, ((ts, plant), part) in zip(axes, groups, strict=True):
        _heat_panel(ax, part, fig)
        ax.set_title(f"{ts} ({plant}): median cost per family", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, target, dpi=110)


def winloss_grid(pairs, names: list[str]) -> np.ndarray:
    """+1 where the row controller wins against the column, −1 where it loses, 0 where
    the two cannot be told apart, NaN on the diagonal."""
    grid = np.full((len(names), len(names)), np.nan)
    for r in pairs.itertuples():
        i, j = names.index(r.a), names.index(r.b)
        v = 0.0 if r.verdict == "indistinguishable" else (1.0 if r.verdict == r.a else -1.0)
        grid[i, j], grid[j, i] = v, -v
    return grid


def _winloss_panel(ax, pairs, names, labels) -> None:
    from matplotlib.colors import ListedColormap

    grid = winloss_grid(pairs, names)
    cmap = ListedColormap(["#D55E00", "0.85", "#009E73"])
    ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=-1.5, vmax=1.5)
    word = {1.0: "win", 0.0: "tie", -1.0: "loss"}
    for i in range(len(names)):
        for j in range(len(names)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, word[grid[i, j]], ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(names)), labels, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), labels, fontsize=8)
    wins = np.nansum(grid > 0, axis=1)
    for i, w in enumerate(wins):
        ax.text(len(names) - 0.4, i, f"{int(w)} wins", va="center", fontsize=7)


def winloss_figure(pairs, board, target: Path, alpha: float = 0.05) -> Path:
    """Row against column on all families: win or loss where the Holm-adjusted Wilcoxon
    p is below ``alpha`` (the sign of the effect size says who), else tie."""
    top = board[board["family"] == "all"]
    groups = _groups(top)
    n = top["controller"].nunique()
    fig, axes = _panels(len(groups), max(4.8, 2.2 + 0.55 * n), 1.6 + 0.45 * n)
    for ax, ((ts, plant), part) in zip(axes, groups, strict=True):
        names = part["controller"].tolist()  # ranked
        labels = part["label"].tolist()
        sub = pairs[(pairs["test_set"] == ts) & (pairs["plant"] == plant)
                    & (pairs["family"] == "all")]  # fmt: skip
        _winloss_panel(ax, sub, names, labels)
        ax.set_title(
            f"{ts} ({plant}): row against column\nWilcoxon, Holm α = {alpha:g}", fontsize=10
        )
    fig.tight_layout()
    return save_figure(fig, target, dpi=110)
