"""One keyword-only function per command: what ``linterp <command>`` does, from Python.

Each command of the command line is a thin wrapper over one of these functions, so a
Python user (a notebook, a script) runs exactly what the command runs and gets the same
files:

==================  ============================================  =======================
function            command                                       writes
==================  ============================================  =======================
:func:`tune`        ``linterp tune`` (Monte Carlo, Table 1)       ``tune_*_p{p}.parquet``
:func:`search`      ``linterp search`` (Sobol, CMA-ES, TPE, …)    results and history
:func:`robust_tune` ``linterp robust`` (a scenario set)           matrix, candidates, history
:func:`validate`    ``linterp validate`` (held-out scenarios)     ``validate_{label}.*``
:func:`simulate`    ``linterp simulate`` (one closed-loop run)    a per-step table
:func:`replay`      ``linterp simulate --scenario-set``           a per-step table
:func:`benchmark`   ``linterp benchmark`` (every controller)      matrix, tuning, board
==================  ============================================  =======================

The commands above the tuning layer have theirs in their own layer, which sits above
this one: :func:`linterp.report.report`, :func:`linterp.export.export` and
:func:`linterp.experiments.run_experiments`.

Every function takes the command's options as keyword arguments (``config`` a path, a
packaged name such as ``configs/table1.toml``, or a :class:`~linterp.scenario.Config`;
``sets`` the ``--set`` overrides) and returns what the command prints from. ``log``
receives the command's notes (one line each; the CLI prints them on stderr), ``progress``
draws a progress bar (see :func:`linterp.api.tuning.tune`), ``on_result`` hears each p's
result as soon as its tables are written. Importing this package is cheap: the work
imports numpy, pandas and the rest on call.
"""

from .benchmark import benchmark
from .replay import replay
from .robust import robust_tune, validate
from .simulation import simulate
from .tuning import search, tune

__all__ = ["benchmark", "replay", "robust_tune", "search", "simulate", "tune", "validate"]
