"""Sec. 5 experiments judged under three cost windows, and the paper's claims side by side.

Read from the per-controller time series that ``linterp experiment`` writes
(``{experiment}_{C1..C5}.parquet``: t, e_x, e_y, …); for the disturbance experiment that
is the representative seed of the figure. For each controller, with |e| the position error:

* **whole** — C^Φ of eq. (25) from t = 0;
* **reach** — from the first sample where |e| ≤ ``reach`` (the paper's window, Sec. 4.1);
* **common** — from the sample where the *last* controller reached, so every controller is
  judged on the same samples (undefined if some controller never reached).

"Reaches" means |e| ≤ ``reach`` at some sample; "follows" means that after reaching, 95 %
of the samples have |e| ≤ ``follow`` and the run never diverged (|e| > 10 m). Both
thresholds are ours (the paper gives neither) and are stated in every table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import LinterpError
from ..io.names import experiment_run, experiment_runs_glob
from .markdown import cell

__all__ = ["window_rows", "claim_verdicts", "windows_markdown", "LABELS", "EXPERIMENTS"]

LABELS = ("C1", "C2", "C3", "C4", "C5")
EXPERIMENTS = ("square", "disturbance", "circles")
WINDOWS = ("whole", "reach", "common")
CLOSE_RATIO = 1.25  # "C4 is similar to C2": costs within this factor (as report.experiments)
DIVERGED = 10.0


def _errors(directory: Path, name: str) -> dict[str, np.ndarray]:
    import pandas as pd

    out = {}
    for lab in LABELS:
        f = directory / experiment_run(name, lab)
        if f.is_file():
            df = pd.read_parquet(f, columns=["t", "e_x", "e_y"])
            out[lab] = (df["t"].to_numpy(), np.hypot(df["e_x"].to_numpy(), df["e_y"].to_numpy()))
    if not out:
        raise LinterpError(f"'{directory}' holds no {experiment_runs_glob(name)} files")
    return out


def window_rows(
    directory: str | Path, name: str, reach: float = 0.05, follow: float = 0.10
) -> dict:
    """{label: row} of one experiment: reach sample, post-reach errors, cost per window."""
    errs = _errors(Path(directory), name)
    rows = {}
    for lab, (t, e) in errs.items():
        bad = ~np.isfinite(e) | (e > DIVERGED)
        div = int(np.argmax(bad)) if bad.any() else -1
        near = np.flatnonzero(e <= reach)
        start = int(near[0]) if near.size and (div < 0 or near[0] < div) else -1
        post = e[start:] if start >= 0 else np.array([np.inf])
        rows[lab] = {
            "reached_at": start, "diverged_at": div, "t_reach": float(t[start]) if start >= 0 else np.nan,
            "post_median": float(np.median(post)), "post_p95": float(np.quantile(post, 0.95, method="higher")),
            "post_max": float(np.max(post)),
            "follows": bool(start >= 0 and div < 0 and np.quantile(post, 0.95, method="higher") <= follow),
            "whole": _cost(e, 0, div),
        }  # fmt: skip
        rows[lab]["reach"] = _cost(e, start, div) if start >= 0 else np.inf
    starts = [r["reached_at"] for r in rows.values()]
    common = max(starts) if min(starts) >= 0 else -1
    for lab, (_, e) in errs.items():
        rows[lab]["common"] = _cost(e, common, rows[lab]["diverged_at"]) if common >= 0 else np.nan
        rows[lab]["common_start"] = common
    return rows


def _cost(e: np.ndarray, start: int, div: int) -> float:
    # eq. (25): ½ Σ |e_i|² from ``start``; +inf if the run diverged
    return float("inf") if div >= 0 else float(0.5 * np.sum(e[start:] ** 2))


def _claims_one(rows: dict, window: str) -> dict[str, bool | None]:
    c = {lab: rows[lab][window] for lab in rows}
    if any(np.isnan(v) for v in c.values()):
        return dict.fromkeys(("lowest", "similar", "falls"), None)
    li = [c[lab] for lab in ("C1", "C2", "C3") if lab in c]
    out = {"lowest": c.get("C3") == min(c.values()) if "C3" in c else None}
    if "C2" in c and "C4" in c:
        a, b = c["C2"], c["C4"]
        out["similar"] = bool(
            np.isfinite(a) and np.isfinite(b) and max(a, b) <= CLOSE_RATIO * min(a, b)
        )
    else:
        out["similar"] = None
    out["falls"] = bool(len(li) == 3 and li[0] > li[1] > li[2])
    return out


def claim_verdicts(directory: str | Path, **kw) -> list[dict]:
    """The four claims of Sec. 5 with a verdict (holds / fails / mixed) and the reason."""
    per = {
        n: window_rows(directory, n, **kw)
        for n in EXPERIMENTS
        if any(Path(directory).glob(experiment_runs_glob(n)))
    }
    out = []
    failed = [
        f"{lab} in {n}" for n, rows in per.items() for lab, r in rows.items() if not r["follows"]
    ]
    out.append({
        "claim": "all controllers reach and follow the trajectory",
        "verdict": "holds" if not failed else "fails",
        "reason": "every controller reaches and follows in every experiment" if not failed
        else "does not reach or follow: " + ", ".join(failed),
    })  # fmt: skip
    texts = {
        "lowest": "C3 has the lowest cost",
        "similar": "C4 is similar to C2",
        "falls": "cost falls with p",
    }
    for key, text in texts.items():
        res = {(n, w): _claims_one(rows, w)[key] for n, rows in per.items() for w in WINDOWS}
        known = {k: v for k, v in res.items() if v is not None}
        yes = [f"{n}/{w}" for (n, w), v in known.items() if v]
        no = [f"{n}/{w}" for (n, w), v in known.items() if not v]
        verdict = (
            "holds"
            if known and not no
            else "fails"
            if known and not yes
            else "mixed"
            if known
            else "—"
        )
        reason = f"holds in {', '.join(yes) or 'none'}; fails in {', '.join(no) or 'none'}"
        undefined = [f"{n}/{w}" for (n, w), v in res.items() if v is None]
        if undefined:
            reason += f"; undefined in {', '.join(undefined)} (a controller never reached)"
        out.append({"claim": text, "verdict": verdict, "reason": reason})
    return out


def _f(v: float) -> str:
    return "—" if np.isnan(v) else "∞" if not np.isfinite(v) else f"{v:.4g}"


def windows_markdown(dirs: dict[str, str | Path], reach: float = 0.05, follow: float = 0.10) -> str:
    """Per gain source (e.g. {"Table 1 gains": …, "robust gains": …}): the window tables and
    the claims side by side."""
    lines = [f"Reach: |e| ≤ {reach:g} m; follows: 95 % of the samples after reach within {follow:g} m "
             "and no divergence. Costs: eq. (25) over the window.", ""]  # fmt: skip
    for name in EXPERIMENTS:
        if not any(any(Path(d).glob(experiment_runs_glob(name))) for d in dirs.values()):
            continue
        lines += [f"### {name}", "", "| gains | controller | reached at (s) | \\|e\\| after reach: median / 95 % / max (m) | follows | whole | reach | common |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for src, d in dirs.items():
            if not any(Path(d).glob(experiment_runs_glob(name))):
                continue
            rows = window_rows(d, name, reach, follow)
            for lab, r in rows.items():
                t = "never" if r["reached_at"] < 0 else f"{r['t_reach']:.1f}"
                lines.append(
                    f"| {src} | {lab} | {t} | {_f(r['post_median'])} / {_f(r['post_p95'])} / {_f(r['post_max'])} | "
                    f"{'yes' if r['follows'] else 'no'} | {_f(r['whole'])} | {_f(r['reach'])} | {_f(r['common'])} |"
                )
        lines.append("")
    lines += [
        "### The paper's claims",
        "",
        "| claim | " + " | ".join(dirs) + " |",
        "|---|" + "---|" * len(dirs),
    ]
    verdicts = {src: claim_verdicts(d, reach=reach, follow=follow) for src, d in dirs.items()}
    for i, c in enumerate(next(iter(verdicts.values()))):
        cells = [cell(f"**{v[i]['verdict']}**: {v[i]['reason']}") for v in verdicts.values()]
        lines.append(f"| {cell(c['claim'])} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
