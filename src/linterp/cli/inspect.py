"""``linterp configs``, ``linterp plot`` and ``linterp compare``: look at what exists.

``configs`` lists the packaged scenarios and scenario sets and prints the configuration
reference; ``plot`` draws a saved run (``simulate --out``, an experiment's time series)
or a tuning table; ``compare`` sets cost distributions of tuning tables side by side, with a
Mann–Whitney U test and an effect size against the first file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import LinterpError

__all__ = ["compare", "configs", "plot"]


def configs(
    reference: Annotated[
        bool, typer.Option("--reference/--no-reference", help="Also print the config reference.")
    ] = True,
):
    """List the packaged scenarios and scenario sets and print the configuration reference.

    The packaged configs work as --config configs/NAME.toml from any directory, the
    scenario sets as --scenario-set NAME."""
    from ..scenario.config import PACKAGED_CONFIGS, load_config
    from ..scenario.schema import default_schema

    typer.echo("Packaged scenarios (--config configs/NAME.toml):")
    for path in sorted(PACKAGED_CONFIGS.glob("*.toml")):
        try:
            cfg = load_config(path)
            scen = cfg.get("scenario.name") or "-"
            desc = cfg.get("scenario.description") or ""
        except LinterpError:  # the experiments configs hold other sections
            scen, desc = "-", "Sec. 5 experiments (linterp experiment --config ...)"
        typer.echo(f"  configs/{path.name:<24} {scen:<10} {desc}")
    _list_scenario_sets()
    if reference:
        typer.echo("\nConfiguration reference (every key, checked before any work):\n")
        typer.echo(default_schema().table())


def _list_scenario_sets() -> None:
    """The packaged scenario sets, each with its description, and how to use them."""
    from ..scenario.sets import load_scenario_set, packaged_sets

    typer.echo("\nPackaged scenario sets (--scenario-set NAME):")
    for name in packaged_sets():
        typer.echo(f"  {name:<10} {load_scenario_set(name).description}")
    typer.echo(
        "  robust tuning:   linterp robust --p 2 --scenario-set NAME\n"
        "  held-out check:  linterp validate --gains FILE --scenario-set NAME\n"
        "  (or a TOML file of your own in place of NAME; see docs/scenario-sets.md)"
    )


_RUN_COLUMNS = ("t", "x", "y", "theta", "x_ref", "y_ref", "V", "W")


def _read_csv(path: Path):
    """A saved run's CSV, or one line saying why it is not one."""
    import pandas as pd

    try:
        return pd.read_csv(path)
    except Exception as exc:  # empty, binary, NUL bytes, ragged rows: pandas' own types
        raise LinterpError(f"run '{path}' is not a readable CSV: {exc}", param="run") from None


def _check_run(path: Path, df, meta: dict) -> None:
    """The columns of ``simulate --out`` as finite numbers (V, W may be NaN at the last
    sample, where no command is applied), two samples at least, and metadata of the
    right types."""
    import numpy as np
    import pandas as pd

    missing = [c for c in _RUN_COLUMNS if c not in df.columns]
    if missing:
        raise LinterpError(
            f"run '{path}' lacks columns {missing} (a saved run has those of "
            "'linterp simulate --out')",
            param="run",
        )
    if len(df) < 2:
        raise LinterpError(
            f"run '{path}' has {len(df)} samples; a run needs 2 at least", param="run"
        )
    for c in _RUN_COLUMNS:
        if not pd.api.types.is_numeric_dtype(df[c]):
            raise LinterpError(f"run '{path}': column '{c}' is not numbers", param="run")
        v = df[c].to_numpy(float)[: -1 if c in ("V", "W") else None]
        if not np.isfinite(v).all():
            raise LinterpError(f"run '{path}': column '{c}' is not finite everywhere", param="run")
    for key, kind in (("diverged_at", int), ("window_start", int), ("cost", float),
                      ("legend", str)):  # fmt: skip
        v = meta.get(key)
        ok = isinstance(v, kind) or (kind is float and isinstance(v, int))
        if v is not None and (not ok or isinstance(v, bool)):
            raise LinterpError(f"run '{path}': metadata '{key}' is {v!r}", param="run")


