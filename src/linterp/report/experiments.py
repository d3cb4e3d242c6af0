"""The Sec. 5 experiments' figures and summary, read back from their Parquet files.

``{experiment}.png`` has the layout of the paper's Figs. 4–6 plus the V and W commands;
``summary.md`` recomputes
every number from the files (:func:`frame_metrics`) and checks the paper's claims.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._files import atomic_path
from ..io.names import (
    EXPERIMENT_SUMMARY,
    experiment_band,
    experiment_figure_name,
    experiment_metrics,
    experiment_run,
    experiment_runs_glob,
)
from ..io.results import read_frame
from ..scenario.sec5 import EXPERIMENTS
from .markdown import cell
from .plots import pyplot, save_figure

__all__ = [
    "CLOSE_RATIO",
    "LABELS",
    "PAPER_COMPARES",
    "frame_metrics",
    "experiment_figure",
    "plot_experiment",
    "STYLES",
    "style",
    "write_summary",
]

LABELS = ("C1", "C2", "C3", "C4", "C5")
# "C4 close to C2" (paper Sec. 5.3): final costs within this factor of each other.
CLOSE_RATIO = 1.25


def frame_metrics(df, Ts: float) -> dict[str, float]:
    """Metrics of one run recomputed from its time series (same definitions as cost.py).

    cost = Σ ½|e|² (eq. 25), iae = Σ |e|·Ts, ise = Σ |e|²·Ts over the window samples;
    effort = Σ (V² + W²)·Ts over the control samples in the window; peak |V|, |W| over
    every control sample; reversing: the share of the control samples with V < 0 (the
    robot driven backwards), over the run.
    """
    w = df["in_window"].to_numpy(bool)
    e2 = df["e_x"].to_numpy() ** 2 + df["e_y"].to_numpy() ** 2
    V, W = df["V"].to_numpy(), df["W"].to_numpy()
    ctrl = w & np.isfinite(V)
    return {
        "cost": float(0.5 * e2[w].sum()),
        "iae": float(np.sqrt(e2[w]).sum() * Ts),
        "ise": float(e2[w].sum() * Ts),
        "effort": float((V[ctrl] ** 2 + W[ctrl] ** 2).sum() * Ts),
        "peak_V": float(np.nanmax(np.abs(V))),
        "peak_W": float(np.nanmax(np.abs(W))),
        "reversing": reversing_share(V),
    }


def reversing_share(V: np.ndarray) -> float:
    """The share of the finite commands V with V < 0 (driving backwards), NaN if none:
    the cost of eq. (25) sees only the position error, so a run that follows the
    reference backwards can cost as little as one that follows it forwards."""
    V = np.asarray(V, dtype=float)
    fin = np.isfinite(V)
    return float((V[fin] < 0).mean()) if fin.any() else float("nan")


def _share(v: float) -> str:
    return "—" if not math.isfinite(v) else f"{100 * v:.1f} %"


# Okabe–Ito colours (distinct for the common colour-vision deficiencies), and a line
# style per controller, so no two controllers rely on colour alone
STYLES = {
    "C1": ("#0072B2", "-"),
    "C2": ("#E69F00", "--"),
    "C3": ("#009E73", "-."),
    "C4": ("#D55E00", (0, (1, 1.2))),
    "C5": ("#CC79A7", (0, (6, 1.5, 1, 1.5, 1, 1.5))),
}
REFERENCE_STYLE = {"color": "k", "ls": (0, (4, 2)), "lw": 1.1, "zorder": 10}
_FLOOR_COST, _FLOOR_ERR = 1e-9, 1e-6
BAND = (0.1, 0.9)  # the disturbance figure's band: 10–90 % of the seeds


def style(label: str) -> dict:
    colour, ls = STYLES.get(label, ("0.3", "-"))
    return {"color": colour, "ls": ls}


def _title(name: str, meta: dict) -> str:
    """The figure title: experiment, plant, reference and the variant (what differs from
    the configured run: --plant and --set), so no two variants share a title."""
    head = f"Experiment '{name}' ({meta.get('plant', '')}, {meta.get('reference', '')})"
    variant = meta.get("variant") or "as configured"
    return f"{head}\nvariant: {variant}"


def _stop(df, meta: dict):
    """The samples up to a diverged run's divergence (the frozen robot after it is not
    data), and the index of the divergence sample (None: the run did not diverge)."""
    if meta.get("status") != "diverged":
        return df, None
    k = int(meta["diverged_at"])
    return df.iloc[: k + 1], k


def _single_run_panels(ax, out: Path, name: str, labels: list[str]) -> dict:
    """Panels (a)–(f) from the per-controller time-series files; returns the last meta."""
    a, b, c, d, e, f = ax
    meta: dict = {}
    for lab in labels:
        df, meta = read_frame(out / experiment_run(name, lab))
        df, k = _stop(df, meta)
        st = style(lab)
        leg = meta.get("legend", lab)
        if k is not None:
            leg += f" [diverged at t = {df['t'].iloc[-1]:.1f} s, curves stop there: ×]"
        back = (df["V"].to_numpy(float)[: len(df) - 1] < 0).nonzero()[0]  # driven backwards
        if back.size:
            leg += f" [reversing in {back.size} samples: ▼]"
        a.plot(df["x"], df["y"], lw=1.3, label=leg, **st)
        b.plot(df["t"], np.maximum(df["cum_cost"], _FLOOR_COST), lw=1.3, **st)
        c.plot(df["t"], np.maximum(np.abs(df["e_x"]), _FLOOR_ERR), lw=1.0, **st)
        d.plot(df["t"], np.maximum(np.abs(df["e_y"]), _FLOOR_ERR), lw=1.0, **st)
        ctrl = df.iloc[:-1] if k is None else df.iloc[:k]  # controls applied before the end
        e.plot(ctrl["t"], ctrl["V"], lw=1.0, **st)
        f.plot(ctrl["t"], ctrl["W"], lw=1.0, **st)
        if k is not None:
            last = df.iloc[-1]
            mark = {"marker": "X", "ms": 9, "color": st["color"], "mec": "k", "zorder": 12}
            a.plot(last["x"], last["y"], **mark)
            b.plot(last["t"], max(last["cum_cost"], _FLOOR_COST), **mark)
            c.plot(last["t"], max(abs(last["e_x"]), _FLOOR_ERR), **mark)
            d.plot(last["t"], max(abs(last["e_y"]), _FLOOR_ERR), **mark)
        if back.size:  # after the curve and its ×, in the run's colour
            a.plot(df["x"].iloc[back], df["y"].iloc[back], "v", ms=3, ls="none",
                   color=st["color"], alpha=0.7, zorder=5)  # fmt: skip
    return meta


def _band(ax, t, rows, st, log=False):
    lo, mid, hi = (rows[q].to_numpy(float) for q in ("q_lo", "q50", "q_hi"))
    if log:
        lo, mid, hi = (np.maximum(v, _FLOOR_COST) for v in (lo, mid, hi))
    ax.fill_between(t, lo, hi, color=st["color"], alpha=0.18, lw=0)
    ax.plot(t, mid, lw=1.3, **st)


def _seeded_panels(ax, out: Path, name: str, labels: list[str]) -> dict:
    """The disturbance experiment over all its seeds: medians with a band, and a box of
    the final costs per controller (not one representative seed)."""
    a, b, c, d, e, f = ax
    band, bmeta = read_frame(out / experiment_band(name))
    metrics, _ = read_frame(out / experiment_metrics(name))
    meta: dict = {}
    boxes, names = [], []
    for lab in labels:
        _, meta = read_frame(out / experiment_run(name, lab))
        st = style(lab)
        q = {k: g.sort_values("t") for k, g in band[band["controller"] == lab].groupby("quantity")}
        t = q["x"]["t"].to_numpy()
        a.plot(q["x"]["q50"], q["y"]["q50"], lw=1.3, label=meta.get("legend", lab), **st)
        _band(b, t, q["cum_cost"], st, log=True)
        _band(c, t, q["e"], st, log=True)
        _band(e, q["V"]["t"].to_numpy(), q["V"], st)
        _band(f, q["W"]["t"].to_numpy(), q["W"], st)
        cost = metrics.loc[metrics["controller"] == lab, "cost"].to_numpy(float)
        fin = cost[np.isfinite(cost)]
        boxes.append(fin if fin.size else np.array([np.nan]))
        div = cost.size - fin.size
        names.append(lab + (f"\n{div} diverged" if div else ""))
    parts = d.boxplot(
        boxes, tick_labels=names, patch_artist=True, widths=0.6, showmeans=True,
        medianprops={"color": "k"},
        meanprops={"marker": "D", "markerfacecolor": "w", "markeredgecolor": "k", "ms": 5},
    )  # fmt: skip
    for patch, lab in zip(parts["boxes"], labels, strict=True):
        patch.set(facecolor=style(lab)["color"], alpha=0.5)
    d.set_yscale("log")
    runs = bmeta.get("runs", "?")
    lo, hi = (int(100 * v) for v in bmeta.get("band", BAND))
    meta = dict(meta, band_note=f"median of {runs} seeds, band {lo}–{hi} %")
    return meta


def symlog_ticks(top: float, linthresh: float = 0.5) -> list[float]:
    """Major ticks of a symmetric-log command axis reaching ±``top``: 0 and ±linthresh
    bounding the linear part (so 0.3 m/s can be read against them), then one per decade up
    to ``top`` (from 10, or 1 alone below 10); never a decade below linthresh, whose
    labels would print on top of 0's."""
    decades = [10.0**j for j in range(0, int(np.log10(max(top, 1.0))) + 1)]
    if len(decades) > 1:  # 1 sits 0.3 decades above 0.5: its label would touch 0.5's
        decades = decades[1:]
    up = [linthresh, *decades]
    return [-v for v in reversed(up)] + [0.0] + up


