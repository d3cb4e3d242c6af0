"""The verdicts docs/benchmark.md states, from a benchmark's matrix.parquet.

Per test set (and plant), overall and per scenario family: the controller with the
lowest median cost and the one with the fewest failures (diverged or never reached);
and a paired check of the two lowest medians overall: the Wilcoxon signed-rank test
(scipy) on the per-scenario costs of the scenarios both finished (a quick check; the
leaderboard module gives the full statistics):

    python scripts/benchmark_verdicts.py results/benchmark --out results/benchmark/verdicts.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd


def _median(c) -> float:
    return float(np.quantile(np.asarray(c, dtype=float), 0.5, method="higher"))


def _winners(g: pd.DataFrame) -> tuple[str, str]:
    med = g.groupby("label")["cost"].apply(_median).sort_values(kind="stable")
    fail = g.assign(f=g["status"] != "ok").groupby("label")["f"].agg(["sum", "size"])
    fail = fail.sort_values(["sum"], kind="stable")
    best = med[med == med.iloc[0]].index.tolist()
    fewest = fail[fail["sum"] == fail["sum"].iloc[0]].index.tolist()
    n = int(fail["size"].iloc[0])
    return (
        f"{', '.join(best)} ({med.iloc[0]:.3g})",
        f"{', '.join(fewest)} ({int(fail['sum'].iloc[0])}/{n})",
    )


def _paired(g: pd.DataFrame) -> str:
    """Wilcoxon signed-rank of the two lowest medians on the scenarios both finished."""
    from scipy.stats import wilcoxon

    med = g.groupby("label")["cost"].apply(_median).sort_values(kind="stable")
    if len(med) < 2 or not np.isfinite(med.iloc[1]):
        return "n/a"
    a, b = med.index[0], med.index[1]
    x = g[g["label"] == a].sort_values("scenario")["cost"].to_numpy()
    y = g[g["label"] == b].sort_values("scenario")["cost"].to_numpy()
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 6 or np.all(x[ok] == y[ok]):
        return f"{a} vs {b}: too few paired finite scenarios ({int(ok.sum())})"
    p = wilcoxon(x[ok], y[ok]).pvalue
    return f"{a} vs {b}: p = {p:.2g} on {int(ok.sum())} paired scenarios"


def verdicts(matrix: pd.DataFrame) -> str:
    lines = ["# Benchmark verdicts", "",
             "| test set | plant | scenarios | lowest median | fewest failures | paired check of the two lowest medians (Wilcoxon) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    fam_lines = ["", "## Per scenario family", "",
                 "| test set | family | lowest median | fewest failures |", "|---|---|---|---|"]  # fmt: skip
    for (t, pl), g in matrix.groupby(["test_set", "plant"], sort=True):
        med, fail = _winners(g)
        lines.append(f"| {t} | {pl} | all | {med} | {fail} | {_paired(g)} |")
        for f, h in g.groupby("family", sort=True):
            med, fail = _winners(h)
            fam_lines.append(f"| {t} ({pl}) | {f} | {med} | {fail} |")
    return "\n".join(lines + fam_lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    text = verdicts(pd.read_parquet(a.dir / "matrix.parquet"))
    a.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
