"""``linterp tune --method sobol|cmaes|tpe`` (and ``--complex-pair``): a search on the
run's scenario, two tables per p — the candidates, as ``linterp tune`` writes them, and
the history every method writes (docs/optimisers.md). The random search's history is
written beside its usual table by ``tune``; the search itself is
:mod:`linterp.tuning.search`."""

from __future__ import annotations

from pathlib import Path

import typer

from ._progress import progress_bar

__all__ = ["search_locked", "write_random_history", "history_meta"]


def history_meta(spec, method: str, budget: int, **more) -> dict:
    """What a history's metadata records: the run, the method, the box and the budget."""
    return {
        "controller": spec.controller, "p": spec.p, "v_law": spec.v_law, "seed": spec.seed,
        "method": method, "budget": budget, "draw_columns": spec.draw_columns,
        "ranges": {k: list(v) for k, v in spec.ranges.items()}, "config": spec.config.data,
        "scenario": spec.scenario.name, **more,
    }  # fmt: skip


def write_random_history(spec, table_path: Path) -> Path:
    """The random search's history, from its finished results table (row group by row
    group: memory does not grow with n)."""
    from ..io.tables import stream_history

    gains = ["k", *(f"K{j + 1}" for j in range(spec.p))] if spec.controller == "li" else []
    target = table_path.with_name(table_path.stem + "_history.parquet")
    return stream_history(
        table_path, spec.draw_columns, gains, history_meta(spec, "random", spec.n), target
    )


def _stem(spec, method: str, pair: bool) -> str:
    from ..io.names import search_stem

    return search_stem(spec.p, spec.v_law, spec.controller, method, pair)


def search_locked(specs, out_dir: Path, method: str, *, pair: bool, overwrite: bool,
                  population: int | None = None, show: bool = False) -> None:  # fmt: skip
    """Run ``method`` for every spec (its n is the budget); write both tables per p.
    ``show``: a progress bar of the candidates evaluated, batch by batch."""
    from ..io.results import check_new_files, write_history, write_tune
    from ..tuning.search import history_columns, search_single

    stems = [out_dir / _stem(spec, method, pair) for spec in specs]
    check_new_files([f"{s}{x}.parquet" for s in stems for x in ("", "_history")],
                    overwrite=overwrite)  # fmt: skip
    for spec, stem in zip(specs, stems, strict=True):
        with progress_bar(show, f"p={spec.p} {method}", spec.n) as bar:
            res, trace = search_single(spec, method, spec.n, population, progress=bar)
        res.extra.update(draw_columns=spec.draw_columns, draws=f"method {method}")
        path = write_tune(res, out_dir, stem.name + ".parquet")
        hist = history_columns(trace, spec.draw_columns, seed=spec.seed,
                               gain_columns=res.param_columns)  # fmt: skip
        write_history(hist, history_meta(spec, method, spec.n), f"{stem}_history.parquet")
        typer.echo(_search_summary(res, trace, path))


def _search_summary(res, trace, path: Path) -> str:
    import numpy as np

    b = int(np.argmin(trace.cost))
    params = ", ".join(f"{c}={res.columns[c][b]:.6g}" for c in res.param_columns)
    draws = ",".join(f"{v:.6g}" for v in res.draws[b])
    n_div = int(res.diverged.sum())
    return "\n".join([
        f"tune {res.controller} p={res.p}  method={trace.method}  budget={res.n}  "
        f"seed={res.seed}  v_law={res.v_law}  scenario={res.scenario}",
        f"  best    C^Φ = {trace.cost[b]:.6g}  (candidate {b}, batch {trace.batch[b]}; {params}; "
        f"{'/'.join(res.draw_columns)} = {draws})",
        f"  diverged    {n_div}/{res.n}",
        f"  wall time   {res.wall_time:.2f} s",
        f"  wrote       {path} and {path.stem}_history.parquet",
    ])  # fmt: skip
