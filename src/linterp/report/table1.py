"""The Table 1 / Fig. 2 report: every number is read from the tuning Parquet files.

:func:`table1_rows` and :func:`paper_law_rows` are pure functions of the result tables;
:func:`make_report` reads the files, draws the figures and writes ``report.md``. It only
reads: the literal ``paper`` V law files (``tune_li_paper_p*.parquet``, same config, seed
and n as the stable files, so the two laws see the same random roots) are made by
``linterp tune --v-law paper`` (``make table1`` does it); a missing one is named.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .._files import atomic_path, staged_dir
from ..errors import LinterpError
from ..io.kinds import read_table
from ..io.names import find_tune_files, tune_filename
from .convergence import convergence_section
from .evaluation import evaluation_section
from .html import write_html
from .markdown import cell
from .plots import PAPER_MINIMA, cost_vs_roots, fig2
from .robust import robust_section

__all__ = [
    "table1_rows",
    "paper_law_rows",
    "claims",
    "edge_note",
    "render",
    "make_report",
    "fmt",
    "written_files",
]

PAPER_K0 = 0.96  # Table 1: the gain that achieved the p = 0 minimum


def fmt(v: float, digits: int = 4) -> str:
    """Numbers as they appear in the report (tests format values from the files the same way)."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "—"
    if not np.isfinite(v):
        return "∞"
    return f"{v:.{digits}g}"


def _gain_columns(df) -> list[str]:
    return ["k"] + sorted(
        (c for c in df.columns if c[:1] == "K" and c[1:].isdigit()), key=lambda c: int(c[1:])
    )


def table1_rows(frames: dict[int, object]) -> list[dict]:
    """Per p: n, min C^Φ, its sim and gains, median, diverged count, paper value, ratio."""
    rows = []
    for p in sorted(frames):
        df = frames[p]
        cost = df["cost"].to_numpy()
        b = int(np.argmin(cost))
        gains = {c: float(df[c].iloc[b]) for c in _gain_columns(df)}
        roots = [float(df[f"r{i + 1}"].iloc[b]) for i in range(p + 1) if f"r{i + 1}" in df]
        mn = float(cost[b])
        rows.append(
            {
                "p": p,
                "n": int(cost.size),
                "min": mn,
                "sim": int(df["sim"].iloc[b]),
                "gains": gains,
                "roots": roots,
                "median": float(np.median(cost)),
                "diverged": int((df["status"] == "diverged").sum()),
                "paper": PAPER_MINIMA.get(p),
                "ratio_prev": None,
            }
        )
    # the improvement factor, only between consecutive p
    for a, b in zip(rows, rows[1:], strict=False):
        b["ratio_prev"] = a["min"] / b["min"] if b["p"] == a["p"] + 1 else None
    return rows


def claims(frames: dict[int, object]) -> list[dict]:
    """The paper's Sec. 4.1 claims, checked against these results."""
    rows = table1_rows(frames)
    out = []
    mins = [(r["p"], r["min"]) for r in rows]
    if len(mins) >= 2:
        dec = all(b[1] < a[1] for a, b in zip(mins, mins[1:], strict=False))
        out.append(
            {
                "claim": "The minimum cost decreases as p grows (Fig. 2d, Table 1).",
                "ours": ", ".join(f"p{p}: {fmt(m)}" for p, m in mins),
                "holds": dec,
            }
        )
    for lo, hi in ((0, 1), (1, 2)):
        if lo in frames and hi in frames:
            ref = float(np.min(frames[lo]["cost"].to_numpy()))
            c = frames[hi]["cost"].to_numpy()
            below = int((c < ref).sum())
            paper_says = "all" if (lo, hi) == (0, 1) else None
            out.append(
                {
                    "claim": (
                        f"All p = {hi} costs are below the minimum of p = {lo} (Sec. 4.1)."
                        if paper_says
                        else f"(not claimed by the paper) share of p = {hi} costs below the minimum of p = {lo}."
                    ),
                    "ours": f"{below}/{c.size} ({100 * below / c.size:.1f} %) below {fmt(ref)}",
                    "holds": (below == c.size) if paper_says else None,
                }
            )
    return out


def paper_law_rows(stable: dict[int, object], paper: dict[int, object]) -> list[dict]:
    """Divergence and C^Φ > 1 counts of the literal `paper` law beside the stable law."""
    rows = []
    for p in sorted(set(stable) & set(paper)):
        s, q = stable[p], paper[p]
        sc, qc = s["cost"].to_numpy(), q["cost"].to_numpy()
        qf = qc[np.isfinite(qc)]
        rows.append(
            {
                "p": p,
                "n": int(qc.size),
                "paper_diverged": int((q["status"] == "diverged").sum()),
                "paper_over1": int((qc > 1).sum()),
                "paper_min": float(qc.min()),
                "paper_median": float(np.median(qc)),
                "paper_finite_min": float(qf.min()) if qf.size else float("inf"),
                "stable_diverged": int((s["status"] == "diverged").sum()),
                "stable_over1": int((sc > 1).sum()),
                "stable_min": float(sc.min()),
            }
        )
    return rows


