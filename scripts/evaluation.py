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
    sset = load_scenario_set(name)
    entries = [tune_entry(sset, cfg, p, aw, n=args.n, n_scenarios=args.n_scenarios, seed=0,
                          controller=c) for p, aw, c in TUNED]  # fmt: skip
    entries += table1_entries()
    labels = validate_entries(sset, cfg, entries, n_scenarios=args.n_validation, seed=0)
    rows = family_rows(sset, entries, labels, sset.Ts)
    optima = []
    for e in entries:
        m = e.margin
        optima.append({
            "set": name, "window": sset.window, "controller": e.label, "gains": e.source,
            "feasible": e.feasible if e.source == "robust" else np.nan,
            "objective": e.objective, "gain_values": ", ".join(f"{k}={v:.4g}" for k, v in e.gains.items()),
            "worst_in_ball": m.worst_in_ball if m else np.nan,
            "cliff_in_ball": m.flagged if m else None,
            "nearest_cliff": m.nearest() if m else np.nan,
        })  # fmt: skip
    return rows, optima


def _by(rows: pd.DataFrame, gains: str, ctrl: str, fam: str, col: str) -> float:
    hit = rows[(rows.gains == gains) & (rows.controller == ctrl) & (rows.family == fam)]
    return float(hit[col].iloc[0]) if len(hit) else np.nan


def claims(rows: pd.DataFrame) -> pd.DataFrame:
    """The paper's claims per set, family and gain set, by validation median."""
    out = []
    for (s, fam), g in rows.groupby(["set", "family"], sort=False):
        for gains, aw in (("Table 1", ""), ("robust", ""), ("robust", ", conditional")):
            lbl = [f"p={p}" + (aw if p else "") for p in (0, 1, 2)]
            med = [_by(g, gains, c, fam, "median") for c in lbl]
            falls = med[0] > med[1] > med[2]
            lowest = bool(np.isfinite(med[2]) and med[2] <= min(med[0], med[1]))
            sub = g[
                (g.gains == gains) & g.controller.isin(lbl + (["VFO"] if gains == "robust" else []))
            ]
            follow = len(sub) >= 3 and bool(
                (sub.infinite == 0).all() and (sub.peak_error_median <= 0.1).all()
            )
            if g.window.iloc[0] == "whole":  # the peak error would include the approach
                follow = None
            c2, c4 = _by(g, gains, lbl[1], fam, "median"), _by(g, "robust", "VFO", fam, "median")
            similar = (
                (np.isfinite(c2) and np.isfinite(c4) and max(c2, c4) <= 1.25 * min(c2, c4))
                if gains == "robust"
                else None
            )
            out.append({"set": s, "family": fam, "gains": gains + aw, "median p=0": med[0],
                        "median p=1": med[1], "median p=2": med[2], "cost falls with p": falls,
                        "C3 lowest (of the LI)": lowest, "all reach and follow": follow,
                        "C4 similar to C2 (1.25x)": similar})  # fmt: skip
    return pd.DataFrame(out)


def _tri(v):
    """True, False or None (not judged) from a table cell (NaN, None, '' read as None)."""
    if v is None or (isinstance(v, float) and np.isnan(v)) or v == "":
        return None
    return bool(v) if not isinstance(v, str) else v == "True"


def _g(x: float) -> str:
    return "∞" if not np.isfinite(x) else f"{x:.3g}"


