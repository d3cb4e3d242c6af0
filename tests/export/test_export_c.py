"""The exported C controllers against linterp's Python ones (issue 15).

Every test compiles with ``cc -std=c99 -Wall -Wextra -Werror -pedantic`` (skipped with a
reason where no C compiler exists) and checks, for p = 0, 1, 2 with each V law, VFO
and Kanayama:

* test_golden: the double build reproduces the Python V, W within 1e-12 of max|V|,
  max|W|; the float build one step at a time within 1e-4 (see linterp.export.golden);
* closed loop: the C step driven by linterp's engine and Pioneer model (through ctypes)
  follows the Python double run's path within 1 mm (float) and 1e-9 m (double);
* the controller files of an export are, byte for byte, the sources of linterp's compiled
  closed loop (linterp.native.source_dir()), and they compile warning-free in both
  precisions, the float build calling only float <math.h> functions.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from export_fixtures import CASES, case_id, make_table, needs_cc
from helpers import TABLE1

from linterp import native
from linterp.export import export_controller
from linterp.export.c import COPIED, TOLERANCE
from linterp.export.native import (
    C_FLAGS,
    NativeController,
    compile_shared,
    find_compiler,
    run_golden_test,
)
from linterp.export.spec import load_spec
from linterp.io.results import read_tune, write_tune
from linterp.scenario import Scenario
from linterp.scenario.config import load_config
from linterp.tuning import tune

pytestmark = needs_cc


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("tables")
    return {case: make_table(d / case_id(case), *case) for case in CASES}


def _judged(stdout: str) -> list[tuple[float, float]]:
    """(rel V, rel W) of the judged comparisons printed by test_golden."""
    out = []
    for line in stdout.splitlines():  # the V, W lines (the state lines are judged apart)
        if line.rstrip().endswith((" ok", " FAIL")) and "max|dV|" in line:
            rel = re.findall(r"\(([0-9.e+-]+) of max", line)
            out.append((float(rel[0]), float(rel[1])))
    return out


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_golden_replay_within_tolerance(tables, case, precision, tmp_path):
    res = export_controller(tables[case], out_dir=tmp_path, precision=precision)
    proc = run_golden_test(tmp_path, res.spec, precision)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    judged = _judged(proc.stdout)
    assert len(judged) == 2  # float: one step on float inputs, and the free run (loose)
    bounds = [TOLERANCE[precision]] * 2 if precision == "double" else [TOLERANCE["float"],
                                                                      TOLERANCE["free"]]  # fmt: skip
    assert all(v <= b and w <= b for (v, w), b in zip(judged, bounds, strict=True))
    assert f"{res.golden.n_steps} steps" in proc.stdout
    state = [ln for ln in proc.stdout.splitlines() if "stored state" in ln and ln.endswith(" ok")]
    assert len(state) == 1  # one step: the memory each step stores is the recorded next


def _closed_loop(spec, directory: Path, precision: str, tmp_path: Path):
    lib = compile_shared(directory, spec, precision, tmp_path / f"lib_{precision}.so")
    scenario = Scenario.from_config(spec.config)
    return scenario.run(NativeController(lib, spec, precision))


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_closed_loop_float_within_a_millimetre(tables, case, tmp_path):
    spec = load_spec(tables[case])
    python = Scenario.from_config(spec.config).run(spec.controller())
    runs = {}
    for precision in ("double", "float"):
        d = tmp_path / precision
        export_controller(tables[case], out_dir=d, precision=precision)
        runs[precision] = _closed_loop(spec, d, precision, tmp_path)
    pos = python.states[:, :2, 0]
    gap = {k: np.hypot(*(r.states[:, :2, 0] - pos).T).max() for k, r in runs.items()}
    assert gap["double"] <= 1e-9
    assert gap["float"] <= 1e-3
    # and the float loop's tracking error stays within 1 mm of the double loop's
    err = {k: np.hypot(*r.errors).ravel() for k, r in runs.items()}
    assert np.abs(err["float"] - err["double"]).max() <= 1e-3


def test_best_run_of_a_p2_table(tables, tmp_path):
    """A tune_li_lsq_p2.parquet: its best run, both builds, and the provenance comment."""
    table = tables[("li", 2, "lsq")]
    df, _ = read_tune(table)
    best = int(df["sim"][df["cost"].idxmin()])
    for precision in ("double", "float"):
        d = tmp_path / precision
        res = export_controller(table, out_dir=d, precision=precision)
        assert res.spec.sim == best
        assert res.golden.cost == pytest.approx(res.spec.cost, rel=1e-12)
        proc = run_golden_test(d, res.spec, precision)
        assert proc.returncode == 0, proc.stdout
        head = (d / "linterp_params.h").read_text()
        assert f"sim {best}" in head and "tune_li_lsq_p2.parquet" in head
        assert all(repr(float(df[r][best])) in head for r in ("r1", "r2", "r3"))
        assert "Generated by linterp 0.1.0" in head


@pytest.mark.parametrize("case", [CASES[7], CASES[-2], CASES[-1]], ids=case_id)
def test_golden_fails_for_a_wrong_gain(tables, case, tmp_path):
    """The replay can fail: one gain changed by 1 part in 1e9 is caught."""
    res = export_controller(tables[case], out_dir=tmp_path)
    c = tmp_path / "linterp_params.h"
    name, value = next(iter(res.spec.gains.items()))
    text = c.read_text()
    lit = repr(value)
    assert lit in text, name
    c.write_text(text.replace(lit, repr(value * (1 + 1e-9))))  # comment and code
    proc = run_golden_test(tmp_path, res.spec)
    assert proc.returncode == 1 and "FAIL" in proc.stdout


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_makefile_check_and_bench(tables, tmp_path):
    export_controller(tables[("li", 2, "lsq")], out_dir=tmp_path, precision="float")
    proc = subprocess.run(["make", "-s", "check"], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0 and "PASS" in proc.stdout, proc.stdout + proc.stderr
    proc = subprocess.run(["make", "-s", "bench"], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "bench").exists()


AW_OPTIONS = {
    "conditional-gate": {"antiwindup": "conditional", "limits": (0.75, 1.745), "gate": 0.3},
    "clamp": {"antiwindup": "clamp", "clamp": 0.05},
    "saturate": {"saturate_output": True, "limits": (0.75, 1.745)},
}


@pytest.mark.parametrize("name", list(AW_OPTIONS))
def test_antiwindup_exports_replay_their_golden(tmp_path, name):
    """At rest 0.5 m off the reference the command saturates: every mode acts."""
    table = make_table(tmp_path, "li", 2, "lsq", "initial.speeds=[0,0]", "initial.pose=[0,-0.5,0]")
    opts = AW_OPTIONS[name]
    for precision in ("double", "float"):
        d = tmp_path / precision
        res = export_controller(table, out_dir=d, precision=precision, options=opts)
        proc = run_golden_test(d, res.spec, precision)
        assert proc.returncode == 0, proc.stdout
    plain = export_controller(table, out_dir=tmp_path / "plain", sim=res.spec.sim)
    assert not np.array_equal(plain.golden.columns["V"], res.golden.columns["V"])


def test_paper_law_float_limit_is_detected_and_warned(tmp_path):
    """The documented limit: the literal paper law loses its digits in float (V divides
    by sin α'). On the best of 20 paper-law runs of the whole Table 1 scenario (the
    first 20 draws of `make table1`'s) the float golden test fails, the double one
    passes, and the export says so."""
    cfg = load_config(TABLE1)
    run = tune(cfg, 2, n=20, seed=0, jobs=1, v_law="paper", backend="sequential")
    table = write_tune(run, tmp_path / "table")
    for precision, code in (("double", 0), ("float", 1)):
        res = export_controller(table, out_dir=tmp_path / precision, precision=precision)
        proc = run_golden_test(tmp_path / precision, res.spec, precision)
        assert proc.returncode == code, proc.stdout
        assert bool(res.warnings) == (precision == "float")
    assert "Caution" in (tmp_path / "float" / "README.md").read_text()


def test_tangent_initial_heading_export(tmp_path):
    """θ_ref,0 = "tangent" with the robot turned away: li_init uses the reference velocity."""
    table = make_table(tmp_path, "li", 1, "lsq", "controller.theta_ref0=tangent",
                       "initial.pose=[0,0,0]")  # fmt: skip
    for precision in ("double", "float"):
        res = export_controller(table, out_dir=tmp_path / precision, precision=precision)
        assert res.spec.theta_ref0 == "tangent"
        proc = run_golden_test(tmp_path / precision, res.spec, precision)
        assert proc.returncode == 0, proc.stdout
    assert res.golden.columns["state_theta_ref"][0] == pytest.approx(np.pi / 4)


@pytest.mark.parametrize("kind", ["li", "vfo", "kanayama"])
def test_exported_controller_is_the_closed_loops_source(tables, kind, tmp_path):
    """The export copies the very files the compiled closed loop is built from: byte for
    byte, nothing generated but linterp_params.h and the harness."""
    case = next(c for c in CASES if c[0] == kind)
    res = export_controller(tables[case], out_dir=tmp_path)
    written = {f.name for f in res.files}
    for name in COPIED[kind]:
        assert (tmp_path / name).read_bytes() == (native.source_dir() / name).read_bytes()
    assert written - set(COPIED[kind]) == {"linterp_params.h", "golden.csv", "test_golden.c",
                                           "bench.c", "Makefile", "README.md"}  # fmt: skip
    assert f"-DLI_PMAX={max(case[1], 1)}" in (tmp_path / "Makefile").read_text() or kind != "li"


@pytest.mark.parametrize("kind", ["li", "vfo", "kanayama"])
def test_copied_sources_are_strict_c99_in_both_precisions(kind, tmp_path):
    """C99 with every warning an error, in double and float; the float object calls only
    the float functions of <math.h> (no double arithmetic pulled in on an FPU-less build)."""
    source = native.source_dir() / COPIED[kind][-1]
    for flags in ((), ("-DLINTERP_FLOAT", "-Wdouble-promotion")):
        obj = tmp_path / f"{kind}{len(flags)}.o"
        cmd = [find_compiler(), *C_FLAGS, *flags, "-c", "-o", str(obj), str(source)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        if flags and shutil.which("nm"):
            nm = subprocess.run(["nm", "-u", str(obj)], capture_output=True, text=True).stdout
            called = {line.split()[-1] for line in nm.splitlines() if line.strip()}
            assert called and all(name.endswith("f") for name in called), called
