"""Tables and figures of robust tuning and held-out validation, read from the files.

Every number comes from ``tune_{set}_*_candidates.parquet`` (robust tuning) and
``validate_*.json`` / ``validate_*.parquet`` (validation) in one directory (by default
``results/robust``): :func:`robust_section` is the "Robust tuning" section of
``linterp report`` and :func:`write_summary` writes ``summary.md`` next to the files.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .._files import atomic_path
from .._version import __version__
from ..errors import LinterpError
from ..io.kinds import read_table
from ..io.names import (
    ROBUST_SUMMARY,
    ROBUST_VALIDATION_FIGURE,
    experiment_runs_glob,
    robust_candidates_glob,
    single_circle_glob,
    tune_filename,
    validation_glob,
)
from ..io.results import write_frame
from .plots import pyplot, save_figure
from .windows import windows_markdown

__all__ = [
    "tuning_rows",
    "validation_rows",
    "ecdf_steps",
    "plot_validation",
    "robust_section",
    "write_summary",
]

_NAMES = {"li": "LI", "vfo": "VFO (C4)", "kanayama": "Kanayama (C5)"}
# validation pairs drawn in the figure: (label of the Table 1 file, label of the robust file)
_PAIRS = [
    ("LI p=0 (C1)", "table1_li_p0", "robust_li_p0"),
    ("LI p=1 (C2)", "table1_li_p1", "robust_li_p1"),
    ("LI p=2 (C3)", "table1_li_p2", "robust_li_p2"),
    ("VFO (C4)", "table1_vfo", "robust_vfo"),
    ("Kanayama (C5)", "table1_kanayama", "robust_kanayama"),
]


def _fmt(v, digits: int = 4) -> str:
    if v is None:
        return "—"
    v = float(v)
    return "∞" if not np.isfinite(v) else f"{v:.{digits}g}"


def _controller(meta: dict) -> str:
    name = _NAMES.get(meta["controller"], meta["controller"])
    if meta["controller"] == "li":
        name += f" p={meta['p']}"
    aw = meta.get("antiwindup", "none")
    method = meta.get("method", "random")  # a search other than the paper's draws
    name += "" if method == "random" else f", {method}"
    return name + ("" if aw == "none" else f", anti-windup {aw}")


def tuning_rows(directory: str | Path) -> list[dict]:
    """One row per robust tuning file: budget, time, memory, best gains per objective."""
    rows = []
    for f in sorted(Path(directory).glob(robust_candidates_glob())):
        table = read_table(f, ("candidates",), "directory")
        df, meta = table.df, table.meta
        best = {}
        for obj in ("mean", "cvar:0.9", "max"):
            col = df[obj].to_numpy(dtype=float)
            if np.isfinite(col).any():
                b = int(np.argmin(np.where(np.isfinite(col), col, np.inf)))
                gains = ", ".join(f"{g}={df[g].iloc[b]:.4g}" for g in meta["gain_columns"])
                best[obj] = (float(col[b]), int(df["sim"].iloc[b]), gains)
            else:
                best[obj] = (float("inf"), -1, "none feasible")
        rows.append({
            "file": f.name, "controller": _controller(meta), "set": meta["scenario_set"],
            "n": meta["n"], "S": meta["n_scenarios"], "cost": meta["cost"],
            "feasible": int(df["feasible"].sum()), "wall_time_s": meta["wall_time_s"],
            "jobs": meta["jobs"], "memory_mb": meta["peak_memory_mb"]["self"], "best": best,
        })  # fmt: skip
    return rows


def _validation_summary(path: Path) -> dict:
    """A ``validate_*.json`` summary, refused in one line if it is not one."""
    try:
        s = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise LinterpError(f"validation summary '{path}' cannot be read: {exc}") from None
    if not isinstance(s, dict) or not isinstance(s.get("label"), str):
        raise LinterpError(f"validation summary '{path}' is not an object with a label")
    for key in _INF_KEYS:  # strict JSON writes a diverged run's +inf cost as null
        if key in s and s[key] is None:
            s[key] = float("inf")
    return s


# the summary's costs that are +inf when runs diverged (tuning.statistics.validation_summary)
_INF_KEYS = ("median", "p95", "max", "mean_finite")


def validation_rows(directory: str | Path) -> dict[str, dict]:
    """{label: summary} of every validate_*.json, with whole-run and IAE medians added."""
    out = {}
    for f in sorted(Path(directory).glob(validation_glob())):
        s = _validation_summary(f)
        table = read_table(f.with_suffix(".parquet"), ("validation",), "directory").df
        for col in ("cost_whole", "iae"):
            v = table[col].to_numpy(dtype=float)
            s[f"{col}_median"] = float(np.quantile(v, 0.5, method="higher"))
            s[f"{col}_p95"] = float(np.quantile(v, 0.95, method="higher"))
        s["_costs"] = {c: table[c].to_numpy(dtype=float) for c in ("cost_reach", "cost_whole")}
        s["_diverged"] = table["diverged_at"].to_numpy() >= 0
        out[s["label"]] = s
    return out


_PAIR_COLOURS = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#D55E00")  # Okabe–Ito


def ecdf_steps(c: np.ndarray, x_inf: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of the empirical CDF of costs ``c`` as a step curve, every run counted:
    a run with an infinite cost (diverged, never reached) is placed at ``x_inf``, so the
    curve stays below 1 until there and the median is ∞ when more than half are."""
    c = np.sort(np.where(np.isfinite(c), c, x_inf))
    y = np.arange(1, c.size + 1) / c.size
    return np.concatenate([[c[0]], c]), np.concatenate([[0.0], y])


