"""How a run of n simulations is cut into chunks: one formula, one plan.

Every simulation of a batch is independent of the others and every random number is drawn
before dispatch, so the chunking changes only the wall time, never a bit of the results.
"""

from __future__ import annotations

import math

from ..errors import LinterpError, check_count
from ..io.checkpoints import ChunkPlan

__all__ = [
    "MAX_DEFAULT_CHUNK",
    "ChunkPlan",
    "available_memory",
    "check_count",
    "check_table_memory",
    "default_chunk_size",
]

# The batch size past which numpy vectorisation stops paying off is a few hundred runs;
# 2500 keeps part files few even at n = 10⁶ (400 parts) while a chunk of the Table 1
# workload still finishes in seconds, so an interrupted run loses little.
MAX_DEFAULT_CHUNK = 2500


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


# The library's run_tune assembles the table in memory: its columns (8 bytes a value), the
# arrow table written from them, and the status strings — about three copies. (`linterp
# tune` streams it to disk instead: linterp.tuning.stream, checked by check_table_disk.)
_TABLE_COPIES = 3


def check_table_memory(n: int, n_columns: int, available: int | None = None) -> int:
    """Refuse, before any work, a run whose results table cannot fit in memory.

    The simulations themselves need memory per chunk only (flat in n); the table of n
    rows is what grows. Returns the estimate in bytes.
    """
    need = n * (n_columns * 8 + 16) * _TABLE_COPIES
    have = available_memory() if available is None else available
    if have is not None and need > have:
        raise LinterpError(
            f"n = {n} needs about {need / 1e9:.3g} GB of memory for its results table "
            f"({n_columns} columns of {n} rows, about {_TABLE_COPIES} copies while it is "
            f"written); {have / 1e9:.3g} GB are available. Split the run with `seed`, or "
            "lower n",
            param="n",
        )
    return need


def default_chunk_size(n: int, jobs: int) -> int:
    """One chunk per worker when n allows it, at most MAX_DEFAULT_CHUNK sims each.

    Each chunk pays a fixed per-step cost (about 70 small numpy calls per step in the
    controller and engine), so fewer, larger chunks are faster: measured on the Table 1
    workload (p = 2, n = 1000, numba kernel, 2 workers), chunks of 500 took 0.22 s
    against 0.28 s for chunks of 250 and 0.40 s for chunks of 125.
    """
    return max(1, min(MAX_DEFAULT_CHUNK, math.ceil(n / max(1, jobs))))
