"""What the api functions share: the config, the log, the progress bars, the p list."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from pathlib import Path

__all__ = ["DEFAULT_CONFIG", "bar", "config_of", "ps_of", "say"]

DEFAULT_CONFIG = Path("configs/table1.toml")


def config_of(config, sets: Sequence[str] = (), more: Sequence[str] = ()):
    """The validated config: ``config`` itself if it is one, else the file (a packaged
    ``configs/NAME.toml`` from any directory) with ``sets`` and ``more`` applied."""
    from ..scenario.config import Config, config_from_dict, load_config

    overrides = [*(sets or ()), *more]
    if isinstance(config, Config):
        if not overrides:
            return config
        return config_from_dict(config.data, config.source, overrides)
    return load_config(config, overrides)


def ps_of(p) -> list[int]:
    """``p`` as a sorted list: an integer, a sequence of them, or the text ``"2"``,
    ``"0,1,2"`` or ``"all"``."""
    from ..tuning.montecarlo import parse_p

    if isinstance(p, str):
        return parse_p(p)
    if isinstance(p, int):
        return parse_p(str(p))
    return parse_p(",".join(str(v) for v in p))


def say(log: Callable[[str], None] | None, text: str) -> None:
    if log is not None:
        log(text)


def bar(progress, description: str, total: int, unit: str = "sims"):
    """``progress(description, total, unit)``, a context manager yielding a callback
    ``update(k)`` (or None), or a context that yields None when ``progress`` is None."""
    if progress is None:
        return contextlib.nullcontext(None)
    return progress(description, total, unit)
