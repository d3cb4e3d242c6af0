"""Each Sec. 5.3 circle in its own run, as in the paper (the tables are in
:mod:`linterp.report.windows`)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..io.names import single_circle_dir
from ..report.experiments import write_summary as write_experiment_summary
from ..report.windows import LABELS
from ..scenario.config import load_config
from ..scenario.sec5 import circles_reference, experiment_scenario
from .runner import resolve_specs, run_experiment

__all__ = ["run_single_circles", "single_circle_scenarios"]


def single_circle_scenarios(base, cfg, radii=None) -> list[tuple[float, object]]:
    """(r, scenario) of each Sec. 5.3 circle alone, as in the paper: the robot where the
    three-circle scenario ``base`` starts it (at rest at the origin), the circle of radius
    r beginning at (1.5, 0), one lap."""
    out = []
    for r in radii or cfg.get("experiments.circles.radii"):
        ref, seg = circles_reference(
            base.Ts,
            [r],
            cfg.get("experiments.circles.speed"),
            tuple(cfg.get("experiments.circles.start")),
            cfg.get("experiments.circles.laps"),
        )
        notes = dict(
            base.notes,
            reference=f"circle r = {r:g} m alone, one lap, from (1.5, 0), robot at rest at the origin",
        )
        scen = dataclasses.replace(
            base, reference=ref, segment=seg, notes=notes, n_steps=ref.n_steps
        )
        out.append((float(r), scen))
    return out


def run_single_circles(results_dir: str | Path, out_root: str | Path, config="configs/experiments.toml",
                       radii=None) -> list[Path]:  # fmt: skip
    """Each Sec. 5.3 circle in its own run (:func:`single_circle_scenarios`); gains from
    ``results_dir`` as ``linterp experiment --results``. Writes ``out_root/circle-r{r}/``
    (files named ``circles_C*.parquet`` like the three-circle experiment)."""
    cfg = load_config(config, [])
    base = experiment_scenario("circles", cfg)
    specs = resolve_specs(cfg, list(LABELS), results_dir)
    out = []
    for r, scen in single_circle_scenarios(base, cfg, radii):
        d = Path(out_root) / single_circle_dir(r)
        d.mkdir(parents=True, exist_ok=True)
        run_experiment(scen, specs, d)
        write_experiment_summary(d, experiments=("circles",))
        out.append(d)
    return out
