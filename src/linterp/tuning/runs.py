"""Where a tuning run's files live: its results table and, while it runs, its checkpoint.

The checkpoint of a run lives in ``OUT/<stem of the results file>/`` (``results/tune_li_lsq_p2/``
for the default li/lsq run, :func:`~linterp.io.names.checkpoint_dir`), is removed once the single-file table has been written, and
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
from ..io.checkpoints import Checkpoint, CheckpointRequest
from ..io.names import checkpoint_dir, tune_filename
from ..io.results import completed_table_matches, describe_table
from .sampling import draw_rows
from .spec import RunSpec

__all__ = ["RunFiles", "plan_run_files"]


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


def plan_run_files(
    spec: RunSpec, out_dir: str | Path, *, resume: bool, overwrite: bool = False
) -> RunFiles:
    """The files of ``spec``'s run in ``out_dir``, checked against what is already there.

    An existing results table is never replaced silently: without ``overwrite`` (and
    unless a resume finds it to be this very run, finished) the run is refused.
    """
    table_path = Path(out_dir) / tune_filename(spec.p, spec.v_law, spec.controller)
    request = CheckpointRequest(checkpoint_dir(table_path), resume)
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
            f"results file '{table_path}' exists ({describe_table(table_path)}); pass `overwrite` "
            "to replace it",
            param="overwrite",
        )
    return RunFiles(spec, table_path, request, complete=complete)
