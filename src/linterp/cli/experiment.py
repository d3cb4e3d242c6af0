"""``linterp experiment``: the paper's Section 5 experiments (square, disturbance, circles).

A thin wrapper over :func:`linterp.experiments.api.run_experiments`, which validates
everything before any simulation, then runs, writes the Parquet files and the figure,
and rewrites ``summary.md`` from every experiment file present in ``--out``.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from .._choices import DEFAULT_EXPERIMENT_CONFIG, PLANTS
from ._app import SetOpt

__all__ = ["experiment", "DEFAULT_EXPERIMENT_CONFIG", "Plant"]

# the choices come from the library's table of plants, so the help lists all of them
Plant = Enum("Plant", {k: k for k in PLANTS}, type=str)

_Separate = Annotated[
    bool,
    typer.Option(
        "--separate-circles",
        help="Run each circle on its own, as in the paper (robot at rest at the origin, "
        "the circle from (1.5, 0)), into OUT/circle-r{r}/; default: the three in one run.",
    ),
]
_Gains = Annotated[
    str | None,
    typer.Option(
        help="table1 (the tune files of --results), robust (the best cvar:0.9 gains of "
        "RESULTS/robust, docs/robust-tuning.md), a directory of tune files, or a FILE.toml of "
        "[gains.C1]..[gains.C5] tables (the config's form)."
    ),
]


_Name = Annotated[str, typer.Argument(help="square, disturbance, circles, or all.")]
_Labels = Annotated[
    str, typer.Option(help="Labels to run: C1..C3 = LI p=0..2, C4 = VFO, C5 = Kanayama.")
]
_Config = Annotated[Path, typer.Option("--config", "-c", help="Experiments TOML file.")]
_Out = Annotated[Path, typer.Option(help="Directory for Parquet files, PNGs and summary.md.")]
_PlantOpt = Annotated[Plant | None, typer.Option(help="Plant kind replacing the config's.")]
_Results = Annotated[
    Path | None, typer.Option(help="Directory with tune_*.parquet [config: experiments.results].")
]
_Runs = Annotated[
    int | None,
    typer.Option(min=1, help="Disturbance seeds M [config: experiments.disturbance.runs]."),
]


def experiment(
    name: _Name,
    controllers: _Labels = "C1,C2,C3,C4,C5",
    config: _Config = DEFAULT_EXPERIMENT_CONFIG,
    out: _Out = Path("results/experiments"),
    plant: _PlantOpt = None,
    results: _Results = None,
    runs: _Runs = None,
    sets: SetOpt = None,
    gains: _Gains = None,
    separate_circles: _Separate = False,
):
    """Sec. 5 experiments: one run per controller, Figs. 4–6 layout, summary table."""
    from ..experiments.api import run_experiments

    run_experiments(name=name, controllers=controllers, config=config, out=out,
                    plant=None if plant is None else plant.value, results=results, runs=runs,
                    sets=sets or (), gains=gains, separate_circles=separate_circles,
                    log=typer.echo)  # fmt: skip
