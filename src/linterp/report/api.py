"""``report``: what ``linterp report`` does, as a keyword-only function."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

__all__ = ["report"]


def report(
    *,
    results: str | Path = "results",
    out: str | Path = "results/report",
    paper_law: bool = True,
    robust: bool = True,
    log: Callable[[str], None] | None = None,
) -> Path:
    """Table 1 and Fig. 2 of the paper from the tuning tables in ``results``:
    ``report.md``, ``report.html`` and the figures in ``out``; with ``paper_law`` the
    literal 'paper' V law's tables (``tune_li_paper_p*.parquet``) are included, with
    ``robust`` the robust-tuning section from ``results/robust``. Reads files only.
    Returns the path of ``report.md``."""
    from .table1 import make_report

    return make_report(Path(results), Path(out), paper_law=paper_law, robust=robust, log=log)