def markdown(rows: pd.DataFrame, optima: pd.DataFrame, cl: pd.DataFrame, args, wall: float) -> str:
    lines = ["# Evaluation: one question per scenario set", "",
             f"Budget: n = {args.n} candidates × S = {args.n_scenarios} tuning scenarios per "
             f"controller, validation on {args.n_validation} fresh scenarios (stream 1), seed 0, "
             f"roots in the box of configs/table1.toml; {wall:.0f} s on the shared 2-core machine "
             "(nice). Cost: eq. (25) on each set's window; `common`: from the sample where the "
             "last of the six tuned controllers reached (the Table 1 gains are judged on it too). Made by `scripts/evaluation.py`.", ""]  # fmt: skip
    for s, g in rows.groupby("set", sort=False):
        fams = [f for f in dict.fromkeys(g.family) if f != "all"]
        win = g.window.iloc[0]
        lines += [f"## `{s}` (window `{win}`)", "",
                  "Median / CVaR_0.9 of the window's cost per family (∞: some run never reached or "
                  "diverged; *unpassable* families never enter the objective).", "",
                  "| controller | gains | " + " | ".join(f + (" *(unpassable)*" if g[g.family == f].unpassable.iloc[0] else "") for f in fams) + " | all | common (all) | reversing | never finite |",
                  "|---|---|" + "---|" * (len(fams) + 4)]  # fmt: skip
        for (ctrl, gains), h in g.groupby(["controller", "gains"], sort=False):
            cells = [
                f"{_g(_by(h, gains, ctrl, f, 'median'))} / {_g(_by(h, gains, ctrl, f, 'cvar0.9'))}"
                for f in fams + ["all"]
            ]
            al = h[h.family == "all"].iloc[0]
            cells.append(f"{_g(al.median_common)} / {_g(al['cvar0.9_common'])}")
            cells.append(f"{al.reversing_share:.3f}")
            cells.append(str(int(al.infinite)))
            lines.append(f"| {ctrl} | {gains} | " + " | ".join(cells) + " |")
        o = optima[optima.set == s]
        lines += ["", "Tuned optima (in-sample objective, margin: worst objective in the ±0.5 % ball):", "",
                  "| controller | feasible | objective | gains | worst in ball | cliff in ball |", "|---|---|---|---|---|---|"]  # fmt: skip
        for _, r in o[o.gains == "robust"].iterrows():
            lines.append(f"| {r.controller} | {int(r.feasible)}/{args.n} | {_g(r.objective)} | {r.gain_values} | "
                         f"{_g(r.worst_in_ball)} | {'**yes**' if r.cliff_in_ball else 'no'} |")  # fmt: skip
        c = cl[cl.set == s]
        lines += ["", "Claims by validation median (per family):", "",
                  "| family | gains | p=0 | p=1 | p=2 | cost falls with p | C3 lowest | all reach and follow | C4 ≈ C2 |",
                  "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for _, r in c.iterrows():
            yn = {True: "holds", False: "fails", None: "—"}
            lines.append(f"| {r.family} | {r.gains} | {_g(r['median p=0'])} | {_g(r['median p=1'])} | {_g(r['median p=2'])} | "
                         f"{yn[bool(r['cost falls with p'])]} | {yn[bool(r['C3 lowest (of the LI)'])]} | "
                         f"{yn[_tri(r['all reach and follow'])]} | {yn[_tri(r['C4 similar to C2 (1.25x)'])]} |")  # fmt: skip
        lines.append("")
    return "\n".join(lines)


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
        rows = pd.read_csv(args.out / "evaluation.csv", keep_default_na=False, na_values=[""])
        optima = pd.read_csv(args.out / "optima.csv")
        rows["unpassable"] = rows["unpassable"].astype(str) == "True"
        cl = claims(rows)
        cl.to_csv(args.out / "claims.csv", index=False, float_format="%.6g")
        wall = (
            float((args.out / "wall_s.txt").read_text())
            if (args.out / "wall_s.txt").exists()
            else 0.0
        )
        (args.out / "summary.md").write_text(markdown(rows, optima, cl, args, wall))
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
    cl = claims(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    rows.to_csv(args.out / "evaluation.csv", index=False, float_format="%.6g")
    optima.to_csv(args.out / "optima.csv", index=False, float_format="%.6g")
    cl.to_csv(args.out / "claims.csv", index=False, float_format="%.6g")
    wall = time.perf_counter() - t0
    (args.out / "wall_s.txt").write_text(f"{wall:.0f}\n")
    (args.out / "summary.md").write_text(markdown(rows, optima, cl, args, wall))


if __name__ == "__main__":
    main()
