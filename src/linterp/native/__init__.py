"""The compiled closed loop: C99 controllers, plants and a batched driver, built at install.

The C sources live in ``csrc/`` beside this file and are written once: the closed loop
that tuning, robust tuning, validation and the experiments run (:mod:`.loop`), and the
controller files that ``linterp export --lang c`` copies (:func:`source_dir`). The numpy
engine (:func:`linterp.core.engine.simulate`) stays the readable reference; the two agree
to round-off (tests/native).

Where the extension cannot be loaded (an install whose build failed), linterp runs the
numpy engine and says so once, in one line on stderr (:func:`notice_fallback`). The
environment variable ``LINTERP_NATIVE=0`` asks for the numpy engine, silently.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["available", "why_unavailable", "notice_fallback", "source_dir", "extension"]

_STATE: dict = {}


def _disabled() -> bool:
    return os.environ.get("LINTERP_NATIVE", "1") == "0"


def extension():
    """The compiled module ``linterp.native._loop``, or None (see :func:`why_unavailable`).

    The import is tried once per process; the environment variable is read at every call.
    """
    if _disabled():
        return None
    if "module" not in _STATE:
        try:
            from . import _loop as mod
        except ImportError as exc:
            mod, _STATE["why"] = None, f"the extension linterp.native._loop did not load ({exc})"
        _STATE["module"] = mod
    return _STATE["module"]


def available() -> bool:
    """True when the compiled closed loop can run in this process."""
    return extension() is not None


def why_unavailable() -> str | None:
    """Why the compiled loop cannot run (None when it can)."""
    if _disabled():
        return "disabled by LINTERP_NATIVE=0"
    return None if extension() is not None else _STATE["why"]


def notice_fallback(stream=None) -> None:
    """Say once per process, in one line, that the numpy engine runs instead because the
    extension did not load (not when LINTERP_NATIVE=0 asked for the numpy engine)."""
    if available() or _disabled() or _STATE.get("noticed"):
        return
    _STATE["noticed"] = True
    print(
        f"linterp: the compiled closed loop is not available ({why_unavailable()}); "
        "running the numpy engine (same results to round-off, slower)",
        file=stream or sys.stderr,
    )


def source_dir() -> Path:
    """The directory of the C sources (``linterp_li.c`` and the others)."""
    return Path(__file__).resolve().parent / "csrc"
