"""The evaluation in the report: the numbers per question set and family, the margins of
the optima, and the paper's claims judged per question and family.

:func:`evaluation_section` is the part of ``linterp report`` that shows it. It reads
``RESULTS/evaluation/`` when present (``evaluation.csv`` and ``optima.csv`` of
``scripts/evaluation.py``, ``margins.csv`` of ``scripts/evaluation_margins.py``) and
computes the cheap part itself: the margin (:mod:`linterp.tuning.margin`) of each Table 1
optimum it reports, on the Table 1 scenario of eq. (25) that its tune file records (a few
hundred short runs, well under a second). The claims are judged here from the per-family
validation medians that ``evaluation.csv`` holds, never read from a verdict file;
``scripts/evaluation.py`` writes its ``claims.csv`` and ``summary.md`` with the same
functions. docs/robust-tuning.md.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from .markdown import cell

__all__ = [
    "CLAIMS",
    "evaluation_lines",
    "evaluation_section",
    "judge_claims",
    "margin_lines",
    "read_evaluation",
    "table1_margins",
]

# the paper's claims (Sec. 4.1, Sec. 5) as claims.csv names its columns
CLAIMS = (
    "cost falls with p",
    "C3 lowest (of the LI)",
    "all reach and follow",
    "C4 similar to C2 (1.25x)",
)
# the gain sets a claim is judged for: (gains column, suffix of the p >= 1 labels)
GAIN_SETS = (("Table 1", ""), ("robust", ""), ("robust", ", conditional"))
FOLLOW_PEAK = 0.1  # m: "follow" = median peak error after reach at most this
SIMILAR = 1.25  # "similar": the larger median at most this times the smaller
_YN = {True: "holds", False: "fails", None: "—"}


def read_evaluation(directory: str | Path):
    """``(rows, optima)`` DataFrames of ``directory``'s evaluation.csv and optima.csv, or
    ``None`` when there is no evaluation.csv (optima: ``None`` when absent)."""
    d = Path(directory)
    if not (d / "evaluation.csv").is_file():
        return None
    rows = _read_csv(d / "evaluation.csv", _ROW_COLUMNS, keep_default_na=False, na_values=[""])
    rows["unpassable"] = rows["unpassable"].astype(str) == "True"
    f = d / "optima.csv"
    optima = _read_csv(f, _OPTIMA_COLUMNS) if f.is_file() else None
    return rows, optima


_ROW_COLUMNS = ("set", "window", "controller", "gains", "family", "unpassable", "median",
                "cvar0.9", "median_common", "cvar0.9_common", "infinite", "reversing_share",
                "peak_error_median")  # fmt: skip
_OPTIMA_COLUMNS = ("set", "controller", "gains", "feasible", "objective", "gain_values",
                   "worst_in_ball", "cliff_in_ball")  # fmt: skip


def _read_csv(path: Path, columns: tuple, **kw):
    """A table of the evaluation, refused in one line if it cannot be read or lacks a column."""
    import pandas as pd

    from ..errors import LinterpError

    try:
        df = pd.read_csv(path, **kw)
    except (OSError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as exc:
        raise LinterpError(f"evaluation table '{path}' cannot be read: {exc}") from None
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise LinterpError(f"evaluation table '{path}' has no column {missing[0]!r}")
    return df


def _by(rows, gains: str, ctrl: str, fam: str, col: str) -> float:
    hit = rows[(rows.gains == gains) & (rows.controller == ctrl) & (rows.family == fam)]
    return float(hit[col].iloc[0]) if len(hit) else float("nan")


def _judged(g, fam: str, gains: str, aw: str) -> dict:
    """The four claims for one family of one set and one gain set, by validation median."""
    lbl = [f"p={p}" + (aw if p else "") for p in (0, 1, 2)]
    med = [_by(g, gains, c, fam, "median") for c in lbl]
    falls = bool(med[0] > med[1] > med[2])
    lowest = bool(np.isfinite(med[2]) and med[2] <= min(med[0], med[1]))
    ctrls = lbl + (["VFO"] if gains == "robust" else [])
    sub = g[(g.gains == gains) & g.controller.isin(ctrls) & (g.family == fam)]
    follow = len(sub) >= 3 and bool(
        (sub.infinite == 0).all() and (sub.peak_error_median <= FOLLOW_PEAK).all()
    )
    if g.window.iloc[0] == "whole":  # the peak error would include the approach
        follow = None
    similar = None
    if gains == "robust":  # VFO is tuned on the set only: no Table 1 VFO in the comparison
        c2, c4 = med[1], _by(g, "robust", "VFO", fam, "median")
        similar = bool(np.isfinite(c2) and np.isfinite(c4) and max(c2, c4) <= SIMILAR * min(c2, c4))
    return {"median p=0": med[0], "median p=1": med[1], "median p=2": med[2],
            CLAIMS[0]: falls, CLAIMS[1]: lowest, CLAIMS[2]: follow, CLAIMS[3]: similar}  # fmt: skip


def judge_claims(rows):
    """The paper's claims per set, family and gain set (Table 1, robust, robust with
    conditional integration), by validation median: one row each, True / False / None
    (not judged: "follow" on a whole-run window, "C4 ≈ C2" for the Table 1 gains)."""
    import pandas as pd

    out = []
    for (s, fam), g in rows.groupby(["set", "family"], sort=False):
        for gains, aw in GAIN_SETS:
            out.append({"set": s, "family": fam, "gains": gains + aw} | _judged(g, fam, gains, aw))
    return pd.DataFrame(out)


def _tri(v):
    """True, False or None (not judged) from a table cell (NaN, None, '' read as None)."""
    if v is None or (isinstance(v, float) and np.isnan(v)) or v == "":
        return None
    return bool(v) if not isinstance(v, str) else v == "True"


def _g(x: float) -> str:
    return "∞" if not np.isfinite(x) else f"{x:.3g}"


def _family_table(g, fams: list[str]) -> list[str]:
    """Median / CVaR_0.9 per family of every controller of one set."""
    head = [f + (" *(unpassable)*" if g[g.family == f].unpassable.iloc[0] else "") for f in fams]
    lines = ["| controller | gains | " + " | ".join(head) + " | all | common (all) | reversing | never finite |",
             "|---|---|" + "---|" * (len(fams) + 4)]  # fmt: skip
    for (ctrl, gains), h in g.groupby(["controller", "gains"], sort=False):
        cells = [
            f"{_g(_by(h, gains, ctrl, f, 'median'))} / {_g(_by(h, gains, ctrl, f, 'cvar0.9'))}"
            for f in [*fams, "all"]
        ]
        al = h[h.family == "all"].iloc[0]
        cells += [f"{_g(al.median_common)} / {_g(al['cvar0.9_common'])}",
                  f"{al.reversing_share:.3f}", str(int(al.infinite))]  # fmt: skip
        lines.append(f"| {ctrl} | {gains} | " + " | ".join(cells) + " |")
    return lines


def _optima_table(o) -> list[str]:
    """The tuned optima of one set with their margins; a cliff in the ball is flagged."""
    lines = ["| controller | feasible | objective | gains | worst in ball | cliff in ball |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for _, r in o[o.gains == "robust"].iterrows():
        feas = f"{int(r.feasible)}" + (f"/{int(r.n)}" if "n" in r and np.isfinite(r.n) else "")
        lines.append(f"| {r.controller} | {feas} | {_g(r.objective)} | {r.gain_values} | "
                     f"{_g(r.worst_in_ball)} | {'**yes**' if _tri(r.cliff_in_ball) else 'no'} |")  # fmt: skip
    return lines


def _claims_table(c) -> list[str]:
    lines = ["| family | gains | p=0 | p=1 | p=2 | cost falls with p | C3 lowest | all reach and follow | C4 ≈ C2 |",
             "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for _, r in c.iterrows():
        verdicts = " | ".join(_YN[_tri(r[k])] for k in CLAIMS)
        lines.append(f"| {r.family} | {r.gains} | {_g(r['median p=0'])} | {_g(r['median p=1'])} | "
                     f"{_g(r['median p=2'])} | {verdicts} |")  # fmt: skip
    return lines


def evaluation_lines(rows, optima, claims, level: int = 2) -> list[str]:
    """Per set: the per-family table, the tuned optima with their margins (when
    ``optima`` is given) and the claims judged per family; headings at ``level``."""
    h = "#" * level
    lines = []
    for s, g in rows.groupby("set", sort=False):
        fams = [f for f in dict.fromkeys(g.family) if f != "all"]
        lines += [f"{h} `{s}` (window `{g.window.iloc[0]}`)", "",
                  "Median / CVaR_0.9 of the window's cost per family (∞: some run never reached or "
                  "diverged; *unpassable* families never enter the objective).", ""]  # fmt: skip
        lines += _family_table(g, fams)
        if optima is not None and (optima.set == s).any():
            lines += ["", "Tuned optima (in-sample objective, margin: worst objective in the "
                      "±0.5 % ball; a cliff there is flagged):", ""]  # fmt: skip
            lines += _optima_table(optima[optima.set == s])
        lines += ["", "Claims by validation median (per family):", ""]
        lines += _claims_table(claims[claims.set == s]) + [""]
    return lines


def table1_margins(frames: dict, metas: dict, cost_of: Callable | None = None) -> list[dict]:
    """The margin of each Table 1 optimum (the lowest-cost row of each p) on the scenario
    its tune file records. ``cost_of(p, meta)`` gives the cost function of
    :func:`linterp.tuning.margin.margin` (default: the Table 1 cost of eq. 25)."""
    from ..tuning.margin import margin

    if cost_of is None:
        cost_of = _table1_cost_of
    out = []
    for p in sorted(frames):
        df = frames[p]
        row = df.loc[df["cost"].idxmin()]
        names = [f"r{j + 1}" for j in range(p + 1)]
        point = [float(row[c]) for c in names]
        m = margin(cost_of(p, metas[p]), point, names=names)
        out.append({"optimum": f"Table 1 p={p}", "point": point, "names": names, "margin": m})
    return out


def _table1_cost_of(p: int, meta: dict):
    from ..scenario.config import config_from_dict
    from ..tuning.margin import table1_cost

    return table1_cost(p, config_from_dict(meta["config"]), meta.get("controller"))


def _pct(x: float) -> str:
    return "none ≤ 20 %" if not np.isfinite(x) else f"{100 * x:.2g} %"


def margin_lines(margins: list[dict], others=None) -> list[str]:
    """The margins table: the computed ``margins`` (:func:`table1_margins`), then the
    rows of ``others`` (margins.csv's open-box optima) as they were measured."""
    lines = ["| optimum | point | cost | worst in ±0.5 % ball | cliff in ball | nearest cliff | per axis (down / up) |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in margins:
        m = r["margin"]
        point = ", ".join(f"{k}={v:.4f}" for k, v in zip(r["names"], r["point"], strict=True))
        axes = "; ".join(f"{k}: −{_pct(d)} / +{_pct(u)}" for k, (d, u) in m.distance.items())
        lines.append(f"| {r['optimum']} | {point} | {m.cost:.4g} | {m.worst_in_ball:.4g} | "
                     f"{'**yes**' if m.flagged else 'no'} | {_pct(m.nearest())} | {axes} |")  # fmt: skip
    for _, r in others.iterrows() if others is not None else ():
        lines.append(f"| {r['optimum']} | {r['point']} | {r['cost']:.4g} | {r['worst in ±0.5 % ball']:.4g} | "
                     f"{'**yes**' if _tri(r['cliff in ball']) else 'no'} | {_pct(r['nearest cliff (relative)'])} | "
                     f"{cell(str(r['per axis (down / up)']))} |")  # fmt: skip
    return lines


def _margins_part(results: Path, frames: dict, metas: dict) -> list[str]:
    import pandas as pd

    f = results / "evaluation" / "margins.csv"
    others = None
    if f.is_file():
        others = pd.read_csv(f)
        others = others[~others["optimum"].astype(str).str.startswith("Table 1")]
    lines = ["## Margins of the optima", "",
             "Cost of eq. (25) on the Table 1 scenario around each optimum. Ball: every point of "
             "{−0.5 %, 0, +0.5 %} of each root (or ρ, φ); cliff: a cost that diverges, leaves the "
             "stable root set or exceeds 10 × the optimum's; an optimum with a cliff in its ball is "
             "flagged. The Table 1 rows are computed for this report"
             + (f"; the open-box rows are read from {f.parent.name}/{f.name}" if others is not None else "")
             + ".", ""]  # fmt: skip
    return lines + margin_lines(table1_margins(frames, metas), others) + [""]


def evaluation_section(results: str | Path, frames: dict, metas: dict) -> str:
    """The report's margins section (always) and its evaluation section (when
    ``RESULTS/evaluation/evaluation.csv`` exists), as Markdown."""
    results = Path(results)
    lines = _margins_part(results, frames, metas) if frames else []
    ev = read_evaluation(results / "evaluation")
    if ev is not None:
        rows, optima = ev
        lines += ["## The evaluation: one question per scenario set", "",
                  "Read from evaluation/evaluation.csv and optima.csv (`scripts/evaluation.py`); the "
                  "claims are judged here from the validation medians per family: \"cost falls "
                  "with p\" (p = 0 > p = 1 > p = 2), \"C3 has the lowest cost\" (p = 2 at most the "
                  f"others), \"all reach and follow\" (no run never finite, median peak error after "
                  f"reach ≤ {FOLLOW_PEAK} m; not judged on a whole-run window), \"C4 is similar to "
                  f"C2\" (VFO and p = 1 within {SIMILAR}×; robust gains only).", ""]  # fmt: skip
        lines += evaluation_lines(rows, optima, judge_claims(rows), level=3)
    return "\n".join(lines) + ("\n" if lines else "")
