"""Where the chunks of a Monte Carlo run are computed: local processes, threads or Dask.

Every backend runs the same module-level chunk function on the same arguments; the
parent has drawn every random number before dispatch, so the backend and the number of
workers change only the wall time, never a bit of the results. ``sequential`` is a plain
loop in this process (nothing to import or start); joblib does the dispatching for the
other three (``loky``, ``threading`` and joblib's own Dask backend), so
there is no home-made scheduler here: the Dask path is ``joblib.parallel_config(
backend="dask")`` inside a ``distributed.Client`` connected to the given scheduler.

``distributed`` is an optional extra (``pip install linterp[dask]``) imported only when
the Dask backend is asked for.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import warnings
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from .._choices import BACKENDS
from ..errors import LinterpError, bad_value

__all__ = [
    "BACKENDS",
    "ChunkFailed",
    "check_backend",
    "cores_available",
    "local_workers",
    "map_chunks",
    "start_local_cluster",
    "worker_versions",
]

# BACKENDS (linterp._choices): name -> joblib backend; "dask" needs a distributed.Client
# first (see map_chunks)

# How long to wait for a scheduler to answer and for at least one worker to join. A
# cluster that is not there should fail the run within seconds, not hang it.
CONNECT_TIMEOUT_S = 10

_ADDRESS = re.compile(r"^(tcp|tls)://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})$")


class ChunkFailed(RuntimeError):
    """A chunk raised on a worker; the message names the chunk, its sims and the reason."""

    def __init__(self, message: str):
        super().__init__(message)
        self.message = message

    def __reduce__(self):  # one string argument: pickles through loky and Dask alike
        return (ChunkFailed, (self.message,))


def cores_available() -> int:
    """The CPU cores this process may run on (its affinity mask, else the machine's)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def local_workers(backend: str, jobs: int) -> int:
    """The worker processes or threads a local backend starts: at most one per core
    (more only add memory and start-up time; the results do not depend on it)."""
    return min(jobs, cores_available()) if backend in ("loky", "threads") else jobs


def check_backend(backend: str, jobs: int, scheduler: str | None) -> None:
    """Validate the backend options once, before any work starts (raises LinterpError)."""
    if backend not in BACKENDS:
        raise bad_value("backend", f"one of {', '.join(BACKENDS)}", backend)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise bad_value("jobs", "an integer >= 1", jobs)
    if backend == "dask":
        if not scheduler:
            raise LinterpError(
                "scheduler must be given as tcp://HOST:PORT with backend 'dask' "
                "(try `linterp cluster-demo`)",
                param="scheduler",
            )
        m = _ADDRESS.match(scheduler)
        if m is None or not 1 <= int(m.group(3)) <= 65535:
            raise bad_value("scheduler", "tcp://HOST:PORT with PORT in [1, 65535]", scheduler)
        _import_distributed()
    elif scheduler:
        raise LinterpError(
            f"scheduler is only used with backend 'dask'; got backend {backend!r}",
            param="scheduler",
        )


def _import_distributed():
    try:
        import distributed
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise LinterpError(
            "backend 'dask' needs the optional extra: pip install 'linterp[dask]'",
            param="backend",
        ) from None
    return distributed


def worker_versions() -> dict[str, str]:
    """Versions that decide the bits of a result; run on every Dask worker and compared."""
    import numpy

    from .._version import __version__

    return {"linterp": __version__, "numpy": numpy.__version__}


# loky's resource tracker is a helper process that writes to our stderr. When a Ctrl-C
# lands while loky tears its queues down, it can warn at exit that a semaphore "leaked",
# then that unlinking it failed with FileNotFoundError: the semaphore is already gone,
# and the tracker removes whatever is left either way. The notice would only break the
# one-line interrupt message. The tracker takes its -W options from ours when it starts.
QUIET_TRACKER = "ignore:resource_tracker:UserWarning"


def quiet_resource_tracker() -> None:
    """Keep loky's resource tracker, when it starts after this call, from warning on stderr."""
    if QUIET_TRACKER not in sys.warnoptions:
        sys.warnoptions.append(QUIET_TRACKER)


_GUARDED: set[int] = set()  # worker processes already tied to their parent


def _tie_to_parent(parent: int) -> None:
    """In a local worker process: die with the parent, and leave Ctrl-C to it.

    A worker asks the kernel for SIGKILL when its parent dies (Linux ``PR_SET_PDEATHSIG``),
    so a ``kill -9`` of the run leaves no orphan computing for nobody; and it ignores
    SIGINT, so the Ctrl-C a terminal sends to the whole process group reaches the parent
    only, which stops the workers and prints the one resume line (no worker tracebacks).
    """
    pid = os.getpid()
    if pid == parent or pid in _GUARDED:
        return
    _GUARDED.add(pid)
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


def _interrupted(exc: BaseException) -> bool:
    """True if a KeyboardInterrupt is behind ``exc`` (a SIGINT that arrived inside compiled
    code surfaces as ``SystemError: … returned a result with an exception set``)."""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, KeyboardInterrupt):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False