def _ecdf_panel(ax, vals: dict, pairs: list, cost: str) -> None:
    finite = np.concatenate([vals[lab]["_costs"][cost] for _, t1, rb in pairs for lab in (t1, rb)])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    lo, hi = (finite.min(), finite.max()) if finite.size else (1e-3, 1.0)
    x_inf = hi * 30  # the ∞ column, right of every finite cost
    for (name, t1, rb), colour in zip(pairs, _PAIR_COLOURS, strict=False):
        for lab, ls, which in ((t1, "--", "Table 1"), (rb, "-", "robust")):
            c = vals[lab]["_costs"][cost]
            x, y = ecdf_steps(np.where(c > 0, c, lo), x_inf)
            n_inf, n_div = int((~np.isfinite(c)).sum()), int(vals[lab]["_diverged"].sum())
            ax.step(x, y, where="post", color=colour, ls=ls, lw=1.4,
                    label=f"{name}, {which}: ∞ {n_inf}/{c.size} ({n_div} diverged)")  # fmt: skip
    ax.axvspan(hi * 3, x_inf * 1.5, color="0.9", zorder=0)
    ax.axhline(0.5, color="0.5", lw=0.8, ls=":")
    ax.text(lo, 0.51, "median", fontsize=7, color="0.4", va="bottom")
    ax.set_xscale("log")
    ax.set_xlim(lo / 2, x_inf * 1.5)
    ticks = [t for t in ax.get_xticks() if lo / 2 <= t <= hi * 3]
    ax.set_xticks([*ticks, x_inf], [f"$10^{{{int(round(np.log10(t)))}}}$" for t in ticks] + ["∞"])
    ax.minorticks_off()
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("share of scenarios with cost ≤ x")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=2, frameon=False)


