"""The names and limits that options are declared with, in a module that imports nothing.

The command line declares its options (their choices, ranges and defaults) at import,
while numpy and the numerics are imported only inside the commands: ``linterp --help``
then never loads them. So the tables a choice is checked against live here, once, and
the library modules that own them import them from here (``core.controllers.V_LAWS`` is
this module's ``V_LAWS``). This module must stay free of numpy and of every layer
(import-linter contract; ``tests/cli/test_imports.py``).
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "BACKENDS",
    "DEFAULT_EXPERIMENT_CONFIG",
    "FAMILY_NAMES",
    "MAX_P",
    "METHODS",
    "OPEN_EPS",
    "PLANTS",
    "ROOT_BOXES",
    "V_LAWS",
]

# linear-velocity laws of the LI controller (docs/reproduction.md)
V_LAWS = ("paper", "arc", "lsq")
# built-in controller families, in core.families.FAMILIES' order (tested)
FAMILY_NAMES = (
    "li", "vfo", "kanayama", "ramsete", "ltvlqr", "stanley", "pursuit", "rpp", "ltvmpc",
)  # fmt: skip
# every plant kind a config may name; "mujoco" is built lazily (optional extra)
PLANTS = ("pioneer", "mobilesim", "kinematic", "mujoco")
# integrators; the triangular gain system stays well conditioned far beyond
MAX_P = 20
# where tuning's chunks run: linterp's name -> joblib's
BACKENDS = {"loky": "loky", "threads": "threading", "sequential": "sequential", "dask": "dask"}
# search methods of tuning.optimize
METHODS = ("random", "sobol", "cmaes", "tpe")
# the root boxes: the paper's (0.88, 0.99) and the open unit interval kept off its ends
OPEN_EPS = 1e-3
ROOT_BOXES = {"paper": (0.88, 0.99), "open": (OPEN_EPS, 1.0 - OPEN_EPS)}
# `linterp experiment`'s config, relative to the working directory
DEFAULT_EXPERIMENT_CONFIG = Path("configs/experiments.toml")
