"""The evaluation: each packaged question set asks one question of p = 0, 1, 2.

For a scenario set (:mod:`linterp.scenario.sets`) with its declared families and named
window (:mod:`linterp.scenario.windows`), :func:`tune_entry` tunes the LI controller of
one p (the random draws of ``linterp tune``, same seed) on S tuning scenarios with the
stratified objective of :mod:`linterp.tuning.strata` on the set's window, and gives the
margin of the optimum (:mod:`linterp.tuning.margin`) under that same objective.
:func:`validate_entries` runs every entry (tuned or given gains, e.g. Table 1's) on the
same fresh validation scenarios, and adds the common window of the comparison: per
scenario, from the sample where the last of the tuned entries reached. :func:`family_rows`
gives the per-family numbers of the tables: median and CVaR_0.9 of the window's cost
and of the common window's, runs never finite, reversing and saturated shares, time to
reach and the peak error after reach. docs/robust-tuning.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.families import family
from ..scenario.sets import VALIDATION_STREAM
from ..scenario.windows import NamedWindow, common_start, parse_window
from .margin import Margin, margin, valid_rows
from .objectives import cvar, parse_objective
from .robust import antiwindup_for_set, evaluate
from .strata import stratified_objective

__all__ = ["Entry", "tune_entry", "validate_entries", "family_rows"]


@dataclass
class Entry:
    """One controller of a comparison: its p, anti-windup, gains and where they came from."""

    label: str
    p: int
    antiwindup: str | None
    source: str  # "robust" (tuned here) or the name of the given gains
    draws: np.ndarray  # (1, d) root draws
    gains: dict = field(default_factory=dict)
    objective: float = float("nan")  # the tuning objective at the optimum (in-sample)
    feasible: int = 0  # feasible candidates of the tuning
    margin: Margin | None = None
    validation: dict = field(default_factory=dict)  # column -> (V,) array
    controller: str = "li"


def _window(sset) -> NamedWindow:
    return parse_window(sset.window)


def _objective_of(sset, p, draws, cfg, options, S, seed, obj, max_rev, controller="li"):
    """(stratified objective per draw, result) on the tuning scenarios 0..S−1."""
    res = evaluate(sset, controller, p, draws, cfg, n_scenarios=S, seed=seed,
                   window=_window(sset), options=options)  # fmt: skip
    C = res.matrix("cost_window")
    comb, _ = stratified_objective(
        C, res.labels, obj, sset.families, res.matrix("diverged_at") >= 0
    )
    ok = res.constraints_met(None, max_rev)
    return np.where(ok, comb, np.inf), res


def tune_entry(sset, cfg, p: int, antiwindup: str | None, *, n: int, n_scenarios: int,
               seed: int = 0, objective: str = "cvar:0.9", max_reversing_share=None,
               with_margin: bool = True, controller: str = "li") -> Entry:  # fmt: skip
    """The best of ``n`` random candidates (``linterp tune``'s draws) by the set's
    stratified ``objective`` on its window, and the margin of that optimum."""
    from .sampling import draw_rows
    from .spec import resolve_run

    spec = resolve_run(cfg, p, n=n, seed=seed, jobs=1, backend="sequential", controller=controller)
    options = antiwindup_for_set(sset, antiwindup)[0]
    obj = parse_objective(objective)
    draws = draw_rows(spec, 0, n)
    args = (cfg, options, n_scenarios, seed, obj, max_reversing_share, controller)
    vals, res = _objective_of(sset, p, draws, *args)
    label = controller.upper() if controller != "li" else f"p={p}"
    label += f", {antiwindup}" if antiwindup else ""
    e = Entry(label, p, antiwindup, "robust", draws[:0], feasible=int(np.isfinite(vals).sum()))
    e.controller = controller
    if not np.isfinite(vals).any():
        return e
    b = int(np.argmin(vals))
    e.draws, e.objective = draws[b : b + 1], float(vals[b])
    e.gains = {g: float(res.matrix(g)[b, 0]) for g in res.gain_columns}
    if with_margin:
        fam = family(controller)

        def cost(points):
            ok = valid_rows(fam, p, spec.Ts, points, {"v_law": spec.v_law})
            out = np.full(points.shape[0], np.inf)  # past the stability boundary: a cliff
            if ok.any():
                out[ok] = _objective_of(sset, p, points[ok], *args)[0]
            return out

        e.margin = margin(cost, e.draws[0], names=spec.draw_columns)
    return e


_COLUMNS = ("cost_window", "reached_at", "diverged_at", "reversing_share", "saturated_share",
            "peak_error")  # fmt: skip


def validate_entries(sset, cfg, entries: list[Entry], *, n_scenarios: int, seed: int = 0,
                     reach_distance: float = 0.05) -> np.ndarray:  # fmt: skip
    """Every entry on the same ``n_scenarios`` fresh scenarios (validation stream) on the
    set's window, then on the common window of the entries; fills ``entry.validation``
    and returns the scenarios' family labels."""
    window = _window(sset)
    labels = None
    for e in entries:
        if e.draws.shape[0] == 0:
            continue
        options = antiwindup_for_set(sset, e.antiwindup)[0]
        res = evaluate(sset, e.controller, e.p, e.draws, cfg, n_scenarios=n_scenarios, seed=seed,
                       stream=VALIDATION_STREAM, reach_distance=reach_distance, window=window,
                       options=options)  # fmt: skip
        e.validation = {k: res.matrix(k)[0] for k in _COLUMNS}
        e.gains = e.gains or {g: float(res.matrix(g)[0, 0]) for g in res.gain_columns}
        labels = res.labels
    done = [e for e in entries if e.validation]
    if not done:
        return np.array([])
    # the comparison is between the controllers tuned here; given gains (Table 1's) that
    # never reach would keep the common window shut for everyone
    tuned = [e for e in done if e.source == "robust"] or done
    start = common_start(np.stack([e.validation["reached_at"] for e in tuned]))
    common = NamedWindow("common")
    for e in done:
        options = antiwindup_for_set(sset, e.antiwindup)[0]
        res = evaluate(sset, e.controller, e.p, e.draws, cfg, n_scenarios=n_scenarios, seed=seed,
                       stream=VALIDATION_STREAM, reach_distance=reach_distance, window=common,
                       start_n=start, options=options)  # fmt: skip
        e.validation["cost_common"] = res.matrix("cost_window")[0]
    return labels


def _median(c: np.ndarray) -> float:
    return float(np.quantile(c, 0.5, method="higher")) if c.size else float("nan")


def family_rows(sset, entries: list[Entry], labels: np.ndarray, Ts: float) -> list[dict]:
    """Per entry and family: the table rows of the module docstring."""
    rows = []
    fams = list(dict.fromkeys(str(x) for x in labels))
    for e in entries:
        if not e.validation:
            continue
        v = e.validation
        for f in [*fams, "all"]:
            m = np.ones(labels.size, dtype=bool) if f == "all" else labels == f
            c, cc = v["cost_window"][m], v["cost_common"][m]
            reached = v["reached_at"][m]
            rows.append({
                "set": sset.name, "window": sset.window, "controller": e.label, "gains": e.source,
                "family": f, "unpassable": f in sset.families.unpassable, "n": int(m.sum()),
                "median": _median(c), "cvar0.9": float(cvar(c, 0.9)) if c.size else np.nan,
                "median_common": _median(cc), "cvar0.9_common": float(cvar(cc, 0.9)) if cc.size else np.nan,
                "infinite": int((~np.isfinite(c)).sum()), "diverged": int((v["diverged_at"][m] >= 0).sum()),
                "reversing_share": float(v["reversing_share"][m].mean()),
                "saturated_share": float(v["saturated_share"][m].mean()),
                "time_to_reach_median": _median(np.where(reached >= 0, reached * Ts, np.inf)),
                "peak_error_median": _median(v["peak_error"][m]),
            })  # fmt: skip
    return rows
