"""Figures: the paper's Fig. 2 (Monte Carlo costs per p) and one closed-loop run.

matplotlib is imported inside each function with the Agg backend (no display needed),
and every figure is closed after saving. Figures are written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._files import atomic_path
from ..core.plotting import run_figure as draw_run
from ..errors import LinterpError

__all__ = [
    "FORMATS",
    "PAPER_MINIMA",
    "cost_vs_roots",
    "fig2",
    "fig2_figure",
    "figure_format",
    "plot_run",
    "run_figure",
    "pyplot",
    "save_figure",
]

# Table 1 of the paper: minimum C^Φ per p (p = 0 also gives k = 0.96).
PAPER_MINIMA = {0: 0.0439, 1: 0.0210, 2: 0.0058}


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


FORMATS = ("png", "svg", "pdf")
# no creation date (SVG, PDF) and a fixed hash salt (SVG): the same figure, the same bytes
_METADATA = {"png": {}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}


def figure_format(path: str | Path, param: str = "path") -> str:
    """The format of a figure file from its suffix: png, svg or pdf (else an error)."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise LinterpError(f"{param} must end in .png, .svg or .pdf; got '{path}'", param=param)
    return fmt


def save_figure(fig, path: Path, dpi: int = 120) -> Path:
    """Write ``fig`` atomically as PNG, SVG or PDF (from the suffix) and close it."""
    plt = pyplot()
    path = Path(path)
    try:
        fmt = figure_format(path)
        with atomic_path(path) as tmp:
            if fmt == "svg":
                with plt.rc_context({"svg.hashsalt": "linterp"}):
                    fig.savefig(tmp, dpi=dpi, format=fmt, metadata=_METADATA[fmt])
            else:
                fig.savefig(tmp, dpi=dpi, format=fmt, metadata=_METADATA[fmt])
    finally:
        plt.close(fig)
    return path


def _cost_limits(c: np.ndarray, log: bool) -> tuple[float, float]:
    """y-limits putting the finite costs in the lower 84 % of the panel (legend above)."""
    lo, hi = float(c.min()), float(c.max())
    if log:
        a, b = np.log10(lo), np.log10(hi)
        a -= 0.07 * (b - a)
        return 10**a, 10 ** (a + (b - a) / 0.84)
    span = (hi - lo) or max(abs(hi), 1.0)
    a = lo - 0.07 * span
    return a, a + (hi - a) / 0.84


def _diverged_strip(ax, idx: np.ndarray, n: int) -> None:
    """Diverged runs have no cost value (C^Φ = ∞): their indices as ticks in a separate,
    labelled strip above the panel, never at a height of the cost axis."""
    strip = ax.inset_axes([0, 1.0, 1, 0.09], sharex=ax)
    strip.eventplot(idx, colors="tab:red", lineoffsets=0.5, linelengths=0.8, linewidths=0.6)
    strip.set_ylim(0, 1)
    strip.set_yticks([])
    strip.tick_params(labelbottom=False, bottom=False)
    strip.set_ylabel("diverged\n(∞)", rotation=0, ha="right", va="center", fontsize=7,
                     color="tab:red")  # fmt: skip


def _needs_log(costs) -> bool:
    """Log scale when the finite costs are positive and some span more than a decade, as
    they do for these runs; decided once per figure, so its panels share one kind of axis."""
    fin = [c[np.isfinite(c)] for c in map(np.asarray, costs)]
    fin = [c for c in fin if c.size]
    return bool(fin) and all(c.min() > 0 for c in fin) and any(c.max() / c.min() > 10 for c in fin)


def _cost_panel(ax, cost: np.ndarray, letter: str, p: int, log: bool | None = None) -> None:
    idx = np.arange(cost.size)
    ok = np.isfinite(cost)
    c = cost[ok]
    ax.plot(idx[ok], c, ".", ms=2.5, color="tab:blue", label=f"finite cost ({ok.sum()})")
    log = _needs_log([cost]) if log is None else log and bool(c.size) and c.min() > 0
    if log:
        ax.set_yscale("log")
    if c.size:
        ax.set_ylim(*_cost_limits(c, log))
    if c.size:
        b = int(np.argmin(np.where(ok, cost, np.inf)))
        # the value goes in the legend: a floating box would cover points
        ax.plot(b, cost[b], "*", ms=12, color="tab:orange", mec="k", zorder=3,
                label=f"min {cost[b]:.4g} (sim {b})")  # fmt: skip
    ax.set_xlabel("simulation index")
    ax.set_ylabel(r"$C^{\Phi}$, eq. (25)  [m²]" + ("  (log scale)" if log else ""))
    title = f"({letter}) p = {p}, n = {cost.size}"
    if (~ok).any():
        _diverged_strip(ax, idx[~ok], cost.size)
        title += f"; strip: the {(~ok).sum()} diverged runs ($C^{{\\Phi}}$ = ∞, no value)"
    ax.set_title(title, fontsize=9, pad=22 if (~ok).any() else 6)
    ax.legend(fontsize=7, loc="upper center", ncol=3, framealpha=0.9, borderaxespad=0.3)
    ax.grid(True, which="both", alpha=0.3)


