"""The margins of the Table 1 optima and of the open-box optima (docs/robust-tuning.md).

For each optimum: its cost on the Table 1 scenario (eq. 25, configs/table1.toml), the
worst cost in the ball of ±0.5 % of every root (or of ρ and φ for a complex pair), and
the relative distance along each axis, down and up, to the nearest cliff (a cost that
diverges or exceeds 10 × the optimum's). Writes results/evaluation/margins.md and .csv.

    python scripts/evaluation_margins.py [--out results/evaluation]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from linterp.core.families import LI_PAIR
from linterp.tuning.margin import margin, table1_cost

ROOT = Path(__file__).resolve().parents[1]


def optima() -> list[dict]:
    """(label, p, controller, names, point) of every optimum to probe."""
    out = []
    for p in (0, 1, 2):
        df = pd.read_parquet(ROOT / f"results/tune_li_lsq_p{p}.parquet")
        row = df.loc[df["cost"].idxmin()]
        names = [f"r{j + 1}" for j in range(p + 1)]
        out.append(dict(label=f"Table 1 p={p}", p=p, controller=None, names=names,
                        point=[float(row[c]) for c in names]))  # fmt: skip
    opt = json.loads((ROOT / "benchmarks/results/optimum/optimum.json").read_text())
    for o in opt:
        if o["case"] == "table1" and o["box"] == "open":
            names = [f"r{j + 1}" for j in range(o["p"] + 1)]
            out.append(dict(label=f"open box p={o['p']}", p=o["p"], controller=None,
                            names=names, point=o["roots"]))  # fmt: skip
    for o in json.loads((ROOT / "benchmarks/results/optimum/pair.json").read_text()):
        if o["case"] == "table1" and o["box"] == "open":
            names = list(o["draws"])
            out.append(dict(label=f"open box p={o['p']}, complex pair", p=o["p"],
                            controller=LI_PAIR, names=names,
                            point=[o["draws"][k] for k in names]))  # fmt: skip
    return out


def _fmt(x: float) -> str:
    return "none ≤ 20 %" if not np.isfinite(x) else f"{100 * x:.2g} %"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=ROOT / "results/evaluation")
    args = ap.parse_args()
    rows = []
    for o in optima():
        m = margin(table1_cost(o["p"], ROOT / "configs/table1.toml", o["controller"]), o["point"],
                   names=o["names"])  # fmt: skip
        dist = "; ".join(f"{k}: −{_fmt(d)} / +{_fmt(u)}" for k, (d, u) in m.distance.items())
        rows.append({
            "optimum": o["label"], "point": ", ".join(f"{k}={v:.4f}" for k, v in zip(o["names"], o["point"], strict=True)),
            "cost": m.cost, "worst in ±0.5 % ball": m.worst_in_ball, "cliff in ball": m.flagged,
            "nearest cliff (relative)": m.nearest(), "per axis (down / up)": dist,
        })  # fmt: skip
    df = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "margins.csv", index=False)
    lines = ["# Margins of the Table 1 and open-box optima", "",
             "Cost of eq. (25) on the Table 1 scenario. Ball: every point of {−0.5 %, 0, +0.5 %} of "
             "each root (or ρ, φ). Cliff: a cost that diverges, leaves the stable root set or "
             "exceeds 10 × the optimum's. Distances are relative steps, probed on a geometric grid "
             "of 34 steps from 0.01 % to 20 %.", "",
             "| optimum | point | cost | worst in ball | cliff in ball | nearest cliff | per axis (down / up) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['optimum']} | {r['point']} | {r['cost']:.4g} | {r['worst in ±0.5 % ball']:.4g} | "
                     f"{'**yes**' if r['cliff in ball'] else 'no'} | {_fmt(r['nearest cliff (relative)'])} | "
                     f"{r['per axis (down / up)']} |")  # fmt: skip
    (args.out / "margins.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