def _comparison_note(rows: list[dict], cfg: dict) -> str:
    """Say how our minima compare with the paper's, and why they may differ."""
    ratios = [r["min"] / r["paper"] for r in rows if r["paper"]]
    if ratios and all(q < 1 for q in ratios):
        rel = "lower than"
    elif ratios and all(q > 1 for q in ratios):
        rel = "higher than"
    else:
        rel = "on both sides of"
    init = cfg.get("initial", {})
    pose = ", ".join(f"{v:.4g}" for v in init.get("pose", []))
    speeds = ", ".join(f"{v:.4g}" for v in init.get("speeds", []))
    plant = cfg.get("plant", {})
    if "parameters" in plant:
        which = (
            f"the `{plant.get('kind')}` plant (parameter set `{plant['parameters']}`; no "
            "identified Pioneer 3-AT set exists)"
        )
    else:
        which = f"the `{plant.get('kind')}` plant"
    return (
        f"Our minima are {rel} the paper's. The absolute values are not comparable: the paper "
        f"ran MobileSim with a Pioneer 3-AT; we run {which}, starting at pose ({pose}) with "
        f"speeds ({speeds}), and the paper does not give its sinusoid or initial state. What "
        "carries over is the ordering across p and the ratios."
    )


def edge_note(rows: list[dict], a: float, b: float, share: float = 0.1) -> str | None:
    """Say so when every best run's roots lie in the lowest ``share`` of [a, b]: then the
    minima are set by the sampling interval's edge a, not by an interior optimum."""
    edge = [r["p"] for r in rows if r["roots"] and max(r["roots"]) <= a + share * (b - a)]
    if not edge or len(edge) != len(rows):
        return None
    return (
        f"For every p the best run's roots lie within the lowest {100 * share:.0f} % of the "
        f"sampled interval ({a}, {b}) (Table 1, roots column): the minima sit at its edge "
        f"a = {a}, so they are bounded by the interval the paper chose rather than located "
        "at an interior optimum of the gains."
    )


def _yes(v) -> str:
    return "—" if v is None else ("yes" if v else "**no**")


def _table1_lines(rows: list[dict]) -> list[str]:
    maxp = max(len(r["gains"]) for r in rows)
    gain_names = ["k"] + [f"K{j}" for j in range(1, maxp)]
    lines = [
        "## Table 1",
        "",
        "| p | min C^Φ (ours) | paper's min C^Φ | ours / paper | "
        + " | ".join(gain_names)
        + " | roots of the best run | median C^Φ | diverged | min(p−1) / min(p) |",
        "|---|---|---|---|" + "---|" * len(gain_names) + "---|---|---|---|",
    ]
    for r in rows:
        g = [fmt(r["gains"][c]) if c in r["gains"] else "" for c in gain_names]
        paper = r["paper"]
        lines.append(
            f"| {r['p']} | {fmt(r['min'])} | {fmt(paper) if paper else '—'}"
            + (f" (k = {PAPER_K0})" if r["p"] == 0 else "")
            + f" | {fmt(r['min'] / paper, 3) if paper else '—'} | "
            + " | ".join(g)
            + f" | {', '.join(f'{v:.4f}' for v in r['roots'])} | {fmt(r['median'])} | "
            f"{r['diverged']}/{r['n']} | {fmt(r['ratio_prev'], 3) if r['ratio_prev'] else '—'} |"
        )
    return lines


def _notes_lines(rows: list[dict], frames: dict, cfg: dict) -> list[str]:
    lines = [
        "",
        "C^Φ is eq. (25) in m² summed over the samples of the cost window; gains K_j are in s^−j.",
        _comparison_note(rows, cfg),
    ]
    note = edge_note(rows, cfg["tuning"]["root_low"], cfg["tuning"]["root_high"])
    if note:
        lines.append(note)
    if 0 in frames:
        k_best = rows[[r["p"] for r in rows].index(0)]["gains"]["k"]
        lines.append(
            f"For p = 0 the paper's best gain is k = {PAPER_K0}; ours is k = {fmt(k_best, 3)}."
        )
    return lines


