"""``tune`` (Monte Carlo, paper Sec. 4.1) and ``search`` (the other search methods)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ._common import DEFAULT_CONFIG, bar, config_of, ps_of, say

__all__ = ["SearchRun", "TuneRun", "search", "tune"]


@dataclass
class TuneRun:
    """One p of ``tune``: the written table and the run's summary (best, median, …)."""

    path: Path
    summary: object  # a linterp.tuning.summary.TuneSummary


@dataclass
class SearchRun:
    """One p of ``search``: the candidates table (its history beside it), the result
    (one row per candidate, in the order evaluated) and the search's trace."""

    path: Path
    result: object  # a linterp.tuning.montecarlo.TuneResult
    trace: object  # a linterp.tuning.optimize.Trace


def tune(
    *,
    p,
    n: int | None = None,
    seed: int | None = None,
    config=DEFAULT_CONFIG,
    sets: Sequence[str] = (),
    out: str | Path = "results",
    v_law: str | None = None,
    controller=None,
    jobs: int = 2,
    chunk_size: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    connect_timeout: float = 10.0,
    resume: bool = False,
    overwrite: bool = False,
    progress=None,
    log: Callable[[str], None] | None = None,
    on_result: Callable[[TuneRun], None] | None = None,
    on_start: Callable | None = None,
) -> list[TuneRun]:
    """Monte Carlo tuning (paper Sec. 4.1): n random root sets per p, one table per p.

    ``p``: an integer, a list, or ``"0,1,2"``/``"all"``. The other options are those of
    ``linterp tune`` (absent ones come from the config). Each table is written to
    ``out`` chunk by chunk as the run goes (memory flat in n), with a checkpoint in
    ``out/<table stem>/`` that ``resume=True`` continues; an existing table is replaced
    only with ``overwrite``. ``progress(description, total, unit)`` is a context manager
    yielding ``update(k)`` (k simulations done) or None; ``on_start(spec)`` hears each p's
    :class:`~linterp.tuning.spec.RunSpec` before its run starts. If the run stops (Ctrl-C, a full
    disk, a failed chunk), the exception carries the p's
    :class:`~linterp.tuning.runs.RunFiles` as ``exc.run_files`` (what was kept, where).
    """
    from .._files import locked_dir, removed_if_left_empty
    from ..tuning.runs import plan_run_files
    from ..tuning.spec import resolve_run

    ps = ps_of(p)
    cfg = config_of(config, sets)
    over = dict(n=n, seed=seed, v_law=v_law, controller=controller, jobs=jobs)
    over |= dict(chunk_size=chunk_size, backend=backend, connect_timeout=connect_timeout)
    specs = [resolve_run(cfg, pi, scheduler=scheduler, **over) for pi in ps]
    with removed_if_left_empty(out):  # a run that fails at once leaves no empty --out
        out_dir = _out_dir(specs, out)
        with locked_dir(out_dir, "out", "another 'linterp tune'"):
            # every p's files are checked before any work (a conflict fails the run up front)
            planned = [
                plan_run_files(s, out_dir, resume=resume, overwrite=overwrite) for s in specs
            ]
            if specs[0].jobs < jobs:
                say(log, f"note: --jobs {jobs} capped at {specs[0].jobs}, the cores available")
            return _run_planned(planned, out_dir, progress, log, on_result, on_start)


def _run_planned(planned, out_dir, progress, log, on_result, on_start) -> list[TuneRun]:
    """Each p whose table is not yet complete, in order."""
    runs = []
    for files in planned:
        if _report_files(files, log):
            if on_start is not None:
                on_start(files.spec)
            runs.append(_run_one(files, out_dir, progress, log))
            if on_result is not None:
                on_result(runs[-1])
    return runs


def _out_dir(specs, out) -> Path:
    """``out``, created and proved writable, once its disk is known to hold the run."""
    from .._files import ensure_writable_dir
    from ..tuning.stream import check_table_disk

    check_table_disk(specs, out)  # before `out` is created
    return ensure_writable_dir(out)


def _report_files(files, log) -> bool:
    """Say what a resume found; False when this p's table is already complete."""
    p = files.spec.p
    if files.complete:
        say(log, f"p={p}: {files.table_path} is already complete for this run; kept")
        return False
    for i, reason in sorted(files.rejected.items()):
        say(log, f"p={p}: chunk {i} in {files.directory} rejected ({reason}); recomputing it")
    if files.resuming:
        say(
            log,
            f"p={p}: resuming {files.directory}: {files.kept} of {files.n_chunks} chunks verified "
            f"and kept, {files.n_chunks - files.kept} to compute",
        )
    elif files.request.resume:
        say(log, f"p={p}: no checkpoint in {files.directory}; starting from the beginning")
    return True


@contextlib.contextmanager
def _keeps(files):
    """A stopped run's exception carries the files it kept (``exc.run_files``)."""
    from ..errors import WriteFailed
    from ..tuning.backends import ChunkFailed

    try:
        yield
    except (WriteFailed, ChunkFailed, KeyboardInterrupt) as exc:
        exc.run_files = files
        raise