def _minima_panel(ax, costs: dict, ps: list[int], paper: dict | None, letter: str) -> None:
    """Fig. 2(d): the minimum cost per p as markers on a log axis (a bar's length means
    nothing there), beside the paper's published minima, marked as another plant's."""
    mins = np.array([np.min(costs[p]) for p in ps], dtype=float)
    x = np.arange(len(ps))
    fin = np.isfinite(mins)
    ax.plot(x[fin], mins[fin], "o-", color="tab:blue", ms=8, mec="k", label="this run (min)")
    for xi, m in zip(x, mins, strict=True):
        ax.annotate("∞ (all diverged)" if not np.isfinite(m) else f"{m:.3g}", (xi, m if
                    np.isfinite(m) else np.nanmin(mins[fin]) if fin.any() else 1.0),
                    textcoords="offset points", xytext=(10, -3), fontsize=8)  # fmt: skip
    if paper:
        pv = np.array([paper.get(p, np.nan) for p in ps], dtype=float)
        ok = np.isfinite(pv)
        ax.plot(x[ok], pv[ok], "s--", color="0.45", mfc="w", ms=8,
                label="paper, Table 1: another plant (MobileSim, P3-AT)")  # fmt: skip
        for xi, v in zip(x[ok], pv[ok], strict=True):
            ax.annotate(f"{v:.3g}", (xi, v), textcoords="offset points", xytext=(10, -3),
                        fontsize=8, color="0.35")  # fmt: skip
    ax.set_yscale("log")
    ax.set_xticks(x, [f"p = {p}" for p in ps])
    ax.set_xlim(-0.5, len(ps) - 0.2)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi * 30)  # room for the legend above the markers
    ax.set_ylabel(r"minimum $C^{\Phi}$  [m²]  (log scale)")
    ax.set_title(f"({letter}) minimum cost per p", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", ncol=1)
    ax.grid(True, axis="y", which="both", alpha=0.3)


def cost_vs_roots(frames: dict, path: str | Path, scenario: str, edge: float) -> Path:
    """Cost against the gain k (p = 0) and against the largest root (p ≥ 1), with the
    sampling interval's lower edge: where the best runs sit (the report's finding)."""
    plt = pyplot()
    ps = sorted(frames)
    fig, axes = plt.subplots(1, len(ps), figsize=(4.2 * len(ps), 3.8), squeeze=False)
    for ax, p in zip(axes[0], ps, strict=True):
        df = frames[p]
        cost = df["cost"].to_numpy(float)
        ok = np.isfinite(cost)
        xcol = "k" if p == 0 else None
        xv = df["k"].to_numpy(float) if xcol else df[[f"r{i + 1}" for i in range(p + 1)]].max(
            axis=1).to_numpy(float)  # fmt: skip
        ax.plot(xv[ok], cost[ok], ".", ms=2.5, color="tab:blue", label=f"runs ({ok.sum()})")
        if ok.any():  # a table whose every run diverged has no minimum and no log axis
            b = int(np.argmin(np.where(ok, cost, np.inf)))
            ax.plot(xv[b], cost[b], "*", ms=12, color="tab:orange", mec="k", zorder=3,
                    label=f"min {cost[b]:.3g} at {xv[b]:.3f}")  # fmt: skip
            ax.set_yscale("log")
        ax.axvline(edge, color="0.3", ls="--", lw=1, label=f"interval edge a = {edge:g}")
        ax.set_xlabel("k (= r1)" if p == 0 else f"largest root max(r1..r{p + 1})")
        ax.set_ylabel(r"$C^{\Phi}$ [m²] (log)")
        title = f"p = {p}" + (f"; {(~ok).sum()} diverged, not shown" if (~ok).any() else "")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Cost against the roots (k = r1 for p = 0, the largest root for p ≥ 1), "
                 f"with the sampling interval's lower edge\n{scenario}",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, path)


def fig2(
    costs: dict[int, np.ndarray],
    path: str | Path,
    scenario: str,
    *,
    law: str = "lsq",
    paper: dict[int, float] | None = PAPER_MINIMA,
) -> Path:
    """Write :func:`fig2_figure` to ``path`` (png, svg or pdf)."""
    return save_figure(fig2_figure(costs, scenario, law=law, paper=paper), path)


def fig2_figure(
    costs: dict[int, np.ndarray],
    scenario: str,
    *,
    law: str = "lsq",
    paper: dict[int, float] | None = PAPER_MINIMA,
):
    """Fig. 2 of the paper: (a)–(c) cost of every simulation against its index for each p
    (diverged runs in a strip of their own), (d) minimum cost per p as markers beside the
    paper's published minima."""
    plt = pyplot()
    ps = sorted(costs)
    letters = "abcdefghij"
    panels = len(ps) + 1
    ncols = 2
    nrows = int(np.ceil(panels / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(11, 4.0 * nrows), squeeze=False)
    axes = axes.ravel()
    log = _needs_log([np.asarray(costs[p], dtype=float) for p in ps])
    for i, p in enumerate(ps):
        _cost_panel(axes[i], np.asarray(costs[p], dtype=float), letters[i], p, log)
    _minima_panel(axes[len(ps)], costs, ps, paper, letters[len(ps)])
    for extra in axes[len(ps) + 1 :]:
        extra.set_visible(False)
    fig.suptitle(f"Monte Carlo tuning (paper Sec. 4.1, Fig. 2), V law {law}\n{scenario}",
                 fontsize=10)  # fmt: skip
    fig.tight_layout()
    return fig


def run_figure(result, run: int = 0, title: str = ""):
    """:func:`linterp.core.plotting.run_figure` on the Agg backend (files, no display)."""
    pyplot()
    return draw_run(result, run, title)


def plot_run(result, path: str | Path, run: int = 0, title: str = "") -> Path:
    """Write :func:`run_figure` to ``path`` (png, svg or pdf)."""
    return save_figure(run_figure(result, run, title), path)
