"""numpy columns to and from pyarrow without pandas.

``pyarrow.array(ndarray)``, ``Array.to_numpy()`` and ``pyarrow.parquet.read_table`` each
import pandas when it is installed (pyarrow checks whether its argument is a pandas
object), which costs a command about half a second of start-up. The tuning tables hold
only int64 and float64 columns without nulls and a few string columns, so these helpers
build and read them from their buffers directly; anything else goes through pyarrow's
own conversion. The arrays are the same arrow arrays (``Array.equals``), and the Parquet
files written from them the same bytes.

A bottom module, shared by the checkpoints (tuning) and the result writers (io).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["from_numpy", "read_parquet", "table", "to_numpy"]

_NUMERIC = {"int64": np.int64, "double": np.float64, "int32": np.int32, "float": np.float32}


def from_numpy(values, string: bool = False):
    """A pyarrow Array of a 1-d numpy array: numbers from its buffer, strings (``string``,
    or an object or str array) encoded as UTF-8 with int32 offsets."""
    import pyarrow as pa

    values = np.asarray(values)
    if string or values.dtype.kind in "OU":
        encoded = [str(v).encode() for v in values.tolist()]
        offsets = np.zeros(len(encoded) + 1, dtype=np.int64)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        if offsets[-1] >= 2**31:  # pragma: no cover - beyond int32 offsets: pyarrow's way
            return pa.array([e.decode() for e in encoded], type=pa.string())
        data = pa.py_buffer(b"".join(encoded))
        return pa.Array.from_buffers(
            pa.string(), len(encoded), [None, pa.py_buffer(offsets.astype(np.int32)), data]
        )
    kind = {np.dtype(v): k for k, v in _NUMERIC.items()}.get(values.dtype)
    if kind is None:  # pragma: no cover - not a column of a tuning table
        return pa.array(values)
    data = np.ascontiguousarray(values)
    return pa.Array.from_buffers(pa.type_for_alias(kind), len(data), [None, pa.py_buffer(data)])


def table(columns: dict, strings=(), metadata: dict | None = None):
    """A pyarrow Table of numpy columns (:func:`from_numpy`; ``strings`` names the string
    columns), with ``metadata`` as its schema metadata."""
    import pyarrow as pa

    arrays = [from_numpy(v, string=k in strings) for k, v in columns.items()]
    tab = pa.Table.from_arrays(arrays, names=list(columns))
    return tab if metadata is None else tab.replace_schema_metadata(metadata)


def to_numpy(column) -> np.ndarray:
    """A numpy copy of a pyarrow Array or ChunkedArray (numbers from the buffers)."""
    chunks = getattr(column, "chunks", [column])
    kind = _NUMERIC.get(str(column.type))
    if kind is None or any(c.null_count for c in chunks):
        return column.to_numpy()  # pragma: no cover - not a column of a tuning table
    size = np.dtype(kind).itemsize
    parts = [
        np.frombuffer(c.buffers()[1], dtype=kind, count=len(c), offset=c.offset * size)
        for c in chunks
        if len(c)
    ]
    return np.concatenate(parts) if parts else np.empty(0, dtype=kind)


def read_parquet(path: str | Path, columns: list[str] | None = None):
    """A Parquet file as a pyarrow Table (``ParquetFile.read``: no pandas metadata)."""
    import pyarrow.parquet as pq

    with pq.ParquetFile(path) as f:
        return f.read(columns=columns)
