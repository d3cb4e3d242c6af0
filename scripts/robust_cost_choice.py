"""Best cvar:0.9 candidate of each robust tuning matrix under each per-scenario cost.

Reads results/robust/tune_robust-v1_*_matrix.parquet (no simulation): the cost matrix holds
cost_reach, cost_whole and iae for every candidate × scenario, so the objective can be
recomputed for any cost. Run: PYTHONPATH=src python scripts/robust_cost_choice.py
"""

from pathlib import Path

import numpy as np
import pandas as pd

from linterp.tuning.objectives import parse_objective, robust_objective

META = {"sim", "scenario", "cost_reach", "cost_whole", "iae", "effort", "reached_at",
        "diverged_at", "saturated_share", "status"}  # fmt: skip

for f in sorted(Path("results/robust").glob("tune_robust-v1_*_matrix.parquet")):
    m = pd.read_parquet(f)
    n, S = m["sim"].max() + 1, m["scenario"].max() + 1
    gains = [c for c in m.columns if c not in META]
    cells = []
    for cost in ("cost_reach", "cost_whole", "iae"):
        C = m[cost].to_numpy().reshape(n, S)
        obj = robust_objective(C, parse_objective("cvar:0.9"), np.isfinite(C).all(axis=1))
        b = int(np.argmin(obj))
        row = m[m["sim"] == b].iloc[0]
        cells.append(f"{obj[b]:.3g} ({', '.join(f'{g}={row[g]:.3g}' for g in gains)})")
    print(
        f"| {f.name.removeprefix('tune_robust-v1_').removesuffix('_matrix.parquet')} | "
        + " | ".join(cells)
        + " |"
    )
