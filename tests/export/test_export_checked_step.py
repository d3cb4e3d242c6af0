"""li_step_checked: a safe stop, a status and an untouched state on input a robot should
never act on; li_unwrap gives li_step the continuous heading a wrapped yaw hides."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from export_fixtures import make_table, needs_cc

from linterp.export import export_controller
from linterp.export.native import find_compiler

pytestmark = needs_cc

PROGRAM = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "linterp_params.h"

/* replays golden.csv's poses through li_step_checked; mode 0: as recorded, mode 1: a NaN
   pose at row BAD, mode 2: theta = 1e30 at row BAD, mode 3: every yaw wrapped to
   (-pi, pi] from row BAD on and unwrapped by li_unwrap. Prints n status V W per row. */
int main(int argc, char **argv)
{
    int mode = argv[1][0] - '0', bad = 20;
    FILE *f = fopen(argv[2], "r");
    char line[8192];
    li_state s, before;
    lt_real th_prev = 0;
    (void)argc;
    if (fgets(line, sizeof line, f) == NULL) return 2;
    for (int n = 0; fgets(line, sizeof line, f) != NULL; ++n) {
        double v[12];
        char *p = line;
        for (int i = 0; i < 12; ++i) { v[i] = strtod(p, &p); ++p; }
        lt_real th = (lt_real)v[3], V, W;
        if (n == 0) li_init(&s, linterp_theta_ref0(th, (lt_real)v[8], (lt_real)v[9]));
        if (mode == 1 && n == bad) th = (lt_real)NAN;
        if (mode == 2 && n == bad) th = (lt_real)1e30;
        if (mode == 3 && n >= bad) {
            lt_real wrapped = (lt_real)atan2(sin(v[3]), cos(v[3]));
            th = n == bad ? li_unwrap((lt_real)v[3], wrapped) : li_unwrap(th_prev, wrapped);
        }
        th_prev = th;
        before = s;
        int st = li_step_checked(&LINTERP_PARAMS, &s, (lt_real)v[1], (lt_real)v[2], th,
                                 (lt_real)v[4], (lt_real)v[5], (lt_real)v[6], (lt_real)v[7],
                                 &V, &W);
        int same = memcmp(&before, &s, sizeof s) == 0;
        printf("%d %d %d %.17g %.17g\n", n, st, same, (double)V, (double)W);
    }
    return 0;
}
"""


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{mode: rows (n, status, state unchanged, V, W)} of the program on one export."""
    d = tmp_path_factory.mktemp("checked")
    table = make_table(d / "t", "li", 2, "lsq")
    export_controller(table, out_dir=d / "x")
    (d / "x" / "checked.c").write_text(PROGRAM)
    exe = d / "x" / "checked"
    cmd = [find_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-DLI_PMAX=2",
           "-o", str(exe), str(d / "x" / "checked.c"), str(d / "x" / "linterp_li.c"), "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = {}
    for mode in "0123":
        proc = subprocess.run([str(exe), mode, str(d / "x" / "golden.csv")], check=True,
                              capture_output=True, text=True)  # fmt: skip
        out[mode] = np.loadtxt(proc.stdout.splitlines())
    header = (d / "x" / "golden.csv").read_text().split("\n", 1)[0].split(",")
    cols = (header.index("V"), header.index("W"))
    return out, np.loadtxt(d / "x" / "golden.csv", delimiter=",", skiprows=1, usecols=cols)


def test_good_input_is_li_step_and_ok(runs):
    rows, golden = runs
    r = rows["0"]
    assert (r[:, 1] == 0).all() and (r[:, 2] == 0).all()  # ok, and the state moved
    np.testing.assert_allclose(r[:, 3:], golden, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode, status", [("1", 1), ("2", 2)])
def test_a_nan_or_absurd_heading_is_a_safe_stop_that_poisons_nothing(runs, mode, status):
    rows, golden = runs
    r, bad = rows[mode], 20
    assert r[bad, 1] == status and r[bad, 2] == 1  # flagged, state untouched
    assert r[bad, 3] == 0 and r[bad, 4] == 0  # V = W = 0
    others = np.delete(r, bad, axis=0)
    assert (others[:, 1] == 0).all() and np.isfinite(others[:, 3:]).all()
    # the step after the bad sample starts from the memory before it: the open-loop
    # replay then equals the recorded trace up to that one skipped integration
    assert np.isfinite(r[bad + 49, 3]) and abs(r[bad + 49, 4]) < 10 * np.abs(golden[:, 1]).max()
    np.testing.assert_array_equal(r[:bad, 3:], rows["0"][:bad, 3:])


def test_a_wrapped_yaw_through_li_unwrap_gives_the_recorded_commands(runs):
    rows, golden = runs
    r = rows["3"]
    assert (r[:, 1] == 0).all()
    np.testing.assert_allclose(r[:, 3:], golden, rtol=0, atol=1e-9)
