"""``linterp tune``'s results table, written while the run goes: memory flat in n.

:func:`stream_tune` runs a resolved spec with :func:`~linterp.tuning.montecarlo.
run_tune_chunks` and hands each finished chunk, in sim order, to an
:class:`~linterp.io.tables.RowGroupWriter`. The rows are written in row groups of
:data:`ROW_GROUP` rows, so the parent holds at most one row group and one chunk, whatever
n is; the columns, their order, types and metadata are those of
:func:`~linterp.io.results.write_tune` (the same conversion,
:func:`~linterp.io.results.tune_columns_table`). A table of at most :data:`ROW_GROUP` rows
(the Table 1 runs) is one row group, as ``write_tune`` writes it, so the two give the
same bytes; a larger one has the same columns and values in more row groups.

The table goes to a temporary file, in the run's checkpoint directory when there is one
(a killed run leaves its remains there, which the next run clears), renamed over the
target at the end (:func:`~linterp._files.atomic_path`: atomic, 0666 less the umask). The
summary (:class:`~linterp.tuning.summary.TuneSummary`) is kept as the chunks go by, and
the median is taken exactly from the written file's cost column, one row group at a
time (:func:`~linterp.tuning.summary.median`).

With a checkpoint the resume guarantees of :mod:`linterp.io.checkpoints` hold
unchanged: every chunk is also a part file, and a resumed run streams its verified parts,
one at a time, then the new chunks.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import LinterpError
from ..io.checkpoints import CheckpointRequest
from ..io.names import tune_filename
from ..io.results import run_metadata
from ..io.tables import RowGroupWriter, column_batches
from .montecarlo import run_tune_chunks, table_columns
from .summary import RunningSummary, TuneSummary, median

__all__ = [
    "ROW_GROUP",
    "TuneTableWriter",
    "check_table_disk",
    "stream_tune",
    "table_bytes",
]

# Rows per row group of a streamed table. Writing one row group takes about 1 KB per row
# for a moment (the columns, their arrow copies and the Parquet encoders' dictionaries),
# so 2**14 rows keep that near 18 MB; the footer grows by about 2 KB per row group. The
# committed tables (n <= 2500) are one row group, as pyarrow writes any table of up to
# 2**20 rows, so they come out byte for byte as before.
ROW_GROUP = 1 << 14


class TuneTableWriter:
    """A :class:`~linterp.tuning.sinks.Sink` that writes the results table to ``target``
    (atomically, :class:`~linterp.io.tables.RowGroupWriter`) in row groups of
    ``row_group`` rows, and keeps the running summary. Entered on ``stack``: leaving it
    without :meth:`close` (an error, a Ctrl-C) removes the temporary file and leaves
    ``target`` as it was."""

    def __init__(self, target: Path, stack: contextlib.ExitStack, tmp_dir=None, row_group=None):
        self.target, self.stack, self.tmp_dir = Path(target), stack, tmp_dir
        self.row_group = int(ROW_GROUP if row_group is None else row_group)
        self.pending: list[dict[str, np.ndarray]] = []
        self.rows = 0
        self.out = None
        self.row_groups = 0

    def start(self, spec, extra: dict) -> None:
        self.spec, self.meta = spec, run_metadata(spec, extra)
        self.stats = RunningSummary(spec.draw_columns)
        self.out = RowGroupWriter(self.target, self.stack, self.tmp_dir)

    def add(self, index: int, part: dict[str, np.ndarray]) -> None:
        lo, _ = self.spec.plan.bounds(index)
        self.stats.add(lo, part)
        self.pending.append(table_columns(self.spec, lo, part))
        self.rows += len(part["cost"])
        while self.rows >= self.row_group:
            self._write(self.row_group)

    def _write(self, rows: int) -> None:
        names = list(self.pending[0])
        cols = {k: np.concatenate([c.pop(k) for c in self.pending]) for k in names}
        self.pending = []
        head = {k: v[:rows] for k, v in cols.items()}
        if self.rows > rows:  # copies: the rest must not pin the concatenated arrays
            self.pending = [{k: v[rows:].copy() for k, v in cols.items()}]
        self.rows -= rows
        del cols
        self.out.write(head, self.meta)
        self.row_groups += 1

    def close(self) -> None:
        """Write the last rows and the footer (inside the atomic write, so a failure
        there is reported as the write's)."""
        if self.rows:
            self._write(self.rows)
        self.out.close()


def stream_tune(
    spec,
    directory: str | Path,
    *,
    checkpoint: CheckpointRequest | None = None,
    progress=None,
    filename: str | None = None,
) -> tuple[Path, TuneSummary]:
    """Run ``spec`` and write its results table into ``directory`` as it goes.

    The file is the one :func:`~linterp.io.results.write_tune` would write for the same
    run (:func:`tune_filename`, or ``filename``); the return value is its path and the
    run's :class:`~linterp.tuning.summary.TuneSummary`.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    target = d / (filename or tune_filename(spec.p, spec.v_law, spec.controller))
    tmp_dir = checkpoint.directory if checkpoint is not None else None
    with contextlib.ExitStack() as stack:
        sink = TuneTableWriter(target, stack, tmp_dir)
        spec, extra, wall = run_tune_chunks(spec, sink, progress=progress, checkpoint=checkpoint)
        sink.close()
    med = median(column_batches(target, "cost"), spec.n)
    return target, sink.stats.finish(spec, extra, wall, med)


def table_bytes(spec) -> int:
    """Bytes a run's table takes on disk, about: 8 bytes per value of its numeric
    columns (random doubles barely compress) and little for the repeated strings."""
    numeric = 2 * len(spec.draw_columns) + 8  # sim, draws, gains, 4 metrics, diverged_at, p
    return spec.n * numeric * 8


def _size(nbytes: int) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes / 1e6:.3g} MB"


# Below this a run is not refused up front: if it meets a full disk it fails within
# seconds, in one line that names the file and gives the resume command.
_CHECKED_FROM = 64 * 2**20


def check_table_disk(specs, out: str | Path, free: int | None = None) -> int:
    """Refuse, before anything is created, runs whose tables and checkpoint parts cannot
    fit on the disk of ``out`` (or of its nearest existing parent). Every p's table
    stays, with its history table (about as large); one p's parts (about its table again)
    exist at a time. Runs needing less than 64 MB are not checked (a full disk fails them
    at once, with the resume command). Returns the estimate."""
    need = 2 * sum(table_bytes(s) for s in specs) + max(table_bytes(s) for s in specs)
    if need < _CHECKED_FROM:
        return need
    if free is None:
        where = Path(os.path.abspath(out))
        while not os.path.exists(where) and where != where.parent:  # False on any error
            where = where.parent
        try:
            free = shutil.disk_usage(where).free
        except OSError:
            return need  # the writability check names the problem
    if need > free:
        n = max(s.n for s in specs)
        raise LinterpError(
            f"n = {n} needs about {_size(need)} of disk for its results and history tables "
            f"and checkpoint parts; {_size(free)} are free for out '{out}'. Lower n, or "
            "choose another `out`",
            param="n",
        )
    return need