def _run_result(path: Path, df, meta: dict):
    """A :class:`SimulationResult` of one saved run (its per-step table)."""
    import numpy as np

    from ..core.engine import SimulationResult

    _check_run(path, df, meta)
    n = len(df) - 1
    div = int(meta.get("diverged_at", -1))
    cost = float(meta.get("cost", df["cum_cost"].iloc[-1] if "cum_cost" in df else np.nan))
    states = df[["x", "y", "theta"]].to_numpy(float)[:, :, None]
    return SimulationResult(
        Ts=float(df["t"].iloc[1] - df["t"].iloc[0]),
        n_steps=n,
        x_ref=df["x_ref"].to_numpy(float),
        y_ref=df["y_ref"].to_numpy(float),
        states=states,
        V=df["V"].to_numpy(float)[:n, None],
        W=df["W"].to_numpy(float)[:n, None],
        diverged_at=np.array([div]),
        window_start=np.array([int(meta.get("window_start", 0))]),
        values={
            m: np.array([cost if m == "cost" else np.nan]) for m in ("cost", "iae", "ise", "effort")
        },
    ), meta


def _check_plot_paths(run: Path, target: Path) -> None:
    import os

    if run.is_dir():
        raise LinterpError(f"run '{run}' is a directory; give a saved run file", param="run")
    if not run.is_file():
        raise LinterpError(f"run '{run}' does not exist", param="run")
    if target.exists() and os.path.samefile(run, target):
        raise LinterpError(
            f"out '{target}' is the run itself; give another figure file", param="out"
        )


def plot(
    run: Annotated[Path, typer.Argument(help="A saved run (.parquet/.csv) or a tuning table.")],
    out: Annotated[
        Path | None, typer.Option(help="Figure file (.png, .svg or .pdf); default RUN.png.")
    ] = None,
):
    """Plot a saved run (path, errors, commands) or a tuning table's costs (Fig. 2 style)."""
    from .._files import ensure_writable_file
    from ..io.kinds import read_table
    from ..report.plots import fig2, figure_format, plot_run

    target = out or run.with_suffix(".png")
    _check_plot_paths(run, target)
    figure_format(target, "--out")
    ensure_writable_file(target)
    if run.suffix.lower() == ".csv":
        df, meta = _read_csv(run), {}
    else:
        table = read_table(run, ("montecarlo", "search", "run", "experiment"), "run")
        df, meta = table.df, table.meta
        if table.kind.name in ("montecarlo", "search"):  # a tuning table: Fig. 2 of its costs
            title = f"{run.name}: controller {meta['controller']}, v_law {meta['v_law']}"
            typer.echo(f"wrote {fig2({meta['p']: table.costs()}, target, title)}")
            return
    res, meta = _run_result(run, df, meta)
    title = meta.get("legend") or run.name
    typer.echo(f"wrote {plot_run(res, target, title=title)}")


def _effect(a, b) -> tuple[float, float, float]:
    """(U, p, A12) of two cost samples: Mann–Whitney U (two-sided) and Vargha–Delaney
    A12 = P(cost of A < cost of B) + ½ P(tie) — 0.5 is no effect, 1 is A always lower.
    Diverged runs (+inf) rank above every finite cost."""
    from scipy.stats import mannwhitneyu

    res = mannwhitneyu(b, a, alternative="two-sided")
    a12 = float(res.statistic) / (len(a) * len(b))  # U of b: pairs where b > a (+ ½ ties)
    return float(res.statistic), float(res.pvalue), a12


