"""Parquet tables written as they go, one row group at a time: memory flat in n.

:class:`RowGroupWriter` writes a table atomically (temporary file, renamed over the
target when it is closed) from row groups of columns; :func:`column_batches` reads one
column back a row group at a time; :func:`stream_history` makes the random search's
history table from a finished results table the same way.
"""

from __future__ import annotations

import contextlib
import glob
import json
from pathlib import Path

import numpy as np

from .. import _arrow
from .._files import atomic_path, temp_prefix
from .results import META_KEY, columns_table, history_columns_of, tune_columns_table

__all__ = ["RowGroupWriter", "column_batches", "stream_history"]


class RowGroupWriter:
    """A results table written to ``target`` one row group at a time, atomically.

    Entered on ``stack``: leaving it without :meth:`close` (an error, a Ctrl-C) removes
    the temporary file and leaves ``target`` as it was. ``tmp_dir`` holds the temporary
    file (a run's checkpoint directory); the remains of a killed run of this table there
    are cleared first.
    """

    def __init__(self, target: Path, stack: contextlib.ExitStack, tmp_dir=None):
        self.target, self.writer = Path(target), None
        if tmp_dir is not None:
            for stale in Path(tmp_dir).glob(f"{glob.escape(temp_prefix(self.target.name))}*.tmp"):
                with contextlib.suppress(FileNotFoundError):
                    stale.unlink()
        self.tmp = stack.enter_context(atomic_path(self.target, tmp_dir=tmp_dir))
        stack.callback(self._abandon)

    def write(self, cols: dict[str, np.ndarray], meta: dict) -> None:
        """One row group of results-table columns (:func:`~linterp.io.results.
        tune_columns_table`, with ``meta`` as the linterp metadata)."""
        import pyarrow.parquet as pq

        table = tune_columns_table(cols, meta)
        if self.writer is None:
            self.writer = pq.ParquetWriter(self.tmp, table.schema)
        self.writer.write_table(table, row_group_size=table.num_rows)

    def close(self) -> None:
        """Write the footer (inside the atomic write, so a failure there is the write's)."""
        self.writer.close()

    def _abandon(self) -> None:
        if self.writer is not None and self.writer.is_open:  # an error or Ctrl-C: drop it
            with contextlib.suppress(Exception):
                self.writer.close()


def column_batches(path: Path, column: str):
    """A function giving an iterator over ``column`` of the table at ``path``, one numpy
    array per row group."""
    import pyarrow.parquet as pq

    def batches():
        with pq.ParquetFile(path) as f:
            for i in range(f.num_row_groups):
                yield _arrow.to_numpy(f.read_row_group(i, columns=[column]).column(0))

    return batches


def stream_history(table_path: Path, draw_columns, gain_columns, meta: dict, target) -> Path:
    """The random search's history table (:func:`~linterp.io.results.history_of_table`
    written by :func:`~linterp.io.results.write_history`), made from the results table
    one row group at a time: the same file, in memory that does not grow with n."""
    import pyarrow.parquet as pq

    meta = {**meta, "table": "history"}
    names = ["sim", *draw_columns, *gain_columns, "cost"]
    with atomic_path(target) as tmp, pq.ParquetFile(table_path) as src:
        seed = json.loads(src.schema_arrow.metadata[META_KEY])["seed"]
        writer, best = None, None
        try:
            for i in range(src.num_row_groups):
                group = src.read_row_group(i, columns=names)
                cols = history_columns_of(group, seed, draw_columns, gain_columns, best)
                best = cols["best_so_far"][-1]
                table = columns_table(cols, meta)
                if writer is None:
                    writer = pq.ParquetWriter(tmp, table.schema)
                writer.write_table(table, row_group_size=table.num_rows)
        finally:
            if writer is not None:
                writer.close()
    return Path(target)
