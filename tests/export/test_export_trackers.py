"""Export of the field's trackers with an explicit law (RAMSETE, LTV-LQR) to C99.

As for LI and the baselines (test_export_c.py): the golden replay within 1e-12 (double)
and, one step at a time, 1e-4 (float); the exported files are the closed loop's own
sources byte for byte and compile warning-free in both precisions, the float object
calling only float <math.h> functions; the C step closed around the Pioneer model follows
the Python run within 1e-9 m (double) and 1 mm (float); a changed gain fails the replay;
the parameter formats carry the tuned parameters under their home-project names.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from export_fixtures import make_table, needs_cc

from linterp import native
from linterp.export import export_controller
from linterp.export.c import COPIED
from linterp.export.native import (
    C_FLAGS,
    NativeController,
    compile_shared,
    find_compiler,
    run_golden_test,
)
from linterp.export.spec import load_spec
from linterp.scenario import Scenario

pytestmark = needs_cc
KINDS = ["ramsete", "ltvlqr"]
PATHS = ["stanley", "pursuit", "rpp"]  # the path followers: golden replay, no ctypes loop


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tracker_tables")
    return {k: make_table(d / k, k, 0, "lsq") for k in KINDS + PATHS}


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("kind", KINDS + PATHS)
def test_golden_replay(tables, kind, precision, tmp_path):
    res = export_controller(tables[kind], out_dir=tmp_path, precision=precision)
    proc = run_golden_test(tmp_path, res.spec, precision)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASS" in proc.stdout and f"{res.golden.n_steps} steps" in proc.stdout
    for name in COPIED[kind]:
        assert (tmp_path / name).read_bytes() == (native.source_dir() / name).read_bytes()


@pytest.mark.parametrize("kind", KINDS)
def test_closed_loop_matches_python(tables, kind, tmp_path):
    spec = load_spec(tables[kind])
    scenario = Scenario.from_config(spec.config)
    python = scenario.run(spec.controller())
    for precision, bound in (("double", 1e-9), ("float", 1e-3)):
        d = tmp_path / precision
        export_controller(tables[kind], out_dir=d, precision=precision)
        lib = compile_shared(d, spec, precision, tmp_path / f"lib_{precision}.so")
        run = scenario.run(NativeController(lib, spec, precision))
        gap = np.hypot(*(run.states[:, :2, 0] - python.states[:, :2, 0]).T).max()
        assert gap <= bound, (precision, gap)


@pytest.mark.parametrize("kind", KINDS + PATHS)
def test_golden_fails_for_a_wrong_parameter(tables, kind, tmp_path):
    res = export_controller(tables[kind], out_dir=tmp_path)
    c = tmp_path / "linterp_params.h"
    text = c.read_text()
    first = {"ramsete": "b", "stanley": "k_e", "pursuit": "lookahead_dist", "rpp": "lookahead_time"}
    if kind in first:
        value = res.spec.gains[first[kind]]
        lit, new = repr(value), repr(value * (1 + 1e-6))
    else:  # K_x of the gains table (the same at every v_r: every row changes)
        K = res.spec.controller().table[0, 0, 0, 0]
        lit, new = repr(float(K)), repr(float(K) * (1 + 1e-9))
    assert lit in text
    c.write_text(text.replace(lit, new))
    proc = run_golden_test(tmp_path, res.spec)
    assert proc.returncode == 1 and "FAIL" in proc.stdout


def test_tracker_source_is_strict_c99_in_both_precisions(tmp_path):
    source = native.source_dir() / "linterp_trackers.c"
    for flags in ((), ("-DLINTERP_FLOAT", "-Wdouble-promotion")):
        obj = tmp_path / f"trk{len(flags)}.o"
        cmd = [find_compiler(), *C_FLAGS, *flags, "-c", "-o", str(obj), str(source)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        if flags and shutil.which("nm"):
            nm = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True).stdout
            called = {line.split()[-1] for line in nm.splitlines() if line.strip()}
            assert called and all(name.endswith("f") for name in called), called


@pytest.mark.parametrize("kind", KINDS + PATHS)
def test_parameter_formats_name_the_home_project_parameters(tables, kind, tmp_path):
    from linterp.core.paths import RPP_DEFAULTS

    res = export_controller(tables[kind], out_dir=tmp_path, lang="json")
    params = json.loads(res.files[0].read_text())
    names = {"ramsete": ("b", "zeta"), "ltvlqr": ("q_x", "q_y", "q_heading", "r_v", "r_omega"),
             "stanley": ("k_e", "k_s", "k_h", "d")}.get(kind, tuple(RPP_DEFAULTS))  # fmt: skip
    assert params["controller"] == kind
    assert {n: params[n] for n in names} == res.spec.gains


def test_mpc_export_refuses_c_in_one_line_and_writes_parameters(tmp_path):
    pytest.importorskip("osqp", reason="the 'mpc' extra (osqp) is not installed")
    from helpers import small_config

    from linterp.errors import LinterpError
    from linterp.io.results import write_tune
    from linterp.tuning import tune

    cfg = small_config("simulation.n_steps=20")
    res = tune(cfg, 0, n=2, seed=3, jobs=1, controller="ltvmpc", backend="sequential")
    table = write_tune(res, tmp_path)
    with pytest.raises(LinterpError) as err:
        export_controller(table, out_dir=tmp_path / "c")
    assert "\n" not in str(err.value) and "no C export" in str(err.value)
    assert not (tmp_path / "c").exists()
    out = export_controller(table, out_dir=tmp_path / "p", lang="toml")
    text = out.files[0].read_text()
    assert 'controller = "ltvmpc"' in text and "q_heading = " in text
