"""Small benchmark matrices made by hand for the leaderboard tests: the schema the
``linterp benchmark`` pipeline writes (docs/leaderboard.md), with seeded costs."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

LABELS = {"li-p1": "LI p=1", "vfo": "VFO", "kanayama": "Kanayama"}


def make_matrix(
    costs: dict,
    families: list[str],
    test_set="nominal",
    plant="analytic",
    status: dict | None = None,
    seed: int = 0,
) -> pd.DataFrame:
    """One row per (controller, scenario) from ``costs``: controller -> per-scenario cost
    (np.inf for a failure); ``families`` gives each scenario's family; ``status``
    (controller -> list) overrides the status, else inf is "diverged"."""  # fmt: skip
    rng = np.random.default_rng(seed)
    rows = []
    for ctrl, c in costs.items():
        st = (status or {}).get(ctrl)
        for s, (cost, fam) in enumerate(zip(c, families, strict=True)):
            state = st[s] if st is not None else ("ok" if np.isfinite(cost) else "diverged")
            reached = state != "never_reached"
            rows.append({
                "scenario": s, "kind": "line", "family": fam, "cost": float(cost),
                "cost_window": float(cost), "status": state, "controller": ctrl,
                "label": LABELS.get(ctrl, ctrl), "test_set": test_set, "plant": plant,
                "reversing_share": float(rng.uniform(0, 0.2)),
                "effort": float(rng.uniform(1, 3)) if state == "ok" else np.nan,
                "time_to_reach": float(rng.uniform(0.5, 4)) if reached else np.nan,
                "reached_at": 10 if reached else -1,
                "diverged_at": 5 if state == "diverged" else -1,
            })  # fmt: skip
    df = pd.DataFrame(rows)
    return df.sort_values(["test_set", "plant", "controller", "scenario"]).reset_index(drop=True)


def make_tuning(controllers) -> pd.DataFrame:
    rows = []
    for i, ctrl in enumerate(controllers):
        rows.append({
            "controller": ctrl, "label": LABELS.get(ctrl, ctrl), "family": ctrl, "p": 1,
            "antiwindup": False, "gains": json.dumps({"k": 0.5 + 0.1 * i}),
            "objective": "cvar:0.9", "objective_value": 0.01 * (i + 1),
            "margin_worst": 0.02 * (i + 1), "margin_cliff": i == 2,
            "margin_distance": json.dumps({"k": 0.1 * (i + 1)}), "feasible": 40,
            "n_candidates": 48, "tune_wall_s": 3.5 * (i + 1),
        })  # fmt: skip
    return pd.DataFrame(rows)


def hand_matrix() -> tuple[pd.DataFrame, pd.DataFrame]:
    """3 controllers × 16 scenarios (8 in family "line", 8 in "turn"): li-p1 best,
    vfo close behind, kanayama worst with two failures (one never reached)."""
    rng = np.random.default_rng(7)
    base = rng.uniform(0.01, 0.1, 16)
    costs = {
        "li-p1": base,
        "vfo": base * rng.uniform(1.0, 1.3, 16) + 0.001,
        "kanayama": base * 4.0 + rng.uniform(0, 0.01, 16),
    }
    costs["kanayama"][[3, 12]] = np.inf
    status = {"kanayama": ["ok"] * 16}
    status["kanayama"][3] = "diverged"
    status["kanayama"][12] = "never_reached"
    fams = ["line"] * 8 + ["turn"] * 8
    matrix = make_matrix(costs, fams, status=status)
    return matrix, make_tuning(list(costs))


IDS = ("li-p0", "li-p1", "li-p1-conditional", "li-p2", "vfo", "kanayama", "ramsete",
       "ltvlqr", "stanley", "pursuit", "rpp")  # fmt: skip


def synthetic_matrix(
    controllers=IDS,
    families=("line", "turn", "start", "mismatch"),
    n_per_family: int = 20,
    test_sets=("nominal", "robust"),
    seed: int = 0,
) -> pd.DataFrame:
    """A seeded matrix of the benchmark's size and shape: controller i's cost is a
    common per-scenario difficulty times a lognormal factor centred on 1 + 0.15·i, and
    it fails with probability 0.02·i (every other failure never reaching)."""  # fmt: skip
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    fams = [f for f in families for _ in range(n_per_family)]
    parts = []
    for ts in test_sets:
        hard = rng.lognormal(np.log(0.05), 0.6, len(fams))
        costs, status = {}, {}
        for i, ctrl in enumerate(controllers):
            c = hard * rng.lognormal(np.log1p(0.15 * i), 0.3, len(fams))
            fail = rng.random(len(fams)) < 0.02 * i
            c[fail] = np.inf
            costs[ctrl] = c
            status[ctrl] = [("diverged" if j % 2 else "never_reached") if f else "ok"
                            for j, f in enumerate(fail)]  # fmt: skip
        parts.append(make_matrix(costs, fams, test_set=ts, status=status, seed=seed))
    return pd.concat(parts, ignore_index=True)
