"""``import linterp.cli`` and every command's ``--help`` load no numpy and no numerics.

Typer needs only the commands' signatures, so the option tables come from the
numpy-free :mod:`linterp._choices` and the commands import the numerics inside their
bodies. This tests which modules are imported, in a fresh interpreter, never a time.
"""

from __future__ import annotations

import json
import subprocess
import sys

from helpers import ROOT

# what `linterp --help` must not pay for (numpy alone was about 0.1-0.3 s of 0.7 s)
NUMERICS = ("numpy", "scipy", "pandas", "pyarrow", "matplotlib", "joblib")


def _loaded_after(code: str) -> list[str]:
    """The numeric modules and linterp's numeric layers loaded after running ``code``."""
    probe = (
        f"{code}\n"
        "import json, sys\n"
        f"heavy = [m for m in {NUMERICS!r} if m in sys.modules]\n"
        "heavy += [m for m in sys.modules if m.split('.')[:2] in (['linterp', 'core'],"
        " ['linterp', 'native'], ['linterp', 'tuning'], ['linterp', 'plants'])]\n"
        "print(json.dumps(sorted(heavy)))\n"
    )
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          cwd=ROOT, env={"PYTHONPATH": str(ROOT / "src")}, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_linterp_cli_loads_no_numpy():
    assert _loaded_after("import linterp.cli") == []


def test_every_command_help_loads_no_numpy():
    code = (
        "import contextlib, io\n"
        "from linterp.cli import COMMANDS, app\n"
        "for name in [None, *COMMANDS]:\n"
        "    args = ['--help'] if name is None else [name, '--help']\n"
        "    with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "        try:\n"
        "            app(args, prog_name='linterp')\n"
        "        except SystemExit as exc:\n"
        "            assert exc.code == 0, (name, exc.code)\n"
        "    assert 'Usage' in out.getvalue(), name\n"
    )
    assert _loaded_after(code) == []


def test_the_option_tables_are_the_librarys():
    """The CLI's choices are the very tables the library checks its arguments against."""
    from linterp import _choices
    from linterp.core import controllers, families
    from linterp.experiments import api as experiments_api
    from linterp.plants import PLANTS
    from linterp.tuning import backends, optimize, spec

    assert tuple(families.FAMILIES) == _choices.FAMILY_NAMES
    assert controllers.V_LAWS is _choices.V_LAWS
    assert PLANTS is _choices.PLANTS
    assert spec.MAX_P == _choices.MAX_P
    assert backends.BACKENDS is _choices.BACKENDS
    assert optimize.METHODS is _choices.METHODS and optimize.ROOT_BOXES is _choices.ROOT_BOXES
    assert experiments_api.DEFAULT_EXPERIMENT_CONFIG is _choices.DEFAULT_EXPERIMENT_CONFIG
