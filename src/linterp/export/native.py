"""Run an exported C controller inside linterp: compile it as a shared library and wrap
its step with ctypes as a batch-1 linterp controller.

This is how the closed-loop float test is driven: linterp's own engine and plant (the
Pioneer dynamic model of the table's scenario) close the loop around the C step, so the
comparison needs no second implementation of the plant in C. The library is the
export's copied controller source and a small shim, written beside the library and not
into the export, that hands ctypes the address of the exported ``LINTERP_PARAMS``, the
θ_ref,0 rule of ``linterp_params.h`` and the sizes of the C types.
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from linterp.errors import LinterpError

__all__ = ["C_FLAGS", "find_compiler", "compile_shared", "run_golden_test", "NativeController"]

C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")

SHIM = """\
#include <stddef.h>

#include "linterp_params.h"

const void *linterp_native_params(void) { return &LINTERP_PARAMS; }

/* sizeof lt_real, of the family's state and of its parameters */
size_t linterp_native_size(int what)
{
    return what == 0 ? sizeof(lt_real) : what == 1 ? sizeof(STATE) : sizeof LINTERP_PARAMS;
}
"""
SHIM_LI = """
lt_real linterp_native_theta_ref0(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0)
{
    return linterp_theta_ref0(theta0, dx_ref0, dy_ref0);
}
"""


def find_compiler() -> str | None:
    """The C compiler of $CC (default ``cc``), or None when there is none."""
    return shutil.which(os.environ.get("CC", "cc"))


def _flags(spec, precision: str) -> list[str]:
    from linterp.export.c import build_flags

    return [*C_FLAGS, *build_flags(spec, precision)]


def _compile(cmd: list[str], what: str) -> None:
    cc = find_compiler()
    if cc is None:
        raise LinterpError("no C compiler found (set CC or install cc)")
    proc = subprocess.run([cc, *cmd], capture_output=True, text=True)
    if proc.returncode != 0:
        raise LinterpError(f"compiling {what} failed: {proc.stderr.strip()}")


def compile_shared(
    directory: str | Path, spec, precision: str = "double", out: str | Path | None = None
) -> Path:
    """Compile the controller of an export directory, with its linterp_params.h, into a
    shared library (default ``lib<controller>.so`` in the directory)."""
    from linterp.export.c import COPIED

    d = Path(directory)
    source = COPIED[spec.kind][-1]
    lib = Path(out) if out is not None else d / f"lib{source[:-2]}.so"
    state = "li_state" if spec.kind == "li" else "lt_real"
    shim = lib.with_name(lib.stem + "_shim.c")
    shim.write_text(f"#define STATE {state}\n" + SHIM + (SHIM_LI if spec.kind == "li" else ""))
    cmd = [*_flags(spec, precision), "-fPIC", "-shared", f"-I{d}", "-o", str(lib)]
    _compile([*cmd, str(d / source), str(shim), "-lm"], source)
    return lib


def run_golden_test(
    directory: str | Path, spec, precision: str = "double"
) -> subprocess.CompletedProcess:
    """Compile test_golden.c with the controller (the Makefile's flags) and run it on
    golden.csv; returncode 0 means every judged comparison is within tolerance."""
    from linterp.export.c import COPIED

    d = Path(directory)
    exe = d / "test_golden"
    source = str(d / COPIED[spec.kind][-1])
    _compile([*_flags(spec, precision), "-o", str(exe), str(d / "test_golden.c"), source, "-lm"],
             "test_golden.c")  # fmt: skip
    return subprocess.run([str(exe), str(d / "golden.csv")], capture_output=True, text=True)


def _pmax(spec) -> int:
    """LI_PMAX of the build: the flag the export compiles with (linterp.export.c)."""
    from linterp.export.c import build_flags

    for flag in build_flags(spec, "double"):
        m = re.fullmatch(r"-DLI_PMAX=(\d+)", flag)
        if m:
            return int(m.group(1))
    raise LinterpError("the export sets no LI_PMAX")


def _state_type(kind: str, real, pmax: int):
    """The ctypes mirror of linterp_li.h's li_state (the baselines' state is one lt_real)."""
    if kind != "li":
        return real
    fields = [("theta_ref", real), ("U", (real * 3) * pmax), ("V_feas", real),
              ("W_feas", real), ("has_feasible", ctypes.c_int)]  # fmt: skip
    return type("li_state", (ctypes.Structure,), {"_fields_": fields})


def _ref_type(real):
    """linterp_baselines.h's lt_ref_sample."""
    fields = [(name, real) for name in ("x", "y", "dx", "dy", "ddx", "ddy")]
    return type("lt_ref_sample", (ctypes.Structure,), {"_fields_": fields})