def _command_scale(axis, linthresh: float = 0.5) -> str:
    """Linear while the commands stay within ±2·linthresh; beyond (wind-up drives them far
    past the others), symmetric log with readable ticks. Returns the title's note."""
    lo, hi = axis.dataLim.intervaly
    top = float(np.nanmax(np.abs([lo, hi]))) if np.isfinite([lo, hi]).all() else 0.0
    if top <= 2 * linthresh:
        return ""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    axis.set_yscale("symlog", linthresh=linthresh, linscale=1.5)  # room for the linear part
    axis.yaxis.set_major_locator(FixedLocator(symlog_ticks(top, linthresh)))
    axis.yaxis.set_minor_locator(NullLocator())
    axis.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    return f" (symlog: linear in ±{linthresh:g})"


def experiment_figure(out_dir: str | Path, name: str, labels: list[str]):
    """The figure of one experiment, not saved (tests read its data): (a) paths, (b)
    cumulative cost, (c)/(d) errors, (e) V and (f) W; one style per controller, the
    reference dashed on top. A diverged run's curves stop at the divergence, marked ×.
    With a ``{name}_band.parquet`` (the disturbance seeds) the panels show the median
    over the seeds with a band, and (d) a box of the final costs per controller."""
    plt = pyplot()
    out = Path(out_dir)
    fig, ax = plt.subplots(3, 2, figsize=(11, 12.5))
    a, b, c, d, e, f = ax.ravel()
    seeded = (out / experiment_band(name)).is_file()
    panels = _seeded_panels if seeded else _single_run_panels
    meta = panels(ax.ravel(), out, name, labels)
    ref, _ = read_frame(out / experiment_run(name, labels[0]))
    a.plot(ref["x_ref"], ref["y_ref"], label="reference", **REFERENCE_STYLE)
    a.plot(ref["x_ref"].iloc[0], ref["y_ref"].iloc[0], "ko", ms=4, zorder=11,
           label="reference start (t = 0)")  # fmt: skip
    note = " (seeds)" if seeded else ""
    a.set(xlabel="x [m]", ylabel="y [m]", title=f"(a) reference and robot paths{note}")
    a.set_aspect("equal", adjustable="datalim")
    b.set_yscale("log")
    b.set(xlabel="t [s]", ylabel="cumulative $C^\\Phi$ [m²]",
          title=f"(b) cost of eq. (25) (log scale){note}")  # fmt: skip
    if seeded:
        c.set_yscale("log")
        c.set(xlabel="t [s]", ylabel="|e| [m]", title=f"(c) position error |e| (log){note}")
        d.set(ylabel="final $C^\\Phi$ [m²] (log)",
              title="(d) final cost over the seeds (box: quartiles, ◇ mean)")  # fmt: skip
    else:
        for axis, comp in ((c, "e_x"), (d, "e_y")):
            axis.set_yscale("log")
            axis.set(xlabel="t [s]", ylabel=f"|{comp}| [m]",
                     title=f"({'c' if comp == 'e_x' else 'd'}) |{comp}| (log scale, floor 1e-6 m)")  # fmt: skip
    scales = {axis: "" if seeded else _command_scale(axis) for axis in (e, f)}
    e.set(xlabel="t [s]", ylabel="V [m/s]", title=f"(e) command V{note}{scales[e]}")
    f.set(xlabel="t [s]", ylabel="W [rad/s]", title=f"(f) command W{note}{scales[f]}")
    for axis in (a, b, c, d, e, f):
        axis.grid(True, alpha=0.3)
    # legend under the panels: inside (a) it would hide the paths
    handles, texts = a.get_legend_handles_labels()
    fig.legend(handles, texts, loc="lower center", ncol=2, fontsize=8, frameon=False)
    title = _title(name, meta) + (f"\n{meta['band_note']}" if seeded else "")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def plot_experiment(out_dir: str | Path, name: str, labels: list[str], fmt: str = "png") -> Path:
    """Write :func:`experiment_figure` as ``{name}.{fmt}`` (png, svg or pdf)."""
    fig = experiment_figure(out_dir, name, labels)
    return save_figure(fig, Path(out_dir) / experiment_figure_name(name, fmt), dpi=110)


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "∞"
    return f"{v:.4g}"


