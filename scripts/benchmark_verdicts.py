"""The verdicts docs/benchmark.md states, from a finished benchmark's leaderboard.

Reads ``leaderboard.parquet`` and ``pairwise.parquet`` (written by
:func:`linterp.report.leaderboard.write_leaderboard`) and writes, per test set and plant,
overall and per scenario family: the controller ranked first by median cost, the
runner-up, the Holm-corrected Wilcoxon verdict between the two (from the leaderboard's
own pairwise table: the same statistics as the page), and the fewest failures:

    python scripts/benchmark_verdicts.py results/benchmark --out results/benchmark/verdicts.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def _fmt(x: float) -> str:
    return "∞" if not np.isfinite(x) else f"{x:.3g}"


def _pair(pw: pd.DataFrame, a: str, b: str) -> str:
    """The Holm-corrected verdict of a against b, in words."""
    row = pw[((pw["a"] == a) & (pw["b"] == b)) | ((pw["a"] == b) & (pw["b"] == a))]
    if row.empty:
        return "not tested (too few scenarios)"
    r = row.iloc[0]
    if not np.isfinite(r["p_holm"]):
        return "not tested"
    if r["verdict"] in (a, b):
        return f"{'first' if r['verdict'] == a else 'second'} better, Holm p = {r['p_holm']:.2g}"
    return f"cannot be told apart, Holm p = {r['p_holm']:.2g}"


def _line(g: pd.DataFrame, pw: pd.DataFrame) -> list[str]:
    g = g.sort_values(["rank", "label"], kind="stable")
    first, second = g.iloc[0], g.iloc[1] if len(g) > 1 else None
    fewest = g[g["failures"] == g["failures"].min()]["label"].tolist()
    n = int(first["n"])
    cells = [f"{first['label']} ({_fmt(first['median'])})"]
    if second is None:
        cells += ["—", "—"]
    else:
        cells += [f"{second['label']} ({_fmt(second['median'])})",
                  _pair(pw, first["controller"], second["controller"])]  # fmt: skip
    shown = ", ".join(fewest[:4]) + (f" and {len(fewest) - 4} more" if len(fewest) > 4 else "")
    cells.append(f"{shown} ({int(g['failures'].min())}/{n})")
    return cells


def verdicts(board: pd.DataFrame, pairs: pd.DataFrame) -> str:
    head = "| first by median | second | first against second | fewest failures |"
    lines = ["# Benchmark verdicts", "", f"| test set | plant {head}", "|---|---|---|---|---|---|"]
    fam = ["", "## Per scenario family", "", f"| test set | family {head}",
           "|---|---|---|---|---|---|"]  # fmt: skip
    for (t, pl, f), g in board.groupby(["test_set", "plant", "family"], sort=True):
        pw = pairs[(pairs["test_set"] == t) & (pairs["plant"] == pl) & (pairs["family"] == f)]
        cells = _line(g, pw)
        if f == "all":
            lines.append(f"| {t} | {pl} | " + " | ".join(cells) + " |")
        else:
            fam.append(f"| {t} ({pl}) | {f} | " + " | ".join(cells) + " |")
    return "\n".join(lines + fam) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    text = verdicts(pd.read_parquet(a.dir / "leaderboard.parquet"),
                    pd.read_parquet(a.dir / "pairwise.parquet"))  # fmt: skip
    a.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
