"""``linterp report``: Table 1 and Fig. 2 from the tuning results (reads files only)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["report"]


def report(
    results: Annotated[Path, typer.Option(help="Directory with tune_li_lsq_p*.parquet.")] = Path(
        "results"
    ),
    out: Annotated[Path, typer.Option(help="Directory for report.md and figures.")] = Path(
        "results/report"
    ),
    paper_law: Annotated[
        bool,
        typer.Option(
            help="Include the literal 'paper' V law from tune_li_paper_p*.parquet (make them with "
            "'linterp tune --v-law paper', same config, seed and n as the stable files)."
        ),
    ] = True,
    robust: Annotated[
        bool,
        typer.Option(
            help="Add the 'Robust tuning' section from RESULTS/robust when it holds robust "
            "tuning or validation files (make robust); --no-robust leaves it out (the margins "
            "and the RESULTS/evaluation section stay)."
        ),
    ] = True,
):
    """Table 1 and Fig. 2 of the paper from the tuning results: report.md, report.html, PNGs."""
    from ..report.api import report as run

    # the report logs each file it writes: report.md, report.html and every figure
    run(results=results, out=out, paper_law=paper_law, robust=robust, log=typer.echo)