def _experiment_rows(out: Path, name: str) -> tuple[list[dict], dict]:
    """Per-controller numbers of one experiment, read from its Parquet files."""
    rows = []
    extra = {}
    files = sorted(out.glob(experiment_runs_glob(name)))
    for f in files:
        df, meta = read_frame(f)
        Ts = float(meta.get("Ts", df["t"].iloc[1] - df["t"].iloc[0]))
        m = frame_metrics(df, Ts)
        # the engine's convention: +inf for a run that diverged or never reached the
        # trajectory (its window never opened), never a cost of 0
        if meta.get("status") == "diverged" or meta.get("window_start", 0) < 0:
            for k in ("cost", "iae", "ise", "effort"):
                m[k] = math.inf
        row = {"label": meta.get("controller", f.stem.split("_")[-1]), "meta": meta, **m}
        if "segment" in df.columns:
            w = df["in_window"].to_numpy(bool)
            e2 = df["e_x"].to_numpy() ** 2 + df["e_y"].to_numpy() ** 2
            row["per_segment"] = {
                float(r): float(0.5 * e2[w & (df["segment"].to_numpy() == r)].sum())
                for r in sorted(df["segment"].unique())
            }
        rows.append(row)
    mpath = out / experiment_metrics(name)
    if mpath.is_file():
        mdf, mmeta = read_frame(mpath)
        extra = {"metrics": mdf, "meta": mmeta}
    return rows, extra