def plot_validation(vals: dict[str, dict], target: str | Path) -> Path:
    """Empirical CDFs (log cost axis) of the validation costs per controller, Table 1
    gains (dashed) against robust gains (solid), every scenario counted: the runs that
    diverged or never reached sit in the ∞ column, so a curve below 0.5 there means a
    median of ∞."""
    plt = pyplot()
    pairs = [p for p in _PAIRS if p[1] in vals and p[2] in vals]
    if not pairs:
        raise LinterpError("vals holds no pair of Table 1 / robust validation files", param="vals")
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6 + 0.25 * len(pairs)))
    reach = next(iter(vals.values())).get("reach_distance", 0.05)
    titles = (f"C^Φ of eq. (25) from reaching {reach:g} m", "C^Φ of eq. (25) over the whole run")
    for ax, cost, title in zip(axes, ("cost_reach", "cost_whole"), titles, strict=True):
        _ecdf_panel(ax, vals, pairs, cost)
        ax.set_title(title.replace("C^Φ", "$C^{\\Phi}$"), fontsize=10)
        ax.set_xlabel("cost per scenario $C^{\\Phi}$ [m²] (log; ∞: diverged or never reached)")
    n = next(iter(vals.values()))["n_scenarios"]
    fig.suptitle(f"{n} fresh validation scenarios: Table 1 gains (dashed) against robust gains (solid), every run counted", fontsize=10)  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, Path(target), dpi=110)


def _tuning_table(rows: list[dict]) -> list[str]:
    lines = [
        "| controller | n × S | feasible | wall time | best mean | best cvar:0.9 | best max |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [
            f"{_fmt(v)} (sim {s}: {g})"
            for v, s, g in (r["best"][o] for o in ("mean", "cvar:0.9", "max"))
        ]
        lines.append(
            f"| {r['controller']} | {r['n']} × {r['S']} | {r['feasible']} | {r['wall_time_s']:.1f} s "
            f"({r['jobs']} jobs) | " + " | ".join(cells) + " |"
        )
    return lines


