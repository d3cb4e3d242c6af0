"""The benchmark's leaderboard: tables, paired statistics, figures and one HTML page.

:func:`write_leaderboard` reads what ``linterp benchmark`` leaves in its output directory
(``matrix.parquet``, ``tuning.parquet`` and ``benchmark.json``, as DataFrames and a dict)
and writes, all at once or not at all, ``leaderboard.parquet`` (one row per test set,
plant, scope and controller; :mod:`linterp.report.board_stats`), ``pairwise.parquet``
(every pair's Wilcoxon test with Holm's correction), ``leaderboard.md``, the
self-contained ``leaderboard.html`` (sortable tables, figures embedded) and the figures
``ecdf.png``, ``failure.png``, ``pareto.png``, ``heatmap.png`` and ``winloss.png``.
docs/leaderboard.md explains every column and figure.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .._files import staged_dir
from ..errors import LinterpError

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["OUTPUTS", "leaderboard_from_dir", "write_leaderboard"]

OUTPUTS = ("leaderboard.parquet", "pairwise.parquet", "leaderboard.md", "leaderboard.html",
           "ecdf.png", "failure.png", "pareto.png", "heatmap.png", "winloss.png")  # fmt: skip


# the leaderboard's tables have 15 columns: a wider page, and numbers kept on one line
_WIDE = "body { max-width: 110rem; } td { white-space: nowrap; }"


def _check_options(alpha: float, confidence: float, min_pairs: int) -> None:
    if not 0 < alpha < 1:
        raise LinterpError(f"alpha must be in (0, 1); got {alpha!r}", param="alpha")
    if not 0.5 < confidence < 1:
        raise LinterpError(
            f"confidence must be in (0.5, 1); got {confidence!r}", param="confidence"
        )
    if isinstance(min_pairs, bool) or not isinstance(min_pairs, int) or min_pairs < 2:
        raise LinterpError(f"min_pairs must be an int >= 2; got {min_pairs!r}", param="min_pairs")


def _write_tables(board, pairs, stage: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    for df, name in ((board, "leaderboard.parquet"), (pairs, "pairwise.parquet")):
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), stage / name)


def _write_figures(matrix, board, pairs, stage: Path, alpha: float, confidence: float) -> None:
    from .board_figures import (
        ecdf_figure,
        failure_figure,
        heatmap_figure,
        pareto_figure,
        winloss_figure,
    )

    ecdf_figure(matrix, stage / "ecdf.png")
    failure_figure(board, stage / "failure.png", confidence)
    pareto_figure(board, stage / "pareto.png")
    heatmap_figure(board, stage / "heatmap.png")
    winloss_figure(pairs, board, stage / "winloss.png", alpha)


def write_leaderboard(
    matrix: pd.DataFrame,
    tuning: pd.DataFrame,
    out_dir: Path,
    meta: dict,
    *,
    alpha: float = 0.05,
    confidence: float | None = None,
    min_pairs: int = 6,
) -> list[Path]:
    """Write the leaderboard of a benchmark into ``out_dir`` (:data:`OUTPUTS`) and return
    their paths. ``alpha`` is the family-wise level of the paired tests (Holm), the
    failure intervals are at ``confidence`` (default: ``meta["confidence"]``, else 0.95),
    and a scenario family gets its own paired tests when it has ``min_pairs`` scenarios.
    Every file is written in a staging directory and renamed into ``out_dir`` at the end:
    an error leaves none of them (nor ``out_dir``, when this call created it)."""
    from .board_page import leaderboard_markdown
    from .board_stats import add_win_counts, leaderboard_table, pairwise_table
    from .html import markdown_to_html

    if confidence is None:
        confidence = float(meta.get("confidence", 0.95))
    _check_options(alpha, confidence, min_pairs)
    board = leaderboard_table(matrix, tuning, confidence)
    pairs = pairwise_table(matrix, alpha, min_pairs)
    board = add_win_counts(board, pairs)
    out_dir = Path(out_dir)
    with staged_dir(out_dir, what="out") as stage:
        _write_tables(board, pairs, stage)
        _write_figures(matrix, board, pairs, stage, alpha, confidence)
        text = leaderboard_markdown(board, pairs, meta, alpha, confidence)
        (stage / "leaderboard.md").write_text(text, encoding="utf-8")
        page = markdown_to_html(text, stage, "Benchmark leaderboard")
        page = page.replace("</head>", f"<style>{_WIDE}</style>\n</head>", 1)
        (stage / "leaderboard.html").write_text(page, encoding="utf-8")
    return [out_dir / name for name in OUTPUTS]


def leaderboard_from_dir(
    directory: str | Path, out: str | Path | None = None, **options
) -> list[Path]:
    """The leaderboard of a finished benchmark directory (``matrix.parquet``,
    ``tuning.parquet`` and ``benchmark.json``, as ``linterp benchmark`` writes them), into
    ``out`` (default: the same directory); ``options`` go to :func:`write_leaderboard`."""
    import json

    import pandas as pd

    d = Path(directory)
    for name in ("matrix.parquet", "tuning.parquet", "benchmark.json"):
        if not (d / name).is_file():
            raise LinterpError(f"directory '{d}' has no {name}; is it a benchmark's --out?",
                               param="directory")  # fmt: skip
    meta = json.loads((d / "benchmark.json").read_text(encoding="utf-8"))
    matrix = pd.read_parquet(d / "matrix.parquet")
    tuning = pd.read_parquet(d / "tuning.parquet")
    return write_leaderboard(matrix, tuning, Path(out) if out is not None else d, meta, **options)