# The controllers the paper compares in each experiment (C5 is ours).
PAPER_COMPARES = {
    "square": ("C1", "C2", "C3"),
    "disturbance": ("C1", "C2", "C3"),
    "circles": ("C1", "C2", "C3", "C4"),
}


def _claims(name: str, costs: dict[str, float]) -> list[str]:
    out = []
    li = [c for c in ("C1", "C2", "C3") if c in costs]
    paper = {c: costs[c] for c in PAPER_COMPARES.get(name, LABELS) if c in costs}
    if "C3" in paper and len(paper) > 1:
        best = min(paper, key=paper.get)
        holds = best == "C3"
        out.append(
            f"C3 has the lowest cost of the paper's controllers ({', '.join(paper)}): "
            f"**{'holds' if holds else 'does not hold'}** (lowest: {best}, {_fmt(paper[best])})"
        )
    if len(costs) > len(paper) and "C3" in costs:
        best = min(costs, key=costs.get)
        out.append(
            f"lowest cost of all controllers run ({', '.join(costs)}): {best} ({_fmt(costs[best])})"
        )
    if len(li) >= 2:
        seq = [costs[c] for c in li]
        holds = all(a > b for a, b in zip(seq, seq[1:], strict=False))
        out.append(
            f"cost falls as p rises ({' > '.join(li)}: {', '.join(_fmt(v) for v in seq)}): "
            f"**{'holds' if holds else 'does not hold'}**"
        )
    if name == "circles" and "C2" in costs and "C4" in costs:
        r = costs["C4"] / costs["C2"] if costs["C2"] > 0 else math.inf
        holds = 1 / CLOSE_RATIO <= r <= CLOSE_RATIO
        out.append(
            f"C4 close to C2 (final costs within a factor {CLOSE_RATIO:g} of each other): "
            f"**{'holds' if holds else 'does not hold'}** (C4/C2 = {_fmt(r)})"
        )
    return out


