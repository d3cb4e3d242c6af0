"""The must-show table of the evaluation: p = 0, 1, 2 under each packaged question set.

For each set (approach, mismatch, limits, noise-delay, robust): LI p = 0, 1, 2
tuned without anti-windup, p = 1, 2 with conditional integration, and VFO (C4), each the
best of --n random candidates (linterp tune's draws, seed 0, the root box of
configs/table1.toml) on --n-scenarios tuning scenarios by the set's stratified
cvar:0.9 on its own window; with the Table 1 gains of p = 0, 1, 2 beside them. All are
validated on the same --n-validation fresh scenarios (validation stream) and judged
per family: median and CVaR_0.9 of the window's cost and of the common window's, runs
with infinite cost, reversing and saturated shares, time to reach, peak error. The
margin of every tuned optimum is its worst objective in the ±0.5 % ball. Writes
results/evaluation/{evaluation.csv, optima.csv, claims.csv, summary.md}.

    nice python scripts/evaluation.py [--n 128] [--n-scenarios 16] [--n-validation 256]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from linterp.report.evaluation import evaluation_lines, judge_claims, read_evaluation
from linterp.scenario.config import load_config
from linterp.scenario.sets import load_scenario_set
from linterp.tuning.evaluation import Entry, family_rows, tune_entry, validate_entries

ROOT = Path(__file__).resolve().parents[1]
SETS = ("approach", "mismatch", "limits", "noise-delay", "robust")
TUNED = ((0, None, "li"), (1, None, "li"), (2, None, "li"), (1, "conditional", "li"),
         (2, "conditional", "li"), (0, None, "vfo"))  # fmt: skip


def table1_entries() -> list[Entry]:
    out = []
    for p in (0, 1, 2):
        df = pd.read_parquet(ROOT / f"results/tune_li_lsq_p{p}.parquet")
        row = df.loc[df["cost"].idxmin()]
        cols = [f"r{j + 1}" for j in range(p + 1)]
        out.append(Entry(f"p={p}", p, None, "Table 1", row[cols].to_numpy(float)[None, :]))
    return out


def run_set(name: str, cfg, args) -> tuple[list[dict], list[dict]]:
    t0 = time.perf_counter()
    sset = load_scenario_set(name)
    entries = [tune_entry(sset, cfg, p, aw, n=args.n, n_scenarios=args.n_scenarios, seed=0,
                          controller=c) for p, aw, c in TUNED]  # fmt: skip
    entries += table1_entries()
    labels = validate_entries(sset, cfg, entries, n_scenarios=args.n_validation, seed=0)
    rows = family_rows(sset, entries, labels, sset.Ts)
    optima, wall = [], time.perf_counter() - t0
    for e in entries:
        m = e.margin
        optima.append({
            "set": name, "window": sset.window, "controller": e.label, "gains": e.source,
            "feasible": e.feasible if e.source == "robust" else np.nan,
            "n": args.n if e.source == "robust" else np.nan, "set_wall_s": round(wall),
            "objective": e.objective, "gain_values": ", ".join(f"{k}={v:.4g}" for k, v in e.gains.items()),
            "worst_in_ball": m.worst_in_ball if m else np.nan,
            "cliff_in_ball": m.flagged if m else None,
            "nearest_cliff": m.nearest() if m else np.nan,
        })  # fmt: skip
    return rows, optima


def markdown(rows: pd.DataFrame, optima: pd.DataFrame, cl: pd.DataFrame, args) -> str:
    """summary.md: the budget and wall time, then the tables of the report's evaluation."""
    n = int(optima["n"].max()) if "n" in optima else args.n
    if "set_wall_s" in optima:
        wall = float(optima.groupby("set")["set_wall_s"].first().sum())
        took = f"{wall:.0f} s on the shared 2-core machine (nice)"
    else:
        took = "wall time not recorded in these files"
    lines = ["# Evaluation: one question per scenario set", "",
             f"Budget: n = {n} candidates × S = {args.n_scenarios} tuning scenarios per "
             f"controller, validation on {args.n_validation} fresh scenarios (stream 1), seed 0, "
             f"roots in the box of configs/table1.toml; {took}. Cost: eq. (25) on each set's "
             "window; `common`: from the sample where the last of the six tuned controllers "
             "reached (the Table 1 gains are judged on it too). Made by `scripts/evaluation.py`; "
             "`linterp report` shows the same tables (linterp.report.evaluation).", ""]  # fmt: skip
    return "\n".join(lines + evaluation_lines(rows, optima, cl, level=2))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--n-scenarios", type=int, default=16)
    ap.add_argument("--n-validation", type=int, default=256)
    ap.add_argument("--sets", default=",".join(SETS))
    ap.add_argument("--out", type=Path, default=ROOT / "results/evaluation")
    ap.add_argument(
        "--from-csv", action="store_true", help="rebuild claims and summary from the CSVs"
    )
    args = ap.parse_args()
    if args.from_csv:
        rows, optima = read_evaluation(args.out)
        cl = judge_claims(rows)
        cl.to_csv(args.out / "claims.csv", index=False, float_format="%.6g")
        (args.out / "summary.md").write_text(markdown(rows, optima, cl, args))
        return
    cfg = load_config(ROOT / "configs/table1.toml")
    t0 = time.perf_counter()
    rows, optima = [], []
    for name in args.sets.split(","):
        r, o = run_set(name, cfg, args)
        rows += r
        optima += o
        print(f"{name}: done at {time.perf_counter() - t0:.0f} s", flush=True)
    rows, optima = pd.DataFrame(rows), pd.DataFrame(optima)
    cl = judge_claims(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    rows.to_csv(args.out / "evaluation.csv", index=False, float_format="%.6g")
    optima.to_csv(args.out / "optima.csv", index=False, float_format="%.6g")
    cl.to_csv(args.out / "claims.csv", index=False, float_format="%.6g")
    (args.out / "summary.md").write_text(markdown(rows, optima, cl, args))


if __name__ == "__main__":
    main()
