"""``linterp search``: a search method on the run's scenario (docs/optimisers.md).

Two tables per p: the candidates, as ``linterp tune`` writes them, and the history every
method writes. A thin command over :func:`linterp.api.search`; ``--method random`` is the
paper's random search, which is ``linterp tune`` itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt
from ._options import (
    ChunkOpt,
    ControllerOpt,
    JobsOpt,
    LocalBackend,
    LocalBackendOpt,
    Method,
    OverwriteOpt,
    PairOpt,
    POpt,
    QuietOpt,
    RootsOpt,
    SeedOpt,
    VLawOpt,
    value,
)
from .tune import bars, run_guard, tune_summary

__all__ = ["search"]


def search_summary(run) -> str:
    """The lines printed for a finished p of a search."""
    import numpy as np

    if not hasattr(run, "trace"):  # --method random: tune's run
        return tune_summary(run)
    res, trace, path = run.result, run.trace, run.path
    b = int(np.argmin(trace.cost))
    params = ", ".join(f"{c}={res.columns[c][b]:.6g}" for c in res.param_columns)
    draws = ",".join(f"{v:.6g}" for v in res.draws[b])
    n_div = int(res.diverged.sum())
    return "\n".join([
        f"search {res.controller} p={res.p}  method={trace.method}  budget={res.n}  "
        f"seed={res.seed}  v_law={res.v_law}  scenario={res.scenario}",
        f"  best    C^Φ = {trace.cost[b]:.6g}  (candidate {b}, batch {trace.batch[b]}; {params}; "
        f"{'/'.join(res.draw_columns)} = {draws})",
        f"  diverged    {n_div}/{res.n}",
        f"  wall time   {res.wall_time:.2f} s",
        f"  wrote       {path} and {path.stem}_history.parquet",
    ])  # fmt: skip


_Method = Annotated[
    Method,
    typer.Option(
        help="Search method: scrambled Sobol points, CMA-ES, Optuna's TPE, or the paper's "
        "random draws (docs/optimisers.md)."
    ),
]
_Budget = Annotated[int | None, typer.Option(min=1, help="Candidates per p (default tuning.n).")]
_Out = Annotated[
    Path, typer.Option(help="Directory for tune_li_{v_law}_p{p}_{method}[_pair][_history].parquet.")
]


def search(
    p: POpt,
    method: _Method = Method.sobol,
    budget: _Budget = None,
    roots: RootsOpt = None,
    complex_pair: PairOpt = False,
    seed: SeedOpt = None,
    jobs: JobsOpt = 2,
    config: ConfigOpt = DEFAULT_CONFIG,
    out: _Out = Path("results"),
    v_law: VLawOpt = None,
    chunk_size: ChunkOpt = None,
    backend: LocalBackendOpt = LocalBackend.loky,
    controller: ControllerOpt = None,
    sets: SetOpt = None,
    quiet: QuietOpt = False,
    overwrite: OverwriteOpt = False,
):
    """Search the gains with Sobol points, CMA-ES or TPE on the run's scenario: two tables per p."""
    from ..api import search as run

    with run_guard():
        run(p=p, method=method.value, budget=budget, roots=value(roots),
            complex_pair=complex_pair, seed=seed, config=config, sets=sets or (), out=out,
            v_law=value(v_law), controller=value(controller), jobs=jobs,
            chunk_size=chunk_size, backend=backend.value, overwrite=overwrite,
            progress=bars(quiet), on_result=lambda r: typer.echo(search_summary(r)))  # fmt: skip
