"""Whether the compiled kernel is warm: numba's on-disk cache, probed without compiling."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from helpers import ROOT, SHORT, TABLE1
from typer.testing import CliRunner

from linterp.cli import app
from linterp.plants import kernel

pytestmark = pytest.mark.skipif(not kernel.available(), reason="numba not installed")

NOTE = "note: compiling the simulation kernel once"


def _cached_in_fresh_process(cache_dir) -> str:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), NUMBA_CACHE_DIR=str(cache_dir))
    code = "from linterp.plants import kernel; print(kernel.cached())"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_an_empty_numba_cache_is_reported_cold_without_compiling(tmp_path):
    assert _cached_in_fresh_process(tmp_path / "empty") == "False"
    # the probe did not compile the kernel (loading it checks one small helper, _atan2)
    assert not list((tmp_path / "empty").rglob("*closed_loop*.nbc"))


def test_the_kernel_is_warm_once_it_ran():
    kernel.warm()
    assert kernel.cached() is True


def test_tune_says_once_that_it_compiles_the_kernel(tmp_path, monkeypatch):
    args = ["tune", "--p", "0", "--n", "4", "--quiet", "--config", str(TABLE1), "--set", SHORT[0]]
    monkeypatch.setattr(kernel, "cached", lambda: False)  # as on a fresh install
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "cold")])
    assert res.exit_code == 0, res.output
    assert res.stderr.count(NOTE) == 1 and res.stderr.count("\n") == 1, res.stderr
    monkeypatch.setattr(kernel, "cached", lambda: True)
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "warm")])
    assert res.exit_code == 0 and NOTE not in res.stderr, res.stderr
    # the numpy path compiles nothing and says nothing
    monkeypatch.setattr(kernel, "cached", lambda: False)
    monkeypatch.setenv("LINTERP_KERNEL", "0")
    res = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "numpy")])
    assert res.exit_code == 0 and NOTE not in res.stderr, res.stderr