def _row(label: str, cost) -> str:
    import numpy as np

    fin = cost[np.isfinite(cost)]
    with np.errstate(invalid="ignore"):  # all +inf: inf - inf inside the interpolation
        q1, med, q3 = np.percentile(cost, [25, 50, 75]) if cost.size else (np.nan,) * 3
    best = f"{fin.min():.4g}" if fin.size else "inf"
    return (
        f"  {label:<30} n={cost.size:<6} diverged={cost.size - fin.size:<5} "
        f"min={best:<10} median={med:.4g}  IQR=[{q1:.4g}, {q3:.4g}]"
    )


def compare(
    files: Annotated[list[Path], typer.Argument(help="Two or more tuning tables (.parquet).")],
    plot: Annotated[
        Path | None, typer.Option(help="Box plot of the costs (.png, .svg or .pdf).")
    ] = None,
):
    """Cost distributions side by side, with a Mann–Whitney test and an effect size.

    Each file is tested against the first: Mann–Whitney U (two-sided) and the
    Vargha–Delaney A12; both are rank based, so diverged runs count as the worst costs."""
    from ..io.kinds import read_table

    if len(files) < 2:
        raise LinterpError("compare needs at least two tuning files", param="files")
    if plot is not None:
        from .._files import ensure_writable_file
        from ..report.plots import figure_format

        figure_format(plot, "--plot")
        ensure_writable_file(plot, "--plot")
    accept = ("montecarlo", "search", "gains", "candidates")
    tables = {f: read_table(f, accept, "files") for f in files}
    costs = {f: t.costs() for f, t in tables.items()}
    labels = unique_labels(files)
    kinds = {f: cost_kind(t.meta, t.objective) for f, t in tables.items()}
    if len(set(kinds.values())) > 1:
        typer.echo(
            "warning: the files' costs are different quantities ("
            + "; ".join(f"{labels[f]}: {k}" for f, k in kinds.items())
            + "); their ranks are compared as they are",
            err=True,
        )
    typer.echo("Costs C^Φ (eq. 25):" if set(kinds.values()) == {"C^Φ"} else "Costs:")
    for f, c in costs.items():
        typer.echo(_row(labels[f], c))
    first = files[0]
    typer.echo(f"Against {labels[first]} (Mann–Whitney U, two-sided; A12 = P(first < other)):")
    for f in files[1:]:
        u, p, a12 = _effect(costs[first], costs[f])
        typer.echo(f"  {labels[f]:<30} U={u:.6g}  p={p:.3g}  A12={a12:.3f}")
    if plot is not None:
        typer.echo(f"wrote {_compare_plot({labels[f]: c for f, c in costs.items()}, plot)}")


def unique_labels(files: list[Path]) -> dict[Path, str]:
    """A label per file: its name, with as many parent directories as it takes for no two
    files to share one (a/tune_li_lsq_p2.parquet, b/tune_li_lsq_p2.parquet)."""
    parts = {f: Path(f).resolve().parts for f in files}
    for depth in range(1, max(len(p) for p in parts.values()) + 1):
        labels = {f: "/".join(p[-depth:]) for f, p in parts.items()}
        if len(set(labels.values())) == len(set(parts.values())):
            return labels
    return {f: str(f) for f in files}


def cost_kind(meta: dict, column: str = "cost") -> str:
    """What a table's compared column holds: C^Φ of eq. (25) (a tuning table), or a
    robust objective over scenarios (a gains file exported from robust tuning, or a
    candidates table's ``objective``)."""
    obj = meta.get("exported_objective")
    if obj is None and column == "objective":
        obj = meta.get("objective", "objective")
    return "C^Φ" if obj is None else f"{obj} of the per-scenario {meta.get('cost', 'reach')} cost"


def _compare_plot(costs: dict, target: Path) -> Path:
    import numpy as np

    from ..report.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(1.8 * len(costs) + 2, 4))
    data = [c[np.isfinite(c)] for c in costs.values()]
    names = [f"{lab}\n{int((~np.isfinite(c)).sum())} diverged" for lab, c in costs.items()]
    ax.boxplot(data, tick_labels=names, showmeans=True)
    ax.set_yscale("log")
    ax.set_ylabel(r"$C^{\Phi}$ [m²] (log; diverged runs not drawn)")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, target)