class NativeController:
    """A compiled export as a batch-1 linterp controller (``initial_state``/``step``)."""

    def __init__(self, library: str | Path, spec, precision: str = "double"):
        from linterp.export.c import COPIED
        from linterp.export.trackers import PATHS

        if spec.kind in PATHS:
            raise LinterpError(f"no ctypes wrapper for the path follower {spec.kind}'s C step")
        real = ctypes.c_double if precision == "double" else ctypes.c_float
        self.Ts = spec.Ts
        self.batch = 1
        self.kind = spec.kind
        self.p = spec.p
        self.name = f"C {COPIED[spec.kind][-1]} ({precision})"
        self._lib = lib = ctypes.CDLL(str(library))
        self._real = real
        self._State = _state_type(spec.kind, real, _pmax(spec) if spec.kind == "li" else 0)
        self._Ref = _ref_type(real)
        self._check_sizes()
        lib.linterp_native_params.restype = ctypes.c_void_p
        self._params = ctypes.c_void_p(lib.linterp_native_params())
        out = [ctypes.POINTER(real)] * 2
        if spec.kind == "li":
            self._step = _function(lib.li_step, [ctypes.c_void_p, ctypes.POINTER(self._State),
                                                 *[real] * 7, *out])  # fmt: skip
            self._init = _function(lib.li_init, [ctypes.POINTER(self._State), real])
            self._theta0 = _function(lib.linterp_native_theta_ref0, [real] * 3, real)
        else:
            step = getattr(lib, f"{spec.kind}_step")
            self._step = _function(step, [ctypes.c_void_p, ctypes.POINTER(real), *[real] * 3,
                                          ctypes.POINTER(self._Ref), *out])  # fmt: skip
            if spec.kind == "kanayama":
                self._theta0 = _function(lib.kanayama_theta_r0, [real] * 3, real)
            elif spec.kind != "vfo":  # the field's trackers
                self._theta0 = _function(lib.tracker_theta_r0, [real] * 3, real)

    def _check_sizes(self) -> None:
        """The ctypes mirrors must have the sizes the compiler gave the C types."""
        size = self._lib.linterp_native_size
        size.argtypes, size.restype = [ctypes.c_int], ctypes.c_size_t
        if (size(0), size(1)) != (ctypes.sizeof(self._real), ctypes.sizeof(self._State)):
            raise LinterpError("the compiled export's types do not match linterp's ctypes mirror")

    def params(self) -> dict:
        return {}

    def initial_state(self, pose, reference):
        th = float(np.ravel(pose[2])[0])
        dx, dy = float(np.ravel(reference.dx)[0]), float(np.ravel(reference.dy)[0])
        if self.kind == "vfo":
            return self._real(th)  # theta_a,0 = the robot's heading
        if self.kind != "li":  # Kanayama and the trackers: theta_r,0
            return self._real(self._theta0(th, dx, dy))
        s = self._State()
        self._init(ctypes.byref(s), self._theta0(th, dx, dy))
        return s

    def state_from(self, python_state):
        """The C state holding a Python controller's state (batch member 0)."""
        first = float(np.ravel(python_state[0])[0])
        if self.kind != "li":
            return self._real(first)  # theta_a of VFO, theta_r of Kanayama
        s = self._State()
        self._init(ctypes.byref(s), first)
        U = np.asarray(python_state.U)
        for j in range(U.shape[0]):
            for c in range(3):
                s.U[j][c] = float(U[j, c, 0])
        return s

    def memory(self, state) -> np.ndarray:
        """The state as the Python controller's fields flattened: θ_ref, U_1..U_p (of e_x,
        e_y, e_θ) for LI, θ_a or θ_r for the baselines."""
        if self.kind != "li":
            return np.array([float(state.value)])
        U = [float(state.U[j][c]) for j in range(self.p) for c in range(3)]
        return np.array([float(state.theta_ref), *U])

    def step(self, state, pose, reference, n: int):
        x, y, th = (float(np.ravel(pose[i])[0]) for i in range(3))
        r = reference
        V, W = self._real(), self._real()
        if self.kind == "li":
            s = self._State.from_buffer_copy(state)  # the caller's state stays as it was
            args = (r.x[n], r.y[n], r.x[n + 1], r.y[n + 1])
            self._step(self._params, ctypes.byref(s), x, y, th, *(float(a) for a in args),
                       ctypes.byref(V), ctypes.byref(W))  # fmt: skip
        else:
            s = self._real(state.value)
            ref = self._Ref(
                *(float(getattr(r, f)[n]) for f in ("x", "y", "dx", "dy", "ddx", "ddy"))
            )
            self._step(self._params, ctypes.byref(s), x, y, th, ctypes.byref(ref),
                       ctypes.byref(V), ctypes.byref(W))  # fmt: skip
        return np.array([float(V.value)]), np.array([float(W.value)]), s


def _function(fn, argtypes, restype=None):
    fn.argtypes, fn.restype = argtypes, restype
    return fn