_INTRO = [
    "# Section 5 experiments — summary",
    "",
    "Generated by `linterp experiment` from the Parquet files in this directory "
    "(every number below is recomputed from them). Metrics over the cost window: "
    "cost = C^Φ of eq. (25) in m², IAE = Σ|e|·Ts in m·s, ISE = Σ|e|²·Ts in m²·s, "
    "effort = Σ(V² + W²)·Ts; peak |V| (m/s) and |W| (rad/s) of the commands over the run; "
    "reversing = the share of the run's samples with V < 0 (the robot driven backwards, "
    "which the cost does not see).",
    "",
]
_METRIC_COLUMNS = ("cost", "iae", "ise", "effort", "peak_V", "peak_W")


def _scenario_lines(name: str, meta0: dict) -> list[str]:
    lines = [f"## {name}", ""]
    sc = meta0.get("scenario", {})
    if sc:
        lines.append("Scenario: " + "; ".join(f"{k} = {v}" for k, v in sc.items()) + ".")
        lines.append("")
    # a contact solver's release changes every cost: name the MuJoCo that computed them
    mj = meta0.get("versions", {}).get("mujoco")
    built = f" (MuJoCo {mj})" if mj else ""
    lines.append(f"Plant: `{meta0.get('plant')}`{built}; reference: {meta0.get('reference')}.")
    lines.append("")
    return lines


def _spread(v: np.ndarray) -> str:
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return "∞"
    return f"{_fmt(fin.mean())} ± {_fmt(fin.std())} [{_fmt(fin.min())}, {_fmt(fin.max())}]"


