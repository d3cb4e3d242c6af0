"""``linterp calibrate``: fit the mujoco plant's effective track.

The heavy imports (the optional ``mujoco`` package) happen inside the command.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..errors import LinterpError
from ._app import DEFAULT_CONFIG, ConfigOpt, SetOpt, load_cli_config

MUJOCO_CONFIG = Path("configs/mujoco.toml")


def _rates(text: str) -> tuple[float, ...]:
    try:
        rates = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise LinterpError(
            f"--rates must be comma-separated yaw rates > 0 rad/s; got {text!r}"
        ) from None
    if not rates or any(not (r > 0 and r < 1e3) for r in rates):
        raise LinterpError(
            f"--rates must be comma-separated yaw rates in (0, 1000) rad/s; got {text!r}"
        )
    return rates


def calibrate(
    config: ConfigOpt = MUJOCO_CONFIG,
    sets: SetOpt = None,
    rates: Annotated[
        str, typer.Option(help="Pure-turn yaw rates W in rad/s, comma-separated.")
    ] = "0.25,0.5,1.0",
    duration: Annotated[
        float, typer.Option(help="Seconds per pure turn (steady state: 2nd half).")
    ] = 4.0,
    out: Annotated[Path | None, typer.Option(help="Write the result as JSON here.")] = None,
):
    """Fit the skid-steer effective track of the mujoco plant so pure turns meet W."""
    rate_values = _rates(rates)
    if not (duration > 0 and duration <= 3600):
        raise LinterpError(f"--duration must be in (0, 3600] s; got {duration}")
    cfg = load_cli_config(config, sets)
    params = cfg.section("plant")
    kind = params.pop("kind")
    if kind != "mujoco":
        raise LinterpError(
            f"calibrate needs plant.kind = 'mujoco'; the config '{config}' has {kind!r}"
            + (f" (try --config {MUJOCO_CONFIG})" if config == DEFAULT_CONFIG else "")
        )
    if out is not None:
        from .._files import ensure_writable_file

        ensure_writable_file(out, "--out")
    try:
        from ..plants.mujoco import calibrate_effective_track
    except ImportError as exc:
        raise LinterpError(str(exc)) from None
    params.pop("effective_track", None)
    res = calibrate_effective_track(rates=rate_values, duration=duration, **params)

    def fmt(v):
        return ", ".join(f"{x:.4f}" for x in v)

    typer.echo(
        f"calibrate mujoco: pure turns W = {fmt(res.rates)} rad/s, {duration:g} s each\n"
        f"  geometric track {res.geometric_track:.4f} m: measured/commanded yaw rate = "
        f"{fmt(res.ratio_geometric)}\n"
        f"  effective track {res.effective_track:.4f} m: measured/commanded yaw rate = "
        f"{fmt(res.ratio_calibrated)}  ({res.iterations} iterations)\n"
        f"  set it with: --set plant.effective_track={res.effective_track:.4f}"
    )
    if out is not None:
        from dataclasses import asdict

        from .._files import atomic_path
        from .._version import library_versions

        record = asdict(res) | {"plant": params, "versions": library_versions("mujoco")}
        with atomic_path(out) as tmp:
            tmp.write_text(json.dumps(record, indent=2) + "\n")
        typer.echo(f"  wrote {out}")