def _run_one(files, out_dir: Path, progress, log) -> TuneRun:
    from ..tuning.search import write_random_history
    from ..tuning.stream import stream_tune

    spec = files.spec
    with _keeps(files):
        with bar(progress, f"p={spec.p}", spec.n) as update:
            # the table is written chunk by chunk as the run goes: memory flat in n
            path, res = stream_tune(spec, out_dir, checkpoint=files.request, progress=update)
        write_random_history(spec, path)
    files.finish()
    return TuneRun(path, res)


def search(
    *,
    p,
    method: str = "sobol",
    budget: int | None = None,
    roots: str | None = None,
    complex_pair: bool = False,
    seed: int | None = None,
    config=DEFAULT_CONFIG,
    sets: Sequence[str] = (),
    out: str | Path = "results",
    v_law: str | None = None,
    controller=None,
    jobs: int = 2,
    chunk_size: int | None = None,
    backend: str = "loky",
    population: int | None = None,
    overwrite: bool = False,
    progress=None,
    on_result: Callable[[SearchRun], None] | None = None,
) -> list[SearchRun]:
    """A search of ``budget`` candidates per p on the run's scenario (docs/optimisers.md):
    ``method`` ``sobol``, ``cmaes``, ``tpe`` or ``random`` (the paper's draws, in order);
    ``roots`` the root box ``paper`` (0.88, 0.99) or ``open`` (0.001, 0.999), default the
    config's; ``complex_pair`` LI with p - 1 real roots and a complex pair. Two tables per
    p, the candidates (as ``tune`` writes them) and the history every method writes.
    ``random`` without a complex pair is :func:`tune` itself (it returns its TuneRuns).
    """
    from .._files import locked_dir, removed_if_left_empty
    from ..io.names import history_path, search_stem
    from ..io.results import check_new_files

    if method == "random" and not complex_pair:  # the paper's random search is `tune`'s
        cfg = config_of(config, sets, root_box(roots))
        return tune(p=p, n=budget, seed=seed, config=cfg, out=out, v_law=v_law, jobs=jobs,
                    controller=controller, chunk_size=chunk_size, backend=_local(backend),
                    overwrite=overwrite, progress=progress, on_result=on_result)  # fmt: skip
    specs = _search_specs(p, method, budget, roots, complex_pair, seed=seed, config=config,
                          sets=sets, v_law=v_law, controller=controller, jobs=jobs,
                          chunk_size=chunk_size, backend=backend)  # fmt: skip
    with removed_if_left_empty(out):  # a run that fails at once leaves no empty --out
        out_dir = _out_dir(specs, out)
        stems = [out_dir / search_stem(s.p, s.v_law, s.controller, method, complex_pair)
                 for s in specs]  # fmt: skip
        with locked_dir(out_dir, "out", "another 'linterp tune'"):
            names = [f for s in stems for f in (s.with_name(s.name + ".parquet"), history_path(s))]
            check_new_files(names, overwrite=overwrite)
            return _search_each(specs, stems, method, population, progress, on_result)


def _search_each(specs, stems, method, population, progress, on_result) -> list[SearchRun]:
    """Each p's search and its two tables (one transaction per p)."""
    from ..tuning.search import search_tables

    runs = []
    for spec, stem in zip(specs, stems, strict=True):
        with bar(progress, f"p={spec.p} {method}", spec.n) as update:
            res, trace, path = search_tables(spec, method, stem, population=population,
                                             progress=update)  # fmt: skip
        runs.append(SearchRun(path, res, trace))
        if on_result is not None:
            on_result(runs[-1])
    return runs


def _search_specs(p, method, budget, roots, pair, *, config, sets, controller, backend, **over):
    """The run specs of a search: its method and root box checked, its budget as n."""
    from ..tuning.optimize import check_method
    from ..tuning.spec import resolve_run

    check_method(method)
    ps = ps_of(p)
    cfg = config_of(config, sets, root_box(roots))
    backend = _local(backend)
    fam = pair_family(controller, pair)
    return [resolve_run(cfg, pi, n=budget, controller=fam, backend=backend, **over) for pi in ps]


def _local(backend: str) -> str:
    """A search runs in this process and its local workers: no Dask, no resume."""
    from ..errors import LinterpError

    if backend == "dask":
        raise LinterpError(
            "method sobol, cmaes, tpe and complex_pair run locally, without `resume`",
            param="method",
        )
    return backend


def root_box(roots: str | None) -> list[str]:
    """The ``--set`` overrides of a root box name (``paper``, ``open``), or none."""
    from ..errors import bad_value
    from ..tuning.optimize import ROOT_BOXES

    if roots is None:
        return []
    if roots not in ROOT_BOXES:
        raise bad_value("roots", f"one of {', '.join(ROOT_BOXES)}", roots)
    lo, hi = ROOT_BOXES[roots]
    return [f"tuning.root_low={lo!r}", f"tuning.root_high={hi!r}"]


def pair_family(controller, pair: bool):
    """The controller family: ``controller``, or LI with a complex root pair."""
    from ..core.families import LI_PAIR
    from ..errors import LinterpError

    if not pair:
        return controller
    if controller not in (None, "li"):
        raise LinterpError(
            f"complex_pair applies to the li controller only; got `controller` {controller}",
            param="complex_pair",
        )
    return LI_PAIR
