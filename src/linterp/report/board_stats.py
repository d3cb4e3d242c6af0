"""The leaderboard's tables: one row per controller and scope, and the paired tests.

Reads a benchmark's ``matrix`` (one row per controller, test set, plant and scenario) and
its ``tuning`` table (one row per controller); :func:`leaderboard_table` gives, per test
set, plant and scope (each scenario family, and ``all``), the cost distribution, the
failures with their Clopper–Pearson bounds, the metrics beside the cost and the tuning
facts; :func:`pairwise_table` gives every pair's Wilcoxon test with Holm's correction.
A failure is a run whose cost is not finite or whose status is ``diverged`` or
``never_reached``: it enters every statistic as a cost of +inf. docs/leaderboard.md.
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError
from ..tuning.objectives import cvar
from ..tuning.paired import holm, paired_test
from ..tuning.statistics import clopper_pearson, exceedance_bound

__all__ = [
    "BOARD_COLUMNS",
    "MATRIX_COLUMNS",
    "PAIR_COLUMNS",
    "TUNING_COLUMNS",
    "check_matrix",
    "add_win_counts",
    "leaderboard_table",
    "pairwise_table",
    "scopes",
]

MATRIX_COLUMNS = ("controller", "label", "test_set", "plant", "scenario", "family", "cost",
                  "status", "reversing_share", "effort", "time_to_reach")  # fmt: skip
TUNING_COLUMNS = ("gains", "objective", "objective_value", "margin_worst", "margin_cliff",
                  "margin_distance", "tune_wall_s")  # fmt: skip
BOARD_COLUMNS = ("test_set", "plant", "family", "rank", "controller", "label", "n", "median",
                 "p95", "cvar90", "failures", "failure_rate", "failure_low", "failure_high",
                 "failure_upper", "diverged", "never_reached", "reversing_share",
                 "time_to_reach", "effort")  # fmt: skip
WIN_COLUMNS = ("wins", "ties", "losses")
PAIR_COLUMNS = ("test_set", "plant", "family", "a", "b", "n", "n_nonzero", "a_better",
                "b_better", "statistic", "p", "p_holm", "effect", "verdict")  # fmt: skip
GROUP = ["test_set", "plant"]


def check_matrix(matrix) -> None:
    """One ``error:`` naming what is missing: a column, any row, or a scenario some
    controller did not run (the design must be paired)."""
    missing = [c for c in MATRIX_COLUMNS if c not in matrix.columns]
    if missing:
        raise LinterpError(f"matrix lacks the columns {', '.join(missing)}", param="matrix")
    if len(matrix) == 0:
        raise LinterpError("matrix has no rows", param="matrix")
    for key, part in matrix.groupby(GROUP, sort=True):
        counts = part.groupby("controller")["scenario"].nunique()
        sizes = part.groupby("controller").size()
        n_all = part["scenario"].nunique()
        bad = sorted(set(counts.index[counts != n_all]) | set(sizes.index[sizes != n_all]))
        if bad:
            raise LinterpError(
                f"matrix is not paired on test set {key[0]!r}, plant {key[1]!r}: "
                f"{', '.join(bad)} do not run each of its {n_all} scenarios exactly once",
                param="matrix",
            )


def failed_cost(part) -> np.ndarray:
    """The cost of each row with every failure (non-finite cost, diverged, never
    reached) as +inf."""
    cost = part["cost"].to_numpy(dtype=float)
    status = part["status"].astype(str).to_numpy()
    bad = ~np.isfinite(cost) | np.isin(status, ("diverged", "never_reached"))
    return np.where(bad, np.inf, cost)


def _higher(c: np.ndarray, q: float) -> float:
    """The q-quantile as an observed cost (numpy's "higher"): ∞ once failures reach it."""
    return float(np.quantile(c, q, method="higher")) if c.size else float("nan")


def _mean_finite(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else float("nan")


def summary(part, confidence: float) -> dict:
    """The statistics of one controller on one scope (module docstring)."""
    c = failed_cost(part)
    n, k = int(c.size), int((~np.isfinite(c)).sum())
    low, high = clopper_pearson(k, n, confidence)
    status = part["status"].astype(str).to_numpy()
    ttr = part["time_to_reach"].to_numpy(dtype=float)
    effort = part["effort"].to_numpy(dtype=float)[np.isfinite(c)]
    effort = effort[np.isfinite(effort)]
    return {
        "n": n, "median": _higher(c, 0.5), "p95": _higher(c, 0.95),
        "cvar90": float(cvar(c, 0.9)), "failures": k, "failure_rate": k / n,
        "failure_low": low, "failure_high": high,
        "failure_upper": exceedance_bound(k, n, confidence),
        "diverged": int((status == "diverged").sum()),
        "never_reached": int((status == "never_reached").sum()),
        "reversing_share": _mean_finite(part["reversing_share"].to_numpy(dtype=float)),
        "time_to_reach": _higher(np.where(np.isfinite(ttr), ttr, np.inf), 0.5),
        "effort": float(np.median(effort)) if effort.size else float("nan"),
    }  # fmt: skip


def scopes(part) -> list[str]:
    """The scenario families of one test set in order of appearance, then ``all``."""
    return [*dict.fromkeys(str(f) for f in part["family"]), "all"]


def _ranks(rows: list[dict]) -> None:
    """Rank 1 = the lowest (median, CVaR_0.9, failure rate); equal keys share a rank."""
    keys = [(r["median"], r["cvar90"], r["failure_rate"]) for r in rows]
    for r, key in zip(rows, keys, strict=True):
        r["rank"] = 1 + sum(other < key for other in keys)


def _tuning_facts(tuning) -> dict[str, dict]:
    if len(tuning) and "controller" not in tuning.columns:
        raise LinterpError("tuning lacks the column controller", param="tuning")
    out = {}
    for rec in tuning.to_dict("records"):
        out[str(rec["controller"])] = {c: rec.get(c, float("nan")) for c in TUNING_COLUMNS}
    return out


def leaderboard_table(matrix, tuning, confidence: float = 0.95):
    """One row per (test set, plant, scope, controller): :data:`BOARD_COLUMNS`, then the
    tuning facts (:data:`TUNING_COLUMNS`; NaN for a controller the tuning table lacks)."""
    import pandas as pd

    check_matrix(matrix)
    facts = _tuning_facts(tuning)
    blank = dict.fromkeys(TUNING_COLUMNS, float("nan"))
    rows = []
    for (ts, plant), part in matrix.groupby(GROUP, sort=True):
        for scope in scopes(part):
            sub = part if scope == "all" else part[part["family"].astype(str) == scope]
            block = []
            for ctrl, one in sub.groupby("controller", sort=True):
                head = {"test_set": ts, "plant": plant, "family": scope, "controller": ctrl,
                        "label": str(one["label"].iloc[0])}  # fmt: skip
                block.append({**head, **summary(one, confidence)})
            _ranks(block)
            block.sort(key=lambda r: (r["rank"], r["controller"]))
            rows += [{**r, **facts.get(r["controller"], blank)} for r in block]
    return pd.DataFrame(rows, columns=[*BOARD_COLUMNS, *TUNING_COLUMNS])


def _board_order(part) -> list[str]:
    """The controllers of one test set and plant in the order of their rank on all
    families (median, CVaR_0.9, failure rate; then the id)."""
    keys = {}
    for ctrl, one in part.groupby("controller", sort=True):
        c = failed_cost(one)
        keys[str(ctrl)] = (_higher(c, 0.5), float(cvar(c, 0.9)), float(np.mean(~np.isfinite(c))))
    return sorted(keys, key=lambda k: (*keys[k], k))


def _paired_costs(part, order: list[str]) -> np.ndarray:
    """The costs, shape (controllers in ``order``, scenarios), the scenarios in one order
    for all (failures as +inf)."""
    part = part.sort_values(["controller", "scenario"], kind="stable")
    costs = failed_cost(part).reshape(part["controller"].nunique(), -1)
    ids = sorted(part["controller"].astype(str).unique())
    return costs[[ids.index(name) for name in order]]


def _verdict(row: dict, alpha: float) -> str:
    if row["p_holm"] < alpha and row["effect"] != 0:
        return row["a"] if row["effect"] > 0 else row["b"]
    return "indistinguishable"


def _pairs_of(names, costs, head: dict, alpha: float) -> list[dict]:
    """Every pair's test within one Holm family (one test set, plant and scope)."""
    rows = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            rows.append({**head, "a": names[i], "b": names[j], **paired_test(costs[i], costs[j])})
    if rows:
        for r, q in zip(rows, holm(np.array([r["p"] for r in rows])), strict=True):
            r["p_holm"] = float(q)
            r["verdict"] = _verdict(r, alpha)
    return rows


def pairwise_table(matrix, alpha: float = 0.05, min_pairs: int = 6):
    """Every pair of controllers per test set, plant and scope (``all``, and each family
    with at least ``min_pairs`` scenarios): :data:`PAIR_COLUMNS`, ``a`` ranked above ``b``
    on all families. Holm's correction runs
    over the pairs of one (test set, plant, scope); ``verdict`` names the better
    controller where the adjusted p is below ``alpha``, else ``indistinguishable``."""
    import pandas as pd

    check_matrix(matrix)
    rows = []
    for (ts, plant), part in matrix.groupby(GROUP, sort=True):
        names = _board_order(part)
        for scope in scopes(part):
            sub = part if scope == "all" else part[part["family"].astype(str) == scope]
            if scope != "all" and sub["scenario"].nunique() < min_pairs:
                continue
            costs = _paired_costs(sub, names)
            head = {"test_set": ts, "plant": plant, "family": scope}
            rows += _pairs_of(names, costs, head, alpha)
    return pd.DataFrame(rows, columns=list(PAIR_COLUMNS))


def add_win_counts(board, pairs):
    """``board`` with :data:`WIN_COLUMNS`: per row, how many other controllers of its test
    set, plant and scope it beats, cannot be told apart from, and loses to (the paired
    verdicts); -1 in all three where the scope had no paired tests (too few scenarios)."""
    counts: dict[tuple, list[int]] = {}
    for r in pairs.itertuples():
        for me in (r.a, r.b):
            c = counts.setdefault((r.test_set, r.plant, r.family, me), [0, 0, 0])
            if r.verdict == "indistinguishable":
                c[1] += 1
            else:
                c[0 if r.verdict == me else 2] += 1
    keys = zip(board["test_set"], board["plant"], board["family"], board["controller"],
               strict=True)  # fmt: skip
    got = np.array([counts.get(k, [-1, -1, -1]) for k in keys], dtype=np.int64).reshape(-1, 3)
    out = board.copy()
    at = list(out.columns).index("effort") + 1
    for j, col in enumerate(WIN_COLUMNS):
        out.insert(at + j, col, got[:, j])
    return out
