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
    return _ranked(med)


def _ranked(med: pd.DataFrame) -> pd.DataFrame:
    """Rank 1 = lowest median; every infinite median shares rank 0, shown as "—" (last)."""
    finite = np.isfinite(med["median"])
    r = med["median"].where(finite).groupby([med["test_set"], med["plant"]]).rank(method="min")
    med["rank"] = r.fillna(0).astype(int)
    return med


def _cell(rank: int, median: float) -> str:
    return f"— ({median:.3g})" if rank == 0 else f"{rank} ({median:.3g})"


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
    frames = [_ranked(f.drop(columns="rank")) for f in frames]  # among the common ones
    allr = pd.concat(frames)
    heads = " | ".join(f"seed {s}" for s in seeds)
    summary = ["", f"| test set | first: {heads} | controllers whose rank moves | largest move |",
               "|---|" + "---|" * (len(seeds) + 2)]  # fmt: skip
    lines = []
    for (t, pl), g in allr.groupby(["test_set", "plant"], sort=True):
        wide = g.pivot(index="label", columns="seed", values="rank")
        meds = g.pivot(index="label", columns="seed", values="median")
        key = wide.replace(0, len(wide) + 1)  # "—" sorts and moves as last
        wide = wide.loc[key.mean(axis=1).sort_values(kind="stable").index]
        key = key.loc[wide.index]
        lines += ["", f"## {t} ({pl})", "", f"| controller | {heads} | moves |",
                  "|---|" + "---:|" * len(seeds) + "---|"]  # fmt: skip
        moved = key.nunique(axis=1) > 1
        for label, row in wide.iterrows():
            cells = " | ".join(_cell(int(row[s]), meds.loc[label, s]) for s in seeds)
            lines.append(f"| {label} | {cells} | {'yes' if moved[label] else ''} |")
        first = [", ".join(wide.index[wide[s] == 1]) for s in seeds]
        span = int((key.max(axis=1) - key.min(axis=1)).max())
        summary.append(
            f"| {t} ({pl}) | {' | '.join(first)} | {int(moved.sum())} of {len(wide)} | {span} |"
        )
    head = [
        "# Benchmark ranking across tuning seeds",
        "",
        "Rank by median cost per test set (1 = lowest; the median in brackets; — : the median "
        f"is infinite, last), for tuning seeds {', '.join(map(str, seeds))}; the validation "
        "scenarios are the same in every run.",
    ]
    return "\n".join(head + summary + lines) + "\n"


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
