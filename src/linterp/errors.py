"""The package's own exception type.

The library raises :class:`LinterpError` (a ``ValueError``) for bad input. Its message
names the Python parameter (``chunk_size must be an integer >= 1; got 0``) and, where the
input came from one, :attr:`LinterpError.param` says which; only the command-line layer
turns the error into a one-line message naming the option (``--chunk-size``) and exit
code 2.
"""

from __future__ import annotations

__all__ = ["LinterpError", "WriteFailed", "bad_value", "check_count"]


class LinterpError(ValueError):
    """Bad input to a linterp function: the message names the parameter and its range.

    ``param`` is the name of the offending Python parameter when the message starts with
    it, so that a front end can show its own name for it (the CLI shows the flag).
    """

    def __init__(self, message: str, *, param: str | None = None):
        super().__init__(message)
        self.param = param


class WriteFailed(LinterpError):
    """The system refused a write (disk full, quota, a vanished directory): not bad input,
    but reported the same way, in one line naming the file."""


def bad_value(param: str, allowed: str, got: object) -> LinterpError:
    """The one error template: ``"{param} must be {allowed}; got {got!r}"``."""
    return LinterpError(f"{param} must be {allowed}; got {got!r}", param=param)


def check_count(name: str, value, low: int = 1, high: int | None = None) -> int:
    """An integer parameter in [low, high] (bools refused), or the one error template."""
    ok = isinstance(value, int) and not isinstance(value, bool)
    if not ok and hasattr(value, "__index__") and not isinstance(value, bool):
        value, ok = int(value), True
    if not ok or value < low or (high is not None and value > high):
        rng = f"an integer >= {low}" if high is None else f"an integer in [{low}, {high}]"
        raise bad_value(name, rng, value)
    return int(value)
