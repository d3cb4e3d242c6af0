"""The Typer app and what every command shares: one-line errors, flags, config options.

Every command is wrapped by :func:`cli_errors`, the one place where a
:class:`~linterp.errors.LinterpError` becomes a one-line ``error: …`` on stderr and exit
code 2 (no traceback). The library names its Python parameters (``chunk_size must be …``);
:data:`FLAGS` maps them to this command line's options, once, so the message the user
reads names the option they typed (``--chunk-size must be …``).

Typer's own parse errors (``--n abc``, an unknown option, a missing ``--p``) are made one
line too, by :class:`OneLineErrors`, the app's command group: it runs the commands in
non-standalone mode and prints every usage error as ``error: …`` naming the option and
its allowed values, exit code 2, instead of Typer's multi-line box. Only Typer's public
names are used: its Click exceptions all derive from ``typer.TyperException``.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from ..errors import LinterpError

__all__ = [
    "DEFAULT_CONFIG",
    "FLAGS",
    "ConfigOpt",
    "OneLineErrors",
    "SetOpt",
    "app",
    "cli_errors",
    "fail",
    "load_cli_config",
    "usage_message",
]

DEFAULT_CONFIG = Path("configs/table1.toml")

# library parameter -> command-line option: the one table of the CLI's names
FLAGS = {
    "backend": "--backend",
    "budget": "--budget",
    "complex_pair": "--complex-pair",
    "method": "--method",
    "antiwindup": "--antiwindup",
    "check": "--check",
    "chunk_size": "--chunk-size",
    "confidence": "--confidence",
    "controller": "--controller",
    "controllers": "--controllers",
    "connect_timeout": "--connect-timeout",
    "cost": "--cost",
    "experiment": "experiment NAME",
    "gains": "--gains",
    "from": "--from",
    "node_name": "--node-name",
    "precision": "--precision",
    "jobs": "--jobs",
    "kind": "--plant",
    "label": "--label",
    "lang": "--lang",
    "max_saturated_share": "--max-saturated-share",
    "n": "--n",
    "n_scenarios": "--n-scenarios",
    "n_workers": "--workers",
    "objective": "--objective",
    "out": "--out",
    "overwrite": "--overwrite",
    "overrides": "--set",
    "p": "--p",
    "port": "--port",
    "reach_distance": "--reach-distance",
    "roots": "--roots",
    "results": "--results",
    "resume": "--resume",
    "runs": "--runs",
    "scenario_set": "--scenario-set",
    "scheduler": "--scheduler",
    "seed": "--seed",
    "best": "--best",
    "sim": "--sim",
    "threshold": "--threshold",
    "train_set": "--train-set",
    "test_set": "--test-set",
    "validation_seed": "--validation-seed",
    "physics": "--physics",
    "physics_option": "--physics-option",
    "plugin": "--plugin",
    "v_law": "--v-law",
}


def flag_message(exc: LinterpError) -> str:
    """The library's message with its leading parameter name replaced by the option."""
    msg = " ".join(str(exc).split())
    param = getattr(exc, "param", None)
    if param in FLAGS and (msg == param or msg.startswith((f"{param} ", f"{param}:"))):
        msg = FLAGS[param] + msg[len(param) :]
    for name, flag in FLAGS.items():  # a parameter named inside the text, as `name`
        msg = msg.replace(f"`{name}`", flag)
    return msg


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _is(exc: BaseException, name: str) -> bool:
    return any(cls.__name__ == name for cls in type(exc).__mro__)


def _allowed(param) -> str | None:
    """The values an option takes, from its declaration (type, min/max, Enum choices)."""
    desc = getattr(param, "type_descriptor", None)
    kind = getattr(desc, "annotation", None)
    if isinstance(kind, type) and issubclass(kind, Enum):
        return "one of " + ", ".join(m.value for m in kind)
    names = {int: "an integer", float: "a number"}
    if kind not in names:
        return None
    lo, hi = getattr(param, "min", None), getattr(param, "max", None)
    if lo is not None and hi is not None:
        return f"{names[kind]} in [{lo}, {hi}]"
    if lo is not None:
        return f"{names[kind]} >= {lo}"
    return names[kind] if hi is None else f"{names[kind]} <= {hi}"


def _rejected(exc) -> str:
    try:  # Typer converts with pydantic; its error keeps the rejected input
        raw = exc.__cause__.errors()[0]["input"]
    except (AttributeError, IndexError, KeyError, TypeError):
        return ""
    for kind in (int, float):  # shown as the number it is, as the library shows values
        try:
            return f"; got {kind(raw)!r}"
        except (TypeError, ValueError):
            pass
    return f"; got {raw!r}"


def usage_message(exc) -> str:
    """One line for a Typer usage error: the option, its allowed values, the input."""
    param = getattr(exc, "param", None)
    ctx = getattr(exc, "ctx", None)
    see = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
    opt = None
    if param is not None:
        opts = list(getattr(param, "opts", None) or [])
        opt = max(opts, key=len) if opts else getattr(param, "name", None)
    if opt is None:  # unknown option or command, an option without its value, …
        return _one_line(exc.format_message()).rstrip(".") + see
    helptext = _one_line(getattr(param, "help", None) or "")
    if _is(exc, "MissingParameter"):
        return f"missing option {opt}" + (f": {helptext}" if helptext else "") + see
    allowed, got = _allowed(param), _rejected(exc)
    if allowed and got:
        return f"{opt} must be {allowed}{got}"
    return f"{opt}: {_one_line(exc.message)}" + (f" ({helptext})" if helptext else "")


def _output_lost(exc: OSError) -> bool:
    """True if ``exc`` is stdout refusing output (a closed pipe, a full device): every
    file the command writes goes through atomic writes that report their own errors."""
    if isinstance(exc, BrokenPipeError):
        return True
    try:
        sys.stdout.flush()
    except OSError:
        return True
    return exc.errno in (errno.ENOSPC, errno.EIO) and exc.filename is None


def _stdout_failed(exc: OSError) -> None:
    """Exit after stdout went away; the command's files are already complete."""
    # point fd 1 at /dev/null so the interpreter's final flush cannot raise again
    devnull = os.open(os.devnull, os.O_WRONLY)
    with contextlib.suppress(OSError):
        os.dup2(devnull, sys.stdout.fileno())
    if isinstance(exc, BrokenPipeError):  # `linterp … | head -1`: the reader had enough
        sys.exit(141)  # 128 + SIGPIPE, what a shell reports for a tool killed by it
    with contextlib.suppress(OSError):
        typer.echo(f"error: cannot write to stdout: {exc.strerror}", err=True)
    sys.exit(1)


class OneLineErrors(TyperGroup):
    """The app's group: usage errors as one ``error: …`` line on stderr, exit code 2."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
            sys.stdout.flush()
        except OSError as exc:
            if not _output_lost(exc):
                raise
            _stdout_failed(exc)
        except typer.Abort:
            typer.echo("aborted", err=True)
            sys.exit(1)
        except typer.TyperException as exc:  # Typer's Click exceptions, by their public base
            if _is(exc, "NoArgsIsHelpError"):  # bare `linterp`: the help, on stdout
                typer.echo(exc.format_message())
                sys.exit(exc.exit_code)
            text = usage_message(exc) if _is(exc, "UsageError") else exc.format_message()
            typer.echo(f"error: {_one_line(text)}", err=True)
            sys.exit(getattr(exc, "exit_code", 2))
        # non-standalone mode returns the code of a typer.Exit, or the command's result
        sys.exit(rv if isinstance(rv, int) else 0)


app = typer.Typer(
    name="linterp",
    help="Linear-interpolation tracking controllers (Scaglia et al.): Monte Carlo tuning, "
    "single runs and paper-style reports.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain help text: rich markup would swallow "[config: …]" as a style tag
    rich_markup_mode=None,
    cls=OneLineErrors,
)


def _show_version(value: bool) -> None:
    if value:
        from .._version import __version__

        typer.echo(f"linterp {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_show_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    pass


def fail(message: str) -> None:
    """One ``error: …`` line on stderr and exit code 2."""
    typer.echo(f"error: {_one_line(message)}", err=True)
    raise typer.Exit(code=2)


def cli_errors(func):
    """Decorator for a command: LinterpError → one line naming the option, exit 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except LinterpError as exc:
            fail(flag_message(exc))
        except KeyboardInterrupt:
            typer.echo(
                "interrupted; every file written so far is complete (writes are atomic)", err=True
            )
            raise typer.Exit(code=130) from None

    return wrapper


def load_cli_config(config: Path, sets: list[str] | None):
    """The validated config of a command's ``--config`` and ``--set`` options."""
    from ..scenario.config import load_config

    return load_config(config, sets or [])


ConfigOpt = Annotated[
    Path, typer.Option("--config", "-c", help="Scenario TOML file.", show_default=True)
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set", help="Override a config key, e.g. --set plant.parameters=p3dx (repeatable)."
    ),
]
