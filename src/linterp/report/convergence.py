"""Convergence of the search methods: best cost against simulations used.

Every search writes a history table (:func:`linterp.tuning.search.history_columns`):
method, seed, candidate, batch, n_sims (simulations used so far, S per candidate on a
scenario set), the draws, the gains, cost and best_so_far. This module reads any number
of them, puts the seeds of each method on a common grid of simulations, and draws the
median and the interquartile range over seeds, one line per method.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .plots import pyplot, save_figure

__all__ = [
    "read_histories",
    "best_on_grid",
    "sims_to_reach",
    "plot_convergence",
    "convergence_section",
]

_STYLE = {  # Okabe–Ito colours, one line style per method
    "random": ("#000000", "-"),
    "sobol": ("#E69F00", "--"),
    "cmaes": ("#0072B2", "-"),
    "tpe": ("#009E73", "-."),
}


def read_histories(paths) -> object:
    """One DataFrame of history tables, with each file's controller, p, v_law and
    scenario (or scenario set) from its metadata on every row."""
    import pandas as pd
    import pyarrow.parquet as pq

    frames = []
    for path in paths:
        table = pq.read_table(path)
        meta = json.loads((table.schema.metadata or {})[b"linterp"])
        df = table.to_pandas()
        df["controller"], df["p"], df["v_law"] = meta["controller"], meta["p"], meta["v_law"]
        df["case"] = meta.get("scenario_set") or meta.get("scenario", "")
        df["objective"] = meta.get("objective") or ""  # a scenario set's robust objective
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def best_on_grid(df, grid: np.ndarray) -> np.ndarray:
    """(seeds, len(grid)) best cost after at most grid[j] simulations, seed by seed, for
    the rows of one method (+inf before a seed's first candidate)."""
    out = []
    for _, g in df.groupby("seed", sort=True):
        used = g["n_sims"].to_numpy()
        best = g["best_so_far"].to_numpy(float)
        idx = np.searchsorted(used, grid, side="right") - 1
        out.append(np.where(idx >= 0, best[np.maximum(idx, 0)], np.inf))
    return np.array(out)


def sims_to_reach(df, target: float) -> dict[int, float]:
    """{seed: simulations the method used until its best cost was ≤ target}, NaN for a
    seed that never got there within its budget."""
    out = {}
    for seed, g in df.groupby("seed", sort=True):
        hit = g["best_so_far"].to_numpy(float) <= target
        out[int(seed)] = float(g["n_sims"].to_numpy()[hit.argmax()]) if hit.any() else np.nan
    return out


def _grid(df) -> np.ndarray:
    lo, hi = int(df["n_sims"].min()), int(df["n_sims"].max())
    return np.unique(np.geomspace(lo, hi, 80).round().astype(np.int64))


def _panel(ax, df, target: float | None, ylabel: str) -> None:
    for method in [m for m in _STYLE if m in set(df["method"])]:
        g = df[df["method"] == method]
        grid = _grid(g)
        B = best_on_grid(g, grid)
        med = np.median(B, axis=0)
        colour, ls = _STYLE[method]
        seeds = B.shape[0]
        # best-so-far only changes at a candidate: a step held until the next one
        label = f"{method} (1 seed)" if seeds == 1 else f"{method} (median of {seeds} seeds)"
        ax.step(grid, med, where="post", ls=ls, color=colour, lw=1.6, label=label)
        if seeds > 1:
            # observed values only (no interpolation between a cost and +inf)
            q25 = np.percentile(B, 25, axis=0, method="lower")
            q75 = np.percentile(B, 75, axis=0, method="higher")
            ax.fill_between(grid, q25, q75, color=colour, alpha=0.18, lw=0, step="post")
    if target is not None:
        ax.axhline(target, color="0.4", lw=0.8, ls=":", label=f"target {target:.4g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("simulations used")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


COST_LABEL = r"best $C^{\Phi}$ so far, eq. (25) [m²] (log)"


def plot_convergence(df, path: str | Path, title: str, targets: dict | None = None,
                     ylabel: str = COST_LABEL) -> Path:  # fmt: skip
    """One panel per (case, controller, p): median and interquartile range over seeds of
    the best cost against simulations used, one step line per method. ``ylabel`` names
    the cost (C^Φ for a Table 1 search, the robust objective for a scenario set)."""
    plt = pyplot()
    keys = sorted(df.groupby(["case", "controller", "p"]).groups)
    fig, axes = plt.subplots(1, len(keys), figsize=(4.4 * len(keys), 3.8), squeeze=False)
    for ax, key in zip(axes[0], keys, strict=True):
        case, ctrl, p = key
        sel = (df["case"] == case) & (df["controller"] == ctrl) & (df["p"] == p)
        obj = df.loc[sel, "objective"].iloc[0] if "objective" in df else ""
        label = f"best {obj} over the scenarios so far (log)" if obj else ylabel
        _panel(ax, df[sel], (targets or {}).get(key), label)
        ax.set_title(f"{case}: {ctrl} p = {p}", fontsize=9)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, Path(path))


def convergence_section(results: Path, out: Path, v_law: str, ps: list[int]) -> str:
    """report.md's convergence section: the history tables of the reported runs (LI, this
    V law, these p) in ``results``, every method found; empty when there are none."""
    from ..io.names import history_paths

    paths = history_paths(results, v_law, ps)
    paths = [f for f in paths if "_pair" not in f.name]
    if not paths:
        return ""
    df = read_histories(paths)
    fig = plot_convergence(df, out / "convergence.png", "Best cost against simulations used")
    methods = ", ".join(m for m in _STYLE if m in set(df["method"]))
    return "\n".join([
        "",
        "## Convergence of the search",
        "",
        f"Best cost so far against simulations used, per p; methods found: {methods} "
        "(the median and interquartile range over seeds where a method has several).",
        "",
        f"![Best cost against simulations used]({fig.name})",
        "",
        "",
    ])  # fmt: skip