def _validation_table(vals: dict[str, dict]) -> list[str]:
    lines = [
        "| gains | controller, row | diverged | never reached | median | 95th pct | P(cost > thr) | upper bound | whole-run median | whole-run 95th pct |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for lab, s in sorted(vals.items(), key=lambda kv: (kv[1]["controller"], kv[1]["p"], kv[0])):
        gains = ", ".join(f"{k}={v:.4g}" for k, v in s["gains"].items())
        lines.append(
            f"| {lab} | {s['controller']} p={s['p']}: {gains} | {s['diverged']} | "
            f"{s['infinite_cost'] - s['diverged']} | {_fmt(s['median'])} | {_fmt(s['p95'])} | "
            f"{s['exceedances']}/{s['n_scenarios']} | {_fmt(s['exceedance_upper_bound'])} | "
            f"{_fmt(s['cost_whole_median'])} | {_fmt(s['cost_whole_p95'])} |"
        )
    return lines


def robust_section(directory: str | Path, out: str | Path | None = None, level: str = "##") -> str:
    """The "Robust tuning" markdown section (empty when ``directory`` holds no files);
    with ``out``, the validation figure is drawn there and linked."""
    directory = Path(directory)
    if not directory.is_dir():
        return ""
    rows, vals = tuning_rows(directory), validation_rows(directory)
    if not rows and not vals:
        return ""
    lines = [f"{level} Robust tuning", ""]
    lines.append(
        "Gains tuned on a scenario set (docs/scenario-sets.md, docs/robust-tuning.md): every "
        "candidate on S scenarios, per-scenario cost eq. (25) from reaching 0.05 m unless said "
        "otherwise, best candidate under each objective (∞: no candidate reached and kept "
        f"every scenario). Read from `{directory}`."
    )
    lines += ["", *_tuning_table(rows), ""]
    if vals:
        any_s = next(iter(vals.values()))
        lines.append(
            f"Held-out validation on {any_s['n_scenarios']} fresh scenarios of "
            f"'{any_s['scenario_set']}' (validation stream, seed {any_s['seed']}), the same "
            "scenarios for every row. Cost eq. (25) from reach; median and 95th percentile are "
            "observed values (∞ when more than half, or 5 %, of the runs never reached 0.05 m or "
            f"diverged); threshold {any_s['threshold']:g}; one-sided Clopper–Pearson upper "
            f"bound on P(cost > threshold) at confidence {any_s['confidence']:g}."
        )
        lines += ["", *_validation_table(vals), ""]
        if out is not None and any(p[1] in vals and p[2] in vals for p in _PAIRS):
            fig = plot_validation(vals, Path(out) / ROBUST_VALIDATION_FIGURE)
            lines += [f"![validation costs]({fig.name})", ""]
    lines += _experiments_part(directory, level)
    return "\n".join(lines) + "\n"


def _experiments_part(directory: Path, level: str) -> list[str]:
    """Sec. 5 under three windows, Table 1 gains (``../experiments``) vs robust gains
    (``experiments``), when both directories hold experiment files."""
    dirs = {
        "Table 1 gains": directory.parent / "experiments",
        "robust gains": directory / "experiments",
    }
    if not all(
        any(d.glob(experiment_runs_glob(labels="C1"))) for d in dirs.values() if d.is_dir()
    ) or not all(d.is_dir() for d in dirs.values()):
        return []
    text = windows_markdown(dirs).replace("### ", level + "## ")
    lines = [
        f"{level}# Sec. 5 experiments with the robust gains (best cvar:0.9, no anti-windup)",
        "",
        text,
    ]
    single = directory / "single-circles"
    for r in (
        sorted(p.name for p in (single / "robust").glob(single_circle_glob()))
        if single.is_dir()
        else []
    ):
        pair = {"Table 1 gains": single / "table1" / r, "robust gains": single / "robust" / r}
        if all(any(d.glob(experiment_runs_glob("circles"))) for d in pair.values()):
            head = f"{level}# {r.replace('circle-r', 'Circle r = ')} m in its own run (robot at rest at the origin)"
            lines += [
                head,
                "",
                windows_markdown(pair)
                .replace("### circles", f"{level}## circle")
                .replace("### ", level + "## "),
            ]
    return lines


def write_summary(directory: str | Path) -> Path:
    """``summary.md`` and ``robust_validation.png`` in ``directory``, from its files."""
    directory = Path(directory)
    text = robust_section(directory, directory, level="#")
    if not text:
        raise LinterpError(
            f"directory '{directory}' holds no robust tuning or validation files", param="directory"
        )
    target = directory / ROBUST_SUMMARY
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return target


def export_best_gains(
    candidates: str | Path, directory: str | Path, objective: str = "cvar:0.9"
) -> Path:
    """The best row (by ``objective``) of a robust candidates file as a one-row tuning file
    (``tune_li_lsq_p{p}.parquet``, ``tune_vfo_p0.parquet`` …) that ``linterp experiment --results``
    reads like a Table 1 tuning file; its ``cost`` column holds the objective value."""
    import pandas as pd

    table = read_table(candidates, ("candidates",), "candidates")
    df, meta = table.df, table.meta
    if objective not in df.columns:
        raise LinterpError(
            f"objective {objective!r} is not a column of '{candidates}'", param="objective"
        )
    col = df[objective].to_numpy(dtype=float)
    if not np.isfinite(col).any():
        raise LinterpError(
            f"candidates '{candidates}' has no feasible candidate under {objective}",
            param="candidates",
        )
    b = int(np.argmin(np.where(np.isfinite(col), col, np.inf)))  # a NaN is never the best
    row = {c: [df[c].iloc[b]] for c in ["sim", *meta["draw_columns"], *meta["gain_columns"]]}
    row.update(cost=[col[b]], status=["ok"], diverged_at=[-1])
    # the linterp that computed the candidates (older tables did not record it) and the
    # one that exported the row: a gains file's provenance names both
    meta = dict(meta, exported_from=str(candidates), exported_objective=objective,
                version=meta.get("version", "not recorded"), exported_by_version=__version__)  # fmt: skip
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    return write_frame(
        pd.DataFrame(row), meta, d / tune_filename(meta["p"], meta["v_law"], meta["controller"])
    )
