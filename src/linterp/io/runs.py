"""Where a tuning run's files live: its results table and, while it runs, its checkpoint.

The checkpoint of a run lives in ``OUT/<stem of the results file>/`` (``results/tune_li_lsq_p2/``
for the default li/lsq run), is removed once the single-file table has been written, and
is kept when the run is interrupted or fails. :func:`plan_run_files` checks all of it up
front, before any work: a fresh run over an unfinished one, or a resume of a different
run, is refused at once; so is a run whose results table already exists, unless
``overwrite`` is given (a resume that finds this very run's finished table keeps it).
"""

from __future__ import annotations

import functools
import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import LinterpError
from ..tuning.checkpoints import Checkpoint, CheckpointRequest, config_hash
from ..tuning.sampling import draw_rows
from ..tuning.spec import RunSpec
from .results import read_tune, tune_filename

__all__ = ["RunFiles", "check_new_files", "completed_table_matches", "plan_run_files"]


@dataclass
class RunFiles:
    """A run's results table and checkpoint, as found before the run starts."""

    spec: RunSpec  # with the interrupted run's chunk plan when resuming
    table_path: Path
    request: CheckpointRequest
    complete: bool = False  # a resume found the finished table of this very run
    resuming: bool = False
    kept: int = 0  # verified parts found on resume
    rejected: dict[int, str] = field(default_factory=dict)  # parts found but recomputed

    @property
    def directory(self) -> Path:
        return self.request.directory

    @property
    def n_chunks(self) -> int:
        return self.spec.plan.n_chunks

    def parts_written(self) -> int:
        return len(list(self.directory.glob("part-*.parquet")))

    def finish(self) -> None:
        """The table is written: the parts are redundant now."""
        shutil.rmtree(self.directory, ignore_errors=True)


def completed_table_matches(path: str | Path, identity: dict) -> bool:
    """True if ``path`` is a finished results file of exactly this run (for resume)."""
    path = Path(path)
    if not path.exists():
        return False
    try:
        table, meta = read_tune(path)
    except LinterpError:
        return False
    same = all(meta.get(k) == identity[k] for k in ("seed", "p", "n", "v_law", "controller"))
    return (
        same
        and config_hash(meta.get("config", {})) == config_hash(identity["config"])
        and len(table) == identity["n"]
    )


def _existing(path: Path) -> str:
    """What an existing results file holds, for the refusal message."""
    try:
        _, meta = read_tune(path)
    except LinterpError:
        return "not a readable results file"
    return f"n = {meta.get('n')}, seed = {meta.get('seed')}, v_law = {meta.get('v_law')}"


def plan_run_files(
    spec: RunSpec, out_dir: str | Path, *, resume: bool, overwrite: bool = False
) -> RunFiles:
    """The files of ``spec``'s run in ``out_dir``, checked against what is already there.

    An existing results table is never replaced silently: without ``overwrite`` (and
    unless a resume finds it to be this very run, finished) the run is refused.
    """
    table_path = Path(out_dir) / tune_filename(spec.p, spec.v_law, spec.controller)
    request = CheckpointRequest(table_path.with_suffix(""), resume)
    ck = Checkpoint.open(
        request.directory,
        spec.identity(),
        spec.plan,
        resume=resume,
        chunk_size_explicit=spec.chunk_size_explicit,
        create=False,
    )  # reads and compares only
    if ck is not None:
        kept, rejected = ck.scan(functools.partial(draw_rows, spec), spec.draw_columns)
        spec = replace(spec, plan=ck.plan)
        return RunFiles(spec, table_path, request, resuming=True, kept=len(kept), rejected=rejected)
    complete = resume and completed_table_matches(table_path, spec.identity())
    if table_path.exists() and not complete and not overwrite:
        raise LinterpError(
            f"results file '{table_path}' exists ({_existing(table_path)}); pass `overwrite` "
            "to replace it",
            param="overwrite",
        )
    return RunFiles(spec, table_path, request, complete=complete)


def check_new_files(paths, *, overwrite: bool) -> None:
    """Refuse to replace any of ``paths`` without ``overwrite`` (checked before any work)."""
    for path in map(Path, paths):
        if path.exists() and not overwrite:
            raise LinterpError(
                f"results file '{path}' exists; pass `overwrite` to replace it",
                param="overwrite",
            )
