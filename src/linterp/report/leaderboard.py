"""The benchmark's leaderboard, minimal: per controller, test set and plant, the median and
the 95th percentile of the per-scenario cost and the count of failed runs.

``leaderboard.parquet`` and ``leaderboard.md`` in the benchmark's directory, each written
atomically. (The full leaderboard, with its statistics, figures and HTML page, replaces
this module; its entry point keeps this signature.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["leaderboard_table", "write_leaderboard"]

_KEYS = ["test_set", "plant", "controller"]


def _q(c: np.ndarray, q: float) -> float:
    """The q-quantile by the 'higher' rule: a cost of the sample, +inf if it is one."""
    return float(np.quantile(c, q, method="higher")) if c.size else float("nan")


def leaderboard_table(matrix):
    """One row per (test set, plant, controller): n, median, P95, failures (not ok)."""
    import pandas as pd

    rows = []
    for (t, pl, c), g in matrix.groupby(_KEYS, sort=True):
        cost = g["cost"].to_numpy(dtype=float)
        rows.append({
            "test_set": t, "plant": pl, "controller": c, "label": g["label"].iloc[0],
            "n": len(g), "median": _q(cost, 0.5), "p95": _q(cost, 0.95),
            "failures": int((g["status"] != "ok").sum()),
        })  # fmt: skip
    return pd.DataFrame(rows)


def _markdown(board, meta: dict) -> str:
    lines = [
        "# Benchmark leaderboard",
        "",
        f"Trained on `{meta.get('train_set')}` ({meta.get('method')}, budget "
        f"{meta.get('budget')}, {meta.get('n_scenarios')} scenarios, objective "
        f"{meta.get('objective')}, cost {meta.get('cost')}); validated on "
        f"{meta.get('n_validation')} fresh scenarios of each test set, the same for every "
        "controller. Failures: runs that diverged or never reached.",
    ]
    for (t, pl), g in board.groupby(["test_set", "plant"], sort=True):
        lines += ["", f"## {t} ({pl})", "", "| controller | median | P95 | failures |",
                  "|---|---:|---:|---:|"]  # fmt: skip
        for r in g.sort_values(["median", "controller"]).itertuples():
            lines.append(f"| {r.label} | {r.median:.4g} | {r.p95:.4g} | {r.failures}/{r.n} |")
    return "\n".join(lines) + "\n"


def write_leaderboard(matrix, tuning, out_dir: Path, meta: dict) -> list[Path]:
    """``leaderboard.parquet`` and ``leaderboard.md`` in ``out_dir``; returns their paths."""
    from .._files import atomic_path
    from ..io.results import write_frame

    out_dir = Path(out_dir)
    board = leaderboard_table(matrix)
    pq = write_frame(board, {"benchmark": "leaderboard"}, out_dir / "leaderboard.parquet")
    md = out_dir / "leaderboard.md"
    with atomic_path(md) as tmp:
        tmp.write_text(_markdown(board, meta), encoding="utf-8")
    return [pq, md]
