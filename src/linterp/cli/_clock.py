"""How long this command has run, start-up included: the interpreter, the imports and
the workers, which a run's own wall time leaves out (``tune --p 2 --n 1``: 0.29 s of
simulation in a command of 5.3 s)."""

from __future__ import annotations

import os
import time

__all__ = ["since_start"]

_IMPORTED = time.monotonic()  # the fallback origin: when the command line was imported


def since_start() -> float:
    """Seconds since this process started (Linux: from /proc, 10 ms resolution), or since
    the command line was imported where /proc is absent."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime", encoding="ascii") as f:
            uptime = float(f.read().split()[0])
        # field 22 of stat (the 20th after the command name) is the start in clock ticks
        return max(0.0, uptime - int(fields[19]) / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED
