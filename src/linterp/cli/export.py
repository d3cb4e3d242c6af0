"""``linterp export``: a tuned controller as embedded C with golden vectors, or its
parameters as JSON, TOML or ROS 2 YAML.

A thin command over :func:`linterp.export.api.export`; :mod:`linterp.cli`
registers it (wrapped by its ``cli_errors``). Heavy imports happen inside the command.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from linterp.errors import LinterpError

__all__ = ["export"]


def _limits(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 2:
        raise LinterpError(f"--limits must be V_max,W_max (m/s, rad/s), two numbers; got {text!r}")
    return vals


def _summary(res) -> str:
    from linterp.export.params import describe_settings

    s = res.spec
    head = (
        f"export {s.kind} sim {s.sim} of {s.source} ({s.cost_label} {s.cost:.6g}; {describe_settings(s)})"
        f" as {res.lang}" + (f" ({res.precision})" if res.lang == "c" else "")
    )
    lines = [head]
    if res.golden is not None:
        lines.append(
            f"  golden.csv  {res.golden.n_steps} steps of the Python closed loop "
            f"on the tuning scenario (its C^Φ {res.golden.cost:.6g})"
        )
    lines += [f"  wrote       {f}" for f in res.files]
    return "\n".join(lines)


FromOpt = Annotated[
    Path, typer.Option("--from", help="Tuning table (tune_*.parquet) to export from.")
]
BestOpt = Annotated[bool, typer.Option("--best", help="Export the minimum-cost run (default).")]
LangOpt = Annotated[str, typer.Option(help="c (code + golden vectors) | json | toml | yaml.")]
AwOpt = Annotated[
    str | None, typer.Option(help="Bake in LI anti-windup (our extension): none|conditional|clamp.")
]
LimitsOpt = Annotated[
    str | None, typer.Option(help="V_max,W_max in m/s, rad/s (conditional, saturation).")
]
SatOpt = Annotated[
    bool | None,
    typer.Option(
        "--saturate-output/--no-output-limits",
        help="Clip (V, W) to --limits (default: on, at the tuned plant's limits).",
    ),
]
NodeOpt = Annotated[
    str | None, typer.Option(help="ROS 2 node name of --lang yaml (default: stem).")
]
CheckOpt = Annotated[bool, typer.Option("--check", help="Compile and run test_golden (needs cc).")]


def export(
    from_: FromOpt,
    out: Annotated[Path, typer.Option(help="Directory to write the files into.")] = Path("export"),
    best: BestOpt = False,
    sim: Annotated[int | None, typer.Option(help="Export this simulation of the table.")] = None,
    lang: LangOpt = "c",
    precision: Annotated[str | None, typer.Option(help="double (default) | float; C only.")] = None,
    antiwindup: AwOpt = None,
    limits: LimitsOpt = None,
    clamp: Annotated[float | None, typer.Option(help="Bound of antiwindup=clamp (m, rad).")] = None,
    gate: Annotated[float | None, typer.Option(help="Gate in m of antiwindup=conditional.")] = None,
    saturate_output: SatOpt = None,
    node_name: NodeOpt = None,
    check: CheckOpt = False,
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Write into a --out that holds other files.")
    ] = False,
):
    """Export a tuned controller: C99 code with golden vectors, or its gains alone."""
    from linterp.export.api import export as run

    res, proc = run(table=from_, out=out, sim=sim, best=best, lang=lang, precision=precision,
                    antiwindup=antiwindup, limits=_limits(limits), clamp=clamp, gate=gate,
                    saturate_output=saturate_output, node_name=node_name, check=check,
                    overwrite=overwrite)  # fmt: skip
    typer.echo(_summary(res))
    for w in res.warnings:
        typer.echo(f"warning: {w}", err=True)
    if proc is not None:
        typer.echo(proc.stdout.rstrip())
        if proc.returncode != 0:
            raise typer.Exit(code=1)
