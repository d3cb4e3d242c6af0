"""Where the benchmark's ranking changes between tuning seeds (docs/benchmark.md).

Reads the ``matrix.parquet`` of benchmarks that differ only in ``--seed`` (the tuning
seed; the validation scenarios are the same; the directories of one seed, e.g. one run
with a slow controller on its own, are joined) and writes, per test set and plant, each
controller's rank by median cost under every seed (among the controllers every run
has), marking the rows whose rank moves:

    python scripts/benchmark_seeds.py --out results/benchmark/seeds/ranking.md \
        results/benchmark results/benchmark/seeds/seed1 results/benchmark/seeds/seed2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd


def _median(c: np.ndarray) -> float:
    return float(np.quantile(c, 0.5, method="higher"))


def ranks(matrix: pd.DataFrame) -> pd.DataFrame:
    """Per (test set, plant, controller): the median cost and its rank (1 = lowest; ties
    share the lowest rank, so two controllers that never reach both rank last)."""
    med = (
        matrix.groupby(["test_set", "plant", "label"])["cost"]
        .apply(lambda s: _median(s.to_numpy(dtype=float)))
        .rename("median")
        .reset_index()
    )
    med["rank"] = med.groupby(["test_set", "plant"])["median"].rank(method="min").astype(int)
    return med


def table(dirs: list[Path]) -> str:
    by_seed: dict[int, list] = {}  # several directories of one seed: their controllers joined
    for d in dirs:
        seed = json.loads((d / "benchmark.json").read_text())["seed"]
        by_seed.setdefault(seed, []).append(pd.read_parquet(d / "matrix.parquet"))
    seeds, frames = sorted(by_seed), []
    for seed in seeds:
        r = ranks(pd.concat(by_seed[seed], ignore_index=True))
        r["seed"] = seed
        frames.append(r)
    # the controllers every run has (a run may leave out a slow one)
    common = set.intersection(*(set(f["label"]) for f in frames))
    frames = [f[f["label"].isin(common)] for f in frames]
    for f in frames:  # ranks among the common controllers only
        f["rank"] = f.groupby(["test_set", "plant"])["median"].rank(method="min").astype(int)
    allr = pd.concat(frames)
    lines = []
    moved_total = 0
    for (t, pl), g in allr.groupby(["test_set", "plant"], sort=True):
        wide = g.pivot(index="label", columns="seed", values="rank")
        meds = g.pivot(index="label", columns="seed", values="median")
        wide = wide.loc[wide.mean(axis=1).sort_values(kind="stable").index]
        head = " | ".join(f"seed {s}" for s in seeds)
        lines += ["", f"## {t} ({pl})", "", f"| controller | {head} | moves |",
                  "|---|" + "---:|" * len(seeds) + "---|"]  # fmt: skip
        for label, row in wide.iterrows():
            cells = " | ".join(f"{int(row[s])} ({meds.loc[label, s]:.3g})" for s in seeds)
            moved = row.nunique() > 1
            moved_total += moved
            lines.append(f"| {label} | {cells} | {'yes' if moved else ''} |")
    head = [
        "# Benchmark ranking across tuning seeds",
        "",
        "Rank by median cost per test set (1 = lowest; the median in brackets), for tuning "
        f"seeds {', '.join(map(str, seeds))}; the validation scenarios are the same in every "
        f"run. {moved_total} (test set, controller) rows move.",
    ]
    return "\n".join(head + lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+", type=Path, help="benchmark directories")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args()
    text = table(a.dirs)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
