"""The ``linterp`` command line: a thin Typer layer over the library.

The commands are listed here, once, and registered explicitly on :data:`app`; each lives
in its own module as a plain function. numpy and the numerics, pandas, pyarrow,
matplotlib and joblib are imported inside the commands that need them, and the option
choices come from the numpy-free :mod:`linterp._choices`, so ``import linterp.cli`` and
``linterp --help`` load none of them (tests/cli/test_imports.py).
"""

from ._app import app, cli_errors
from .benchmark import benchmark
from .calibrate import calibrate
from .cluster import cluster_demo
from .experiment import experiment
from .export import export
from .inspect import compare, configs, plot
from .report import report
from .robust import robust, validate
from .search import search
from .simulate import simulate
from .tune import tune

__all__ = ["app"]

COMMANDS = {
    "tune": tune,
    "search": search,
    "robust": robust,
    "report": report,
    "simulate": simulate,
    "calibrate": calibrate,
    "cluster-demo": cluster_demo,
    "experiment": experiment,
    "export": export,
    "validate": validate,
    "configs": configs,
    "plot": plot,
    "compare": compare,
    "benchmark": benchmark,
}
for _name, _command in COMMANDS.items():
    # the docstring's first sentence as the list's text (Click would cut at "Sec.")
    app.command(_name, short_help=" ".join((_command.__doc__ or "").split("\n")[0].split()))(
        cli_errors(_command)
    )