def _call_chunk(
    fn: Callable, index: int, label: str, args: tuple, parent: int | None = None
) -> tuple[int, Any]:
    """Run one chunk; any exception becomes a ChunkFailed naming the chunk and the reason."""
    if parent is not None:
        _tie_to_parent(parent)
    try:
        return index, fn(*args)
    except Exception as exc:  # the parent must say which chunk failed and why
        if _interrupted(exc):
            raise KeyboardInterrupt from None
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        raise ChunkFailed(
            f"chunk {index} ({label}) failed: {type(exc).__name__}: {reason}".rstrip(": ")
        ) from None


def _handshake(scheduler: str, timeout: float) -> None:
    """Ask ``scheduler`` who it is, within ``timeout`` seconds, before any Client exists.

    ``distributed.Client`` has no deadline on the handshake that follows the TCP connect:
    a port where something else listens (a silent server, an HTTP server) hangs it for
    minutes. This asks for the scheduler's identity with a hard deadline on every step.
    """
    import asyncio

    from distributed.comm import connect

    async def ask():
        comm = await asyncio.wait_for(connect(scheduler, timeout=timeout), timeout)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}), timeout)
            return await asyncio.wait_for(comm.read(), timeout)
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(ask(), timeout))
    except (TimeoutError, asyncio.TimeoutError):
        raise LinterpError(
            f"scheduler {scheduler}: cannot reach the Dask scheduler: no answer within "
            f"{timeout:g} s (raise `connect_timeout` if it is only slow)",
            param="scheduler",
        ) from None
    except OSError as exc:
        raise LinterpError(
            f"scheduler {scheduler}: cannot reach the Dask scheduler ({type(exc).__name__})",
            param="scheduler",
        ) from None
    except Exception as exc:  # a server that answers, but not as Dask does
        raise LinterpError(
            f"scheduler {scheduler}: the server there does not speak Dask ({type(exc).__name__})",
            param="scheduler",
        ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise LinterpError(
            f"scheduler {scheduler}: the server there is not a Dask scheduler", param="scheduler"
        )


@contextlib.contextmanager
def _dask_client(scheduler: str, timeout: float = CONNECT_TIMEOUT_S):
    distributed = _import_distributed()
    _handshake(scheduler, timeout)
    try:
        client = distributed.Client(scheduler, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as exc:
        raise LinterpError(
            f"scheduler {scheduler}: cannot reach the Dask scheduler ({type(exc).__name__})",
            param="scheduler",
        ) from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError):
            raise LinterpError(
                f"scheduler {scheduler}: no Dask worker joined within {timeout:g} s",
                param="scheduler",
            ) from None
        _check_workers(client, scheduler)
        yield client
    finally:
        client.close()


def _check_workers(client, scheduler: str) -> None:
    """Refuse workers whose linterp or numpy differ from ours: their bits would differ too."""
    mine = worker_versions()
    try:
        theirs = client.run(worker_versions)
    except Exception as exc:  # e.g. ModuleNotFoundError: linterp is not installed there
        raise LinterpError(
            f"scheduler {scheduler}: workers cannot run linterp ({type(exc).__name__}: {exc}); "
            "install the same linterp on every worker",
            param="scheduler",
        ) from None
    for addr, versions in sorted(theirs.items()):
        if versions != mine:
            diff = ", ".join(
                f"{k} {versions.get(k)} (here {v})" for k, v in mine.items() if versions.get(k) != v
            )
            raise LinterpError(
                f"scheduler {scheduler}: worker {addr} has {diff}; results would not be "
                "bit-identical",
                param="scheduler",
            )


def map_chunks(
    fn: Callable,
    chunks: Iterable[tuple[int, str, tuple]],
    *,
    backend: str = "loky",
    jobs: int = 2,
    scheduler: str | None = None,
    timeout: float = CONNECT_TIMEOUT_S,
) -> Iterator[tuple[int, Any]]:
    """Yield ``(index, fn(*args))`` for each ``(index, label, args)`` as chunks finish.

    Order of completion is whatever the workers make it; callers key the results by
    index. ``fn`` must be a module-level function (it is pickled by reference). A chunk
    that raises stops the run with :class:`ChunkFailed`; outstanding chunks are
    cancelled by joblib. ``jobs`` is the number of local workers for ``loky`` and
    ``threads``; with ``dask`` the cluster's workers decide, and ``timeout`` bounds, in
    seconds, the wait for the scheduler's answer and for its first worker.
    """
    check_backend(backend, jobs, scheduler)
    if backend == "sequential":  # this process, in order: no dispatcher to import or start
        for i, label, args in chunks:
            yield _call_chunk(fn, i, label, args)
        return
    import joblib

    parent = os.getpid() if backend == "loky" else None
    if backend == "loky":
        quiet_resource_tracker()
    tasks = [joblib.delayed(_call_chunk)(fn, i, label, args, parent) for i, label, args in chunks]
    if not tasks:
        return
    with contextlib.ExitStack() as stack:
        if backend == "dask":
            client = stack.enter_context(_dask_client(scheduler, timeout))
            stack.enter_context(
                joblib.parallel_config(
                    backend="dask", client=client, wait_for_workers_timeout=timeout
                )
            )
            parallel = joblib.Parallel(return_as="generator_unordered")
        else:
            n_jobs = min(local_workers(backend, jobs), len(tasks))
            parallel = joblib.Parallel(
                n_jobs=n_jobs, backend=BACKENDS[backend], return_as="generator_unordered"
            )
        # On Ctrl-C or a failed chunk joblib warns that finished results went unused or
        # running tasks were cancelled: the caller says what was kept, so it is noise.
        stack.enter_context(warnings.catch_warnings())
        warnings.filterwarnings("ignore", message=r"\d+ tasks ", category=UserWarning)
        yield from parallel(tasks)


def start_local_cluster(n_workers: int = 2, port: int = 0):
    """A Dask ``LocalCluster`` of ``n_workers`` single-thread processes on 127.0.0.1 only.

    Loopback only, on purpose: the demo must never listen on a public interface. Port 0
    lets the OS pick a free port. The dashboard is off (it needs bokeh, not a dependency).
    """
    distributed = _import_distributed()
    if not isinstance(n_workers, int) or n_workers < 1:
        raise bad_value("n_workers", "an integer >= 1", n_workers)
    if not isinstance(port, int) or not 0 <= port <= 65535:
        raise bad_value("port", "an integer in [0, 65535]", port)
    try:
        return distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            scheduler_port=port,
            dashboard_address=None,
        )
    except OSError as exc:
        raise LinterpError(
            f"port {port}: cannot start the scheduler ({exc})", param="port"
        ) from None
