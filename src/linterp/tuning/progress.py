"""Progress of a tuning run inside its chunks: a count that moves while chunks compute.

A chunk holds up to a few thousand simulations and takes seconds; counting only finished
chunks leaves a progress bar standing still for that long. Two sources move it sooner,
and neither changes a bit of the results (every simulation is computed on its own, so
how a chunk's rows are grouped, or who is told how far they are, changes nothing):

* **pieces** — the compiled kernel in this process (local ``jobs``, as numba threads)
  gets each chunk as pieces of a few kernel blocks per thread
  (:func:`~linterp.tuning.scheduler.run_planned`'s ``piece``); a finished piece counts
  its simulations exactly. The part files stay one per chunk.
* **steps** — the numpy engine steps all runs of a chunk together, so they all finish at
  the chunk's last step; its ``on_step`` hook reports the share of the steps done, and a
  chunk in flight counts that share of its simulations (a finished chunk then counts
  exactly). A :class:`StepReport` sends at most one report every
  :data:`REPORT_INTERVAL` seconds: in this process (``sequential``, ``threads``) straight
  to the :class:`Tally`; from loky worker processes through a ``multiprocessing``
  manager queue that a thread of the parent drains. Dask workers report per chunk only.

``progress(k)`` is called with a non-decreasing whole number of simulations, ending at n,
possibly from a helper thread, never from two threads at once.
"""

from __future__ import annotations

import contextlib
import math
import os
import queue
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["REPORT_INTERVAL", "StepReport", "Tally", "step_reports"]

REPORT_INTERVAL = 0.1  # s between two step reports of one chunk


class Tally:
    """The parent's count: finished simulations plus the estimates of chunks in flight."""

    def __init__(self, progress: Callable[[int], None], done: int = 0):
        self._progress = progress
        self._lock = threading.Lock()
        self._done = done
        self._partial: dict[int, float] = {}
        self._closed: set[int] = set()
        self._last = 0
        if done:
            self._emit()

    def partial(self, index: int, sims: float) -> None:
        """Chunk ``index`` is about ``sims`` simulations far (an estimate, never lowered)."""
        with self._lock:
            if index not in self._closed and sims > self._partial.get(index, 0.0):
                self._partial[index] = sims
                self._emit()

    def count(self, index: int, sims: int, chunk_done: bool) -> None:
        """``sims`` simulations of chunk ``index`` finished (a piece or the whole chunk)."""
        with self._lock:
            self._done += sims
            if chunk_done:
                self._closed.add(index)
                self._partial.pop(index, None)
            self._emit()

    def _emit(self) -> None:
        k = self._done + math.floor(sum(self._partial.values()))
        if k > self._last:
            self._last = k
            self._progress(k)


class _ToTally:
    """In this process: a report goes straight to the tally."""

    def __init__(self, tally: Tally):
        self.tally = tally

    def __call__(self, index: int, sims: float) -> None:
        self.tally.partial(index, sims)


class _ToQueue:
    """From a worker process: a report goes into the manager's queue (picklable)."""

    def __init__(self, q):
        self.q = q

    def __call__(self, index: int, sims: float) -> None:
        self.q.put((index, sims))


class StepReport:
    """The engine's ``on_step(n, N)`` for one chunk of ``size`` simulations."""

    def __init__(self, sink, index: int, size: int, interval: float = REPORT_INTERVAL):
        self.sink, self.index, self.size, self.interval = sink, index, size, interval
        self._next = 0.0

    def __call__(self, n: int, N: int) -> None:
        now = time.monotonic()
        if self.sink is None or now < self._next:
            return
        self._next = now + self.interval
        try:
            self.sink(self.index, self.size * n / N)
        except Exception:  # progress is best effort: a closed queue never fails a chunk
            self.sink = None

    def __getstate__(self):
        return {**self.__dict__, "_next": 0.0}


def _drain(q, tally: Tally, stop: threading.Event) -> None:
    while not stop.is_set():
        try:
            index, sims = q.get(timeout=0.05)
        except queue.Empty:
            continue
        except Exception:  # the manager went away (interrupt, shutdown): stop reporting
            return
        tally.partial(index, sims)


@contextlib.contextmanager
def step_reports(
    tally: Tally | None, backend: str
) -> Iterator[Callable[[int, int], StepReport] | None]:
    """``report(index, size)`` making each chunk's :class:`StepReport`, or None (no tally,
    or a Dask run). For loky a manager process carries the reports; it ignores Ctrl-C and
    dies with this process, as the workers do."""
    if tally is None or backend == "dask":
        yield None
        return
    if backend != "loky":  # sequential, threads: the chunks run in this process
        sink = _ToTally(tally)
        yield lambda index, size: StepReport(sink, index, size, REPORT_INTERVAL)
        return
    from multiprocessing.managers import SyncManager

    from .backends import _tie_to_parent

    manager = SyncManager()
    manager.start(_tie_to_parent, (os.getpid(),))
    stop = threading.Event()
    try:
        sink = _ToQueue(manager.Queue())
        drain = threading.Thread(target=_drain, args=(sink.q, tally, stop), daemon=True)
        drain.start()
        try:
            yield lambda index, size: StepReport(sink, index, size, REPORT_INTERVAL)
        finally:
            stop.set()
            drain.join()
    finally:
        manager.shutdown()
