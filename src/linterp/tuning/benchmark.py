"""The benchmark's controllers, steps and tables: every controller tuned the same way, then
validated on the same fresh scenarios of each test set (a paired design).

A benchmark entry is one controller of the comparison: a family of
:data:`~linterp.core.families.FAMILIES` (a user's own family once it is registered
there), its p and, for LI, its anti-windup. The LI controller enters with p = 0, 1, 2
(eqs. 26–27) without anti-windup and, for p >= 1, with the conditional-integration
anti-windup; p = 0 has no integrator (its law is eq. 18 with the sum of eq. 21 empty), so
anti-windup would change nothing and ``li-p0-…`` is refused. The other families have no
integrators and enter with p = 0.

This module decides the ids and labels, the steps of a run and how the per-step tables
become ``matrix.parquet`` and ``tuning.parquet`` (docs/benchmark.md); the tuning and the
validation themselves are :func:`linterp.api.robust_tune` and :func:`linterp.api.validate`.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass

import numpy as np

from ..core.families import FAMILIES
from ..errors import LinterpError

__all__ = [
    "DEFAULT_ANTIWINDUP",
    "Entry",
    "MATRIX_SORT",
    "default_entries",
    "matrix_rows",
    "parse_entries",
    "pick_row",
    "step_name",
    "tuning_row",
]

DEFAULT_ANTIWINDUP = "conditional"
MATRIX_SORT = ["test_set", "plant", "controller", "scenario"]
_FIELD_TRACKERS = ("vfo", "kanayama", "ramsete", "ltvlqr", "stanley", "pursuit", "rpp", "ltvmpc")
_LABELS = {
    "vfo": "VFO",
    "kanayama": "Kanayama",
    "ramsete": "RAMSETE",
    "ltvlqr": "LTV-LQR",
    "stanley": "Stanley",
    "pursuit": "Pure pursuit",
    "rpp": "RPP",
    "ltvmpc": "LTV-MPC",
}
_LI = re.compile(r"^li-p(\d+)(?:-(.+))?$")


@dataclass(frozen=True)
class Entry:
    """One controller of the benchmark: its stable id, display label, family, p, anti-windup."""

    id: str
    label: str
    family: str
    p: int
    antiwindup: str | None = None

    def spec(self) -> dict:
        return {"id": self.id, "family": self.family, "p": self.p, "antiwindup": self.antiwindup}


def _li(p: int, antiwindup: str | None) -> Entry:
    if antiwindup is None:
        return Entry(f"li-p{p}", f"LI p={p}", "li", p)
    return Entry(f"li-p{p}-{antiwindup}", f"LI p={p} ({antiwindup})", "li", p, antiwindup)


def default_entries() -> list[Entry]:
    """LI p = 0, 1, 2; LI p = 1, 2 with anti-windup; VFO, Kanayama and the field trackers."""
    li = [_li(p, None) for p in (0, 1, 2)] + [_li(p, DEFAULT_ANTIWINDUP) for p in (1, 2)]
    return li + [Entry(f, _LABELS[f], f, 0) for f in _FIELD_TRACKERS]


def _one(text: str) -> Entry:
    m = _LI.match(text)
    if m:
        p, aw = int(m.group(1)), m.group(2)
        if aw is not None and aw.lower() == "none":
            aw = None
        if p == 0 and aw is not None:
            raise LinterpError(
                f"controllers: {text!r}: li-p0 has no integrator, so anti-windup changes "
                "nothing; anti-windup applies to li-p1 and above",
                param="controllers",
            )
        return _li(p, aw)
    if text == "li":
        raise LinterpError(
            "controllers: give LI as li-pP or li-pP-ANTIWINDUP (e.g. li-p1, li-p2-conditional)",
            param="controllers",
        )
    if text in FAMILIES:
        fam = FAMILIES[text]
        return Entry(text, _LABELS.get(text, fam.name), text, 0)
    raise LinterpError(
        f"controllers must be 'all' or ids among li-pP[-ANTIWINDUP], {', '.join(FAMILIES)} "
        f"(registered families included); got {text!r}",
        param="controllers",
    )


def parse_entries(text: str | None) -> list[Entry]:
    """``None`` or ``"all"``: :func:`default_entries`; else comma-separated ids, each once."""
    if text is None or text.strip() == "all":
        return default_entries()
    items = [t.strip() for t in text.split(",")]
    if not items or any(not t for t in items):
        raise LinterpError(
            f"controllers must be a comma-separated list of ids; got {text!r}",
            param="controllers",
        )
    entries = [_one(t) for t in items]
    ids = [e.id for e in entries]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise LinterpError(f"controllers: {dup[0]!r} is given twice", param="controllers")
    return entries


def step_name(*parts: str) -> str:
    """A step's file-name-safe name: ``tune-li-p1``, ``validate-li-p1-approach-analytic``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", "-".join(parts))


def pick_row(candidates) -> int:
    """The row of the candidate the benchmark validates: the best by the objective; when
    no candidate is feasible (every objective +inf), the one with the fewest scenarios
    diverged or never reached, then the lowest median cost, then the first. Such an
    entry is validated all the same, and ``tuning.parquet`` says feasible = 0."""
    obj = candidates["objective"].to_numpy(dtype=float)
    if np.isfinite(obj).any():
        return int(np.argmin(obj))
    bad = (candidates["n_diverged"] + candidates["n_unreached"]).to_numpy()
    median = candidates["quantile:0.5"].to_numpy(dtype=float)
    return int(np.lexsort((np.arange(len(obj)), median, bad))[0])


def tuning_row(entry: Entry, candidates, meta: dict, margin, wall_s: float) -> dict:
    """``tuning.parquet``'s row of one entry: its validated candidate's gains and objective
    (:func:`pick_row`), the feasible count, its margin (:mod:`linterp.tuning.margin`) and
    the tuning's wall time."""
    obj = candidates["objective"].to_numpy(dtype=float)
    finite = np.isfinite(obj)
    b = pick_row(candidates)
    gains = {g: float(candidates[g].iloc[b]) for g in meta["gain_columns"]}
    m = margin or {}
    return {
        "controller": entry.id,
        "label": entry.label,
        "family": entry.family,
        "p": entry.p,
        "antiwindup": entry.antiwindup or "none",
        "gains": json.dumps(gains, sort_keys=True),
        "objective": meta["objective"],
        "objective_value": float(obj[b]),
        "margin_worst": float(m.get("worst", np.nan)),
        "margin_cliff": bool(m.get("cliff", False)),
        "margin_distance": json.dumps(m.get("distance", {}), sort_keys=True),
        "feasible": int(finite.sum()),
        "n_candidates": len(obj),
        "tune_wall_s": float(wall_s),
    }


def matrix_rows(table, entry: Entry, test_set: str, plant: str, cost: str, Ts: float):
    """One validation table (:func:`~linterp.tuning.validation.validate_gains`) with the
    matrix's columns: controller, label, test set, plant, the per-scenario cost (+inf
    unless the run is ok) and the time to reach in seconds (NaN: never reached)."""
    from .objectives import cost_column

    df = table.copy()
    df.insert(0, "controller", entry.id)
    df.insert(1, "label", entry.label)
    df.insert(2, "test_set", test_set)
    df.insert(3, "plant", plant)
    col = df[cost_column(cost)].to_numpy(dtype=float)
    df["cost"] = np.where(df["status"].to_numpy() == "ok", col, np.inf)
    reached = df["reached_at"].to_numpy(dtype=float)
    df["time_to_reach"] = np.where(reached >= 0, reached * Ts, np.nan)
    return df


def margin_of(sset, spec, evaluator: dict, point, steps) -> dict:
    """The margin (:func:`~linterp.tuning.margin.margin`) of a tuned optimum under its
    own robust objective on the tuning scenarios; a step past the family's stability
    boundary, or a candidate no scenario passes, is a cliff (cost +inf)."""
    from .margin import margin, valid_rows
    from .search import SetEvaluator

    keys = ("n_scenarios", "objective", "cost", "reach_distance", "options", "window",
            "max_saturated_share", "max_reversing_share")  # fmt: skip
    ev = SetEvaluator(sset, spec, **{k: evaluator[k] for k in keys if k in evaluator})

    def cost(points):
        ok = valid_rows(spec.family, spec.p, spec.Ts, points, spec.options)
        out = np.full(points.shape[0], np.inf)
        if ok.any():
            out[ok] = ev(points[ok])["cost"]
        return out

    # a benchmark probes every controller: the ball is capped at 81 points (3^4, so every
    # family of up to four gains gets the whole grid)
    m = margin(cost, point, names=spec.draw_columns, steps=steps, max_ball_points=81, seed=0)
    # NaN: no cliff within the probed steps on either side of that axis
    dist = {k: float(min(v)) if np.isfinite(min(v)) else np.nan for k, v in m.distance.items()}
    return {"worst": m.worst_in_ball, "cliff": m.flagged, "distance": dist}
