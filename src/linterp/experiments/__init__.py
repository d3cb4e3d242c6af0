"""The paper's Section 5 experiments: which controllers run, with which gains, and the runner.

The scenarios themselves are in :mod:`linterp.scenario.sec5`; the figures and the
summary in :mod:`linterp.report.experiments`; what ``linterp experiment`` does is
:func:`~linterp.experiments.api.run_experiments`.
"""

from .api import run_experiments
from .runner import (
    ControllerSpec,
    build_controller,
    parse_controllers,
    resolve_specs,
    run_experiment,
)

__all__ = [
    "ControllerSpec",
    "build_controller",
    "parse_controllers",
    "resolve_specs",
    "run_experiment",
    "run_experiments",
]