def _seed_shares(name: str, mdf) -> list[str]:
    """Per-seed orderings, a sturdier statement than the means."""
    lines = []
    piv = mdf.pivot(index="seed", columns="controller", values="cost")
    if {"C1", "C2", "C3"} <= set(piv.columns):
        share = float(((piv["C1"] > piv["C2"]) & (piv["C2"] > piv["C3"])).mean())
        lines.append(f"Seeds with C1 > C2 > C3 in cost: {share:.0%}.")
    cmp_ = [c for c in PAPER_COMPARES[name] if c in piv.columns]
    if "C3" in cmp_ and len(cmp_) > 1:
        share3 = float((piv[cmp_].idxmin(axis=1) == "C3").mean())
        lines.append(f"Seeds where C3 has the lowest cost of {', '.join(cmp_)}: {share3:.0%}.")
    return lines


def _seeded_table(name: str, rows: list[dict], extra: dict) -> tuple[list[str], dict]:
    """The disturbance experiment: statistics over the seeds, and the mean cost per label."""
    mdf, mmeta = extra["metrics"], extra["meta"]
    M = int(mmeta.get("runs", mdf["seed"].nunique()))
    lines = [
        f"{M} seeds ({mmeta.get('draws')}), δ_V, δ_W ~ U(−{mmeta.get('bound')}, "
        f"{mmeta.get('bound')}); mean ± standard deviation [min, max] over the seeds; "
        "the figure shows every seed (medians, a 10–90 % band and a box of the final costs); "
        f"the time-series files hold seed {mmeta.get('representative')} "
        "(the seed whose costs are nearest the per-controller medians).",
        "",
        "| controller | diverged | cost | IAE | ISE | effort | peak abs V | peak abs W | reversing |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    costs = {}
    for row in rows:
        lab = row["label"]
        sub = mdf[mdf["controller"] == lab]
        cells = [_spread(sub[k].to_numpy(float)) for k in _METRIC_COLUMNS]
        cells.append(_seeded_reversing(sub, row))
        ndiv = int((sub["status"] != "ok").sum())
        costs[lab] = float(sub["cost"].mean()) if ndiv == 0 else math.inf
        lines.append(f"| {lab} | {ndiv}/{len(sub)} | " + " | ".join(cells) + " |")
    lines.append("")
    lines += _seed_shares(name, mdf)
    lines.append("")
    return lines, costs


def _seeded_reversing(sub, row: dict) -> str:
    """Mean [min, max] over the seeds of the reversing share; files written before the
    metrics held it give the share of the seed whose time series is stored."""
    if "reversing_share" in sub:
        v = sub["reversing_share"].to_numpy(float)
        return f"{_share(v.mean())} [{_share(v.min())}, {_share(v.max())}]"
    return f"{_share(row['reversing'])} (the stored seed)"


def _reversing_of(rows: list[dict], extra: dict) -> dict[str, float]:
    """Per label: the reversing share of the run, or its mean over the seeds."""
    out = {r["label"]: r["reversing"] for r in rows}
    mdf = extra.get("metrics")
    if mdf is not None and "reversing_share" in mdf:
        out |= mdf.groupby("controller")["reversing_share"].mean().to_dict()
    return out


def _run_status(meta: dict) -> str:
    st = meta.get("status", "ok")
    if st == "diverged":
        return f"diverged at sample {meta.get('diverged_at')}"
    if meta.get("window_start", 0) < 0:
        return "never reached the trajectory"
    return st


def _segment_table(rows: list[dict]) -> list[str]:
    radii = list(rows[0]["per_segment"])
    lines = [
        "Cost per circle (eq. 25 summed over the samples on each circle):",
        "",
        "| controller | " + " | ".join(f"r = {r:g} m" for r in radii) + " |",
        "|---|" + "---|" * len(radii),
    ]
    for row in rows:
        cells = " | ".join(_fmt(row["per_segment"][r]) for r in radii)
        lines.append(f"| {row['label']} | {cells} |")
    lines.append("")
    return lines


def _single_run_table(rows: list[dict]) -> tuple[list[str], dict]:
    """One run per controller: its status and metrics, and the final cost per label."""
    lines = [
        "| controller | status | cost | IAE | ISE | effort | peak abs V | peak abs W | reversing |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        cells = " | ".join(_fmt(row[k]) for k in _METRIC_COLUMNS)
        cells += f" | {_share(row['reversing'])}"
        lines.append(f"| {row['label']} | {_run_status(row['meta'])} | {cells} |")
    lines.append("")
    if any("per_segment" in r for r in rows):
        lines += _segment_table(rows)
    return lines, {r["label"]: r["cost"] for r in rows}


def _experiment_section(name: str, rows: list[dict], extra: dict):
    """(lines, claim costs, what the costs are, claims) of one experiment."""
    lines = _scenario_lines(name, rows[0]["meta"])
    if "metrics" in extra:
        table, costs = _seeded_table(name, rows, extra)
        what = "mean cost over the seeds"
    else:
        table, costs = _single_run_table(rows)
        what = "final cost"
    lines += table
    claims = _claims(name, costs)
    if claims:
        lines += [f"Paper's claims here ({what}):", ""]
        lines += [f"- {c}" for c in claims]
        lines.append("")
    lines += [f"![{name}]({experiment_figure_name(name)})", ""]
    return lines, costs, what, claims


def _gains_seen(rows: list[dict], gains: dict[str, tuple[str, str]]) -> None:
    for row in rows:
        g = (row["meta"].get("legend", row["label"]), row["meta"].get("source", ""))
        if gains.setdefault(row["label"], g) != g:
            gains[row["label"]] = ("differs between experiments: see the Parquet metadata", "")


def _headline_table(headline: dict[str, tuple[dict, str]], reversing: dict) -> list[str]:
    labs = [lab for lab in LABELS if any(lab in c for c, _ in headline.values())]
    lines = [
        "## Cost C^Φ of eq. (25) per experiment",
        "",
        "| experiment | " + " | ".join(labs) + " |",
        "|---|" + "---|" * len(labs),
    ]
    for name, (costs, what) in headline.items():
        cells = [_fmt(costs[lab]) if lab in costs else "—" for lab in labs]
        lines.append(f"| {name} ({what}) | " + " | ".join(cells) + " |")
    lines += ["", "Share of the samples with V < 0 (driven backwards; the disturbance "
              "experiment: mean over the seeds):", "",
              "| experiment | " + " | ".join(labs) + " |", "|---|" + "---|" * len(labs)]  # fmt: skip
    for name, rev in reversing.items():
        cells = [_share(rev[lab]) if lab in rev else "—" for lab in labs]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def write_summary(out_dir: str | Path, experiments=EXPERIMENTS) -> Path:
    """``summary.md`` for every experiment with files in ``out_dir``; all numbers are
    recomputed from the Parquet files (time series, and the per-seed metrics of the
    disturbance experiment)."""
    out = Path(out_dir)
    lines, body, verdicts = list(_INTRO), [], []
    gains: dict[str, tuple[str, str]] = {}
    headline: dict[str, tuple[dict, str]] = {}
    reversing: dict[str, dict] = {}
    for name in experiments:
        rows, extra = _experiment_rows(out, name)
        if not rows:
            continue
        _gains_seen(rows, gains)
        section, costs, what, claims = _experiment_section(name, rows, extra)
        body += section
        headline[name] = (costs, what)
        reversing[name] = _reversing_of(rows, extra)
        verdicts += [f"- {name}: {c}" for c in claims]
    if gains:
        lines += ["## Controllers", "", "| controller | gains | source |", "|---|---|---|"]
        lines += [
            f"| {lab} | {cell(leg)} | {cell(src)} |" for lab, (leg, src) in sorted(gains.items())
        ]
        lines.append("")
    if headline:
        lines += _headline_table(headline, reversing)
    lines += body
    if verdicts:
        lines += ["## All claims", ""] + verdicts + [""]
    target = out / EXPERIMENT_SUMMARY
    with atomic_path(target) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")
    return target