def _paper_law_lines(frames: dict, paper_frames: dict, figures: dict, law: str) -> list[str]:
    lines = ["## The literal `paper` velocity law (eq. 10) beside the stable law", ""]
    if not paper_frames:
        lines.append(
            "Not included (run without the `paper` law files; see `linterp report --help`)."
        )
        return lines
    lines += [
        "Eq. (10) read literally, V = (Δx² + Δy²)·W / (2(Δy cos θ − Δx sin θ)), scales V by "
        "Δθ/(2α) and blows up when the target is straight ahead while the heading lags "
        "(docs/reproduction.md). Same scenario, seed and roots as the stable runs above.",
        "",
        f"| p | n | `paper` diverged | `paper` C^Φ > 1 (incl. diverged) | `paper` min C^Φ | "
        f"`paper` median C^Φ | {law} diverged | {law} C^Φ > 1 | {law} min C^Φ |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in paper_law_rows(frames, paper_frames):
        lines.append(
            f"| {r['p']} | {r['n']} | {r['paper_diverged']} | {r['paper_over1']} | "
            f"{fmt(r['paper_min'])} | {fmt(r['paper_median'])} | {r['stable_diverged']} | "
            f"{r['stable_over1']} | {fmt(r['stable_min'])} |"
        )
    if "fig2_paper" in figures:
        lines += ["", f"![Costs with the literal paper law]({figures['fig2_paper']})"]
    return lines


def render(
    frames: dict[int, object],
    metas: dict[int, dict],
    paper_frames: dict[int, object],
    figures: dict[str, str],
    sources: list[str],
) -> str:
    """report.md as a string."""
    rows = table1_rows(frames)
    any_meta = metas[min(metas)]
    law = any_meta["v_law"]
    cfg = any_meta["config"]
    scen = cfg.get("scenario", {})
    lines = [
        "# Table 1 and Fig. 2 reproduced: Monte Carlo tuning of the linear-interpolation controller",
        "",
        f"Scenario **{scen.get('name', '?')}**: {scen.get('description', '')}. ",
        f"V law **{law}**; n = {', '.join(str(r['n']) for r in rows)} simulations per p; "
        f"seed {any_meta['seed']}; roots r_i ~ U({cfg['tuning']['root_low']}, "
        f"{cfg['tuning']['root_high']}); Ts = {cfg['simulation']['Ts']} s; "
        f"linterp {any_meta['version']}.",
        "Every number below is read from the Parquet files listed at the end.",
        "",
    ]
    lines += _table1_lines(rows) + _notes_lines(rows, frames, cfg)
    lines += [
        "",
        "## Fig. 2",
        "",
        f"![Fig. 2: costs of every simulation per p]({figures['fig2']})",
        "",
    ]
    if "roots" in figures:
        lines += [
            "Cost against k (p = 0) and against the largest root (p ≥ 1), with the sampling "
            "interval's lower edge:",
            "",
            f"![Cost against k and the roots]({figures['roots']})",
            "",
        ]
    lines += ["## The paper's claims, checked", ""]
    checked = claims(frames)
    if checked:
        lines += ["| claim | this run | holds |", "|---|---|---|"]
        lines += [
            f"| {cell(c['claim'])} | {cell(c['ours'])} | {_yes(c['holds'])} |" for c in checked
        ]
    else:
        have = ", ".join(f"p = {p}" for p in sorted(frames))
        lines.append(
            f"None can be checked with {have} alone: the claims compare p values, and "
            "need p = 0 and p = 1 (and p = 2 for the last one)."
        )
    lines.append("")
    lines += _paper_law_lines(frames, paper_frames, figures, law)
    lines += ["", "## Provenance", ""]
    lines += [f"- {src}" for src in sources]
    lines.append("")
    return "\n".join(lines)


def _describe_source(path: Path, meta: dict) -> str:
    return (
        f"`{path.name}`: p = {meta['p']}, n = {meta['n']}, v_law = {meta['v_law']}, "
        f"seed = {meta['seed']}, linterp {meta['version']}"
        + (f", MuJoCo {mj}" if (mj := meta.get("versions", {}).get("mujoco")) else "")
        + (f", created {meta['created']}" if meta.get("created") else "")
    )


def _read_montecarlo(path: Path) -> tuple:
    """(DataFrame, metadata) of a whole Monte Carlo table (exactly its n rows)."""
    table = read_table(path, ("montecarlo",), "results", exact_rows=True)
    return table.df, table.meta


def _read_paper_law(results: Path, stable: dict[int, Path]) -> dict[int, tuple]:
    """The ``tune_li_paper_p*`` table of every p with a stable table; a missing one is named."""
    pfiles = find_tune_files(results, "paper")
    missing = [tune_filename(p, "paper") for p in stable if p not in pfiles]
    if missing:
        raise LinterpError(
            f"results '{results}' lacks {', '.join(missing)} (the literal paper V law); "
            "make them with 'linterp tune --v-law paper' (same config, seed and n), or "
            "leave the paper law out of the report with --no-paper-law",
            param="results",
        )
    return {p: (pfiles[p], *_read_montecarlo(pfiles[p])) for p in stable}


def _figures(out: Path, frames: dict, metas: dict, paper_frames: dict) -> dict[str, str]:
    scen = metas[min(metas)]["config"].get("scenario", {})
    label = f"scenario {scen.get('name', '')}" + (
        f": {scen['description']}" if scen.get("description") else ""
    )
    figures = {"fig2": "fig2.png"}
    costs = {p: frames[p]["cost"].to_numpy() for p in frames}
    fig2(costs, out / "fig2.png", label, law=metas[min(metas)]["v_law"])
    figures["roots"] = "cost_vs_roots.png"
    edge = metas[min(metas)]["config"]["tuning"]["root_low"]
    cost_vs_roots(frames, out / "cost_vs_roots.png", label, edge)
    if paper_frames:
        figures["fig2_paper"] = "fig2_paper_law.png"
        costs = {p: paper_frames[p]["cost"].to_numpy() for p in paper_frames}
        fig2(costs, out / "fig2_paper_law.png", label, law="paper (eq. 10 literally)")
    return figures


def make_report(
    results: str | Path,
    out: str | Path,
    *,
    paper_law: bool = True,
    robust: bool = True,
    log: Callable[[str], None] | None = print,
) -> Path:
    """Read ``tune_li_lsq_p*.parquet`` from ``results``, write ``report.md`` and figures
    into ``out``.

    With ``paper_law`` the ``tune_li_paper_p*.parquet`` files of the same p must be there.
    With ``robust`` the "Robust tuning" section is added when ``results/robust`` holds its
    files; without, the report depends on the Table 1 files and, when present, the
    ``results/evaluation`` tables alone (``make table1``).
    Every input is read before ``out`` is created: a bad file leaves no empty directory.
    """
    log = log or (lambda _line: None)
    results = Path(results)
    files = find_tune_files(results)
    if not files:
        raise LinterpError(
            f"results '{results}' holds no tune_li_lsq_p*.parquet files; run 'linterp tune "
            "--p all' first",
            param="results",
        )
    frames, metas = {}, {}
    for p, f in files.items():
        frames[p], metas[p] = _read_montecarlo(f)
    paper = _read_paper_law(results, files) if paper_law else {}
    with staged_dir(out) as stage:  # every file of the report, or none of them
        written = _write_report(results, stage, files, frames, metas, paper, robust, log)
    for path in written:  # named where they are now, once the stage is in place
        log(f"wrote {Path(out) / path.relative_to(stage)}")
    return Path(out) / "report.md"


def _write_report(results, out, files, frames, metas, paper, robust, log) -> list[Path]:
    """The figures, ``report.md`` and ``report.html`` of :func:`make_report` in ``out``;
    returns the files written (:func:`written_files`)."""
    if (
        len({m["seed"] for m in metas.values()}) > 1
        or len({m["v_law"] for m in metas.values()}) > 1
    ):
        seeds = sorted({m["seed"] for m in metas.values()})
        log(f"note: the tune files differ in seed or v_law ({seeds}); reported as they are")
    sources = [_describe_source(files[p], metas[p]) for p in files]
    paper_frames = {}
    for p, (path, frame, meta) in paper.items():
        if meta["seed"] != metas[p]["seed"] or meta["n"] != metas[p]["n"]:
            log(f"note: {path.name} has a different seed or n than {files[p].name}")
        paper_frames[p] = frame
        sources.append(_describe_source(path, meta))
    figures = _figures(out, frames, metas, paper_frames)
    text = render(frames, metas, paper_frames, figures, sources)
    text += convergence_section(results, out, metas[min(metas)]["v_law"], sorted(files))
    text += evaluation_section(results, frames, metas)  # margins; RESULTS/evaluation if there
    if robust:
        text += robust_section(results / "robust", out)
    target = out / "report.md"
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    page = write_html(target)  # report.html beside it: self-contained, figures embedded
    return written_files(target, page)


def written_files(report_md: Path, report_html: Path) -> list[Path]:
    """What one report wrote: report.md, report.html and every figure report.md links
    (each figure of the report is drawn into its directory and linked once)."""
    links = re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", report_md.read_text(encoding="utf-8"))
    figures = [report_md.parent / name for name in dict.fromkeys(links) if "://" not in name]
    return [report_md, report_html, *figures]
