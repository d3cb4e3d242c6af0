"""Search methods against the paper's random search, on budget (docs/optimisers.md).

For every case and method, ``--seeds`` independent searches (seeds 0..S−1). The target
of seed s is the best cost random search finds with 1000 draws at seed s (on a scenario
set the seed draws the scenarios too); a search at seed s *reaches* it when its best cost
is within 1 % of it (≤ 1.01 × target).
Reported per method: the median number of simulations used to reach it (a seed that
never does counts as +inf, so a median above the budget reads "not reached"), the
number of seeds that did not reach it, and the median final best cost.

Cases: Table 1 (one scenario, cost C^Φ) for p = 0, 1, 2; the ``robust`` scenario set
(S scenarios per candidate, objective cvar:0.9 of the reach cost) for LI p = 2 and for
Kanayama. Writes the histories (one Parquet file), a Markdown table and the convergence
figures into ``--out``.

    PYTHONPATH=src python benchmarks/bench_tuning.py --out benchmarks/results/tuning
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from linterp.io.results import write_frame
from linterp.report.convergence import plot_convergence, sims_to_reach
from linterp.scenario.config import load_config
from linterp.scenario.sets import load_scenario_set
from linterp.tuning.search import history_columns, search_set, search_single
from linterp.tuning.spec import resolve_run

METHODS = ("random", "sobol", "cmaes", "tpe")


def _one(case: dict, method: str, seed: int, budget: int, jobs: int) -> pd.DataFrame:
    cfg = load_config()
    spec = resolve_run(cfg, case["p"], seed=seed, controller=case["controller"], jobs=jobs)
    if case["set"] is None:
        res, trace = search_single(spec, method, budget)
        S, gains = 1, res.param_columns
    else:
        sset = load_scenario_set(case["set"])
        res, trace = search_set(sset, spec, method, budget, n_scenarios=case["S"],
                                objective="cvar:0.9", cost="reach")  # fmt: skip
        S, gains = case["S"], res.gain_columns
    cols = history_columns(trace, spec.draw_columns, seed=seed, sims_per_candidate=S,
                           gain_columns=gains)  # fmt: skip
    df = pd.DataFrame(cols)
    df["case"], df["controller"], df["p"] = case["name"], spec.controller, spec.p
    return df


def _merge_runs(hist: pd.DataFrame, runs: Path, cases, methods) -> pd.DataFrame:
    """Save this run under ``runs``; return every saved run, a later one replacing the
    (case, controller, p, method) groups it holds."""
    runs.mkdir(parents=True, exist_ok=True)
    if hist.empty:  # --methods none: merge only
        cases, methods = [], ["merge"]
    tag = (
        "_".join(f"{c['name']}-{c['controller']}-p{c['p']}" for c in cases)
        + "_"
        + "-".join(methods)
    )
    if not hist.empty:
        n = len(list(runs.glob("*.parquet")))
        write_frame(hist, {"cases": tag}, runs / f"{n:02d}_{tag}.parquet")
    key = ["case", "controller", "p", "method"]
    merged = None
    for f in sorted(runs.glob("*.parquet")):
        df = pd.read_parquet(f)
        if merged is not None:
            keep = ~merged.set_index(key).index.isin(df.set_index(key).index.unique())
            merged = pd.concat([merged[keep], df], ignore_index=True)
        else:
            merged = df
    return merged


def _summary(hist: pd.DataFrame, random_budget: int) -> list[dict]:
    """Per case and method: simulations to reach 1.01 × the target, seed by seed. The
    target of seed s is the best cost random search finds with ``random_budget`` draws
    at seed s: on a scenario set the seed also draws the S scenarios, so each seed is its
    own objective and a method is compared with random search on the same scenarios."""
    rows = []
    for (case, ctrl, p), g in hist.groupby(["case", "controller", "p"], sort=False):
        rnd = g[(g["method"] == "random") & (g["candidate"] == random_budget - 1)]
        targets = dict(zip(rnd["seed"], rnd["best_so_far"], strict=True))
        for method in METHODS:
            h = g[g["method"] == method]
            if h.empty:
                continue
            reach = np.array([
                sims_to_reach(hs, 1.01 * targets[seed]).get(seed, np.nan)
                if np.isfinite(targets[seed]) else np.nan
                for seed, hs in h.groupby("seed")
            ])  # fmt: skip
            finals = h.groupby("seed")["best_so_far"].min().to_numpy()
            seeds = sorted(set(h["seed"]))
            no_target = [s for s in seeds if not np.isfinite(targets[s])]
            # a seed where random search found nothing feasible has no target: such a
            # seed counts as reached by a method that did find a feasible candidate
            found = {s: bool(np.isfinite(h[h["seed"] == s]["best_so_far"].min())) for s in seeds}
            reach = np.array(
                [np.nan if s in no_target else r for s, r in zip(seeds, reach, strict=True)]
            )
            has = np.array([s not in no_target for s in seeds])  # the median is over these
            med = float(np.median(np.where(np.isnan(reach[has]), np.inf, reach[has])))
            rows.append({
                "case": case, "controller": ctrl, "p": int(p), "method": method,
                "target": float(np.median(list(targets.values()))),
                "budget_sims": int(h["n_sims"].max()),
                "median_sims_to_1pct": med,
                "not_reached": int(np.isnan(reach).sum()) - len(no_target),
                "no_target": len(no_target),
                "feasible_where_random_found_none": sum(found[s] for s in no_target),
                "seeds": int(has.sum()), "median_final_best": float(np.median(finals)),
                "sims_to_1pct": [None if np.isnan(v) else int(v) for v in reach],
            })  # fmt: skip
    return rows


def _markdown(rows: list[dict]) -> str:
    lines = [
        "| case | controller | p | method | median target | budget (sims) | median sims to ≤ 1.01·target "
        "| seeds not reaching it | seeds without a target | median final best |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        med = r["median_sims_to_1pct"]
        med = "not reached" if not np.isfinite(med) else f"{med:.0f}"
        lines.append(
            f"| {r['case']} | {r['controller']} | {r['p']} | {r['method']} | {r['target']:.5g} "
            f"| {r['budget_sims']} | {med} | {r['not_reached']}/{r['seeds']} "
            f"| {r['no_target']} ({r['feasible_where_random_found_none']} found feasible) "
            f"| {r['median_final_best']:.5g} |"
        )
    return "\n".join(lines) + "\n"


CASES = [
    {"name": "table1", "set": None, "S": 1, "controller": "li", "p": 0},
    {"name": "table1", "set": None, "S": 1, "controller": "li", "p": 1},
    {"name": "table1", "set": None, "S": 1, "controller": "li", "p": 2},
    {"name": "robust", "set": "robust-v1", "S": 32, "controller": "li", "p": 2},
    {"name": "robust", "set": "robust-v1", "S": 32, "controller": "kanayama", "p": 0},
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("benchmarks/results/tuning"))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--budget", type=int, default=1000, help="random's draws (the target)")
    ap.add_argument("--search-budget", type=int, default=300,
                    help="candidates of sobol, cmaes and tpe on the scenario set")  # fmt: skip
    ap.add_argument("--cases", default="all", help="comma-separated indices into CASES")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
    ap.add_argument("--runs", type=Path, default=None,
                    help="write this run's histories here, then merge every *.parquet of "
                    "this directory (later files replace a case's method) into --out")  # fmt: skip
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    cases = CASES if a.cases == "all" else [CASES[int(i)] for i in a.cases.split(",")]
    methods = [m for m in METHODS if m in a.methods.split(",")]
    parts, t0 = [], time.perf_counter()
    for case in cases:
        for method in methods:
            single = case["set"] is None and method != "tpe"
            budget = a.budget if method == "random" or single else a.search_budget
            t = time.perf_counter()
            for seed in range(a.seeds):
                parts.append(_one(case, method, seed, budget, a.jobs))
            print(f"{case['name']} {case['controller']} p={case['p']} {method}: {a.seeds} seeds "
                  f"× {budget} candidates in {time.perf_counter() - t:.1f} s", flush=True)  # fmt: skip
    hist = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    if a.runs is not None:
        hist = _merge_runs(hist, a.runs, cases, methods)
    rows = _summary(hist, a.budget)
    meta = {"seeds": a.seeds, "budget": a.budget, "search_budget": a.search_budget,
            "wall_time_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    write_frame(hist, meta, a.out / "history.parquet")
    (a.out / "summary.json").write_text(json.dumps(rows, indent=1) + "\n")
    (a.out / "summary.md").write_text(_markdown(rows))
    targets = {(r["case"], r["controller"], r["p"]): 1.01 * r["target"] for r in rows}
    for name in dict.fromkeys(hist["case"]):
        plot_convergence(hist[hist["case"] == name], a.out / f"convergence_{name}.png",
                         f"{name}: best cost against simulations used, {a.seeds} seeds",
                         targets)  # fmt: skip
    print(_markdown(rows))


if __name__ == "__main__":
    main()
