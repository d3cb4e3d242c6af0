"""What an export needs to know about the field's trackers (RAMSETE, LTV-LQR), in one place.

The generic export modules (spec, c, c_harness, golden, native, readme) read these
tables next to their own for LI, VFO and Kanayama: the parameter file stem and C prefix,
the copied sources, the parameter structure of ``linterp_params.h``, the glue of the
golden test and the README's control loop. Both trackers keep one number of memory, θ_r.
"""

from __future__ import annotations

__all__ = [
    "COPIED",
    "GLUE",
    "KINDS",
    "LOOP",
    "NAMES",
    "PARAMS_ONLY",
    "TITLES",
    "gains_names",
    "params_lines",
]

KINDS = {"ramsete": ("linterp_ramsete", "ramsete"), "ltvlqr": ("linterp_ltvlqr", "ltvlqr")}
# the trackers whose parameters an export writes but whose law has no C step
PARAMS_ONLY = {
    "ltvmpc": "the ltvmpc controller has no C export (it solves a QP with OSQP every sample); "
    "export its parameters with --lang json, toml or yaml",
    "stanley": "the stanley controller has no C export yet (its step reads the whole path); "
    "export its parameters with --lang json, toml or yaml",
    "pursuit": "the pursuit controller has no C export yet (its step reads the whole path); "
    "export its parameters with --lang json, toml or yaml",
    "rpp": "the rpp controller has no C export yet (its step reads the whole path); "
    "export its parameters with --lang json, toml or yaml",
}
_FILES = ("lt_real.h", "linterp_baselines.h", "linterp_trackers.h", "linterp_trackers.c")
COPIED = {"ramsete": _FILES, "ltvlqr": _FILES}
TITLES = {"ramsete": "RAMSETE tracking controller (WPILib RamseteController)",
          "ltvlqr": "LTV-LQR tracking controller (WPILib LTVUnicycleController style)"}  # fmt: skip
NAMES = {"ramsete": "ramsete_params", "ltvlqr": "ltvlqr_params"}


def gains_names(kind: str) -> tuple[str, ...]:
    """The parameter columns of a tracker's tuning table, in its constructor's order."""
    from linterp.core.ltvlqr import LQR_DEFAULTS
    from linterp.core.paths import RPP_DEFAULTS

    if kind == "ramsete":
        return ("b", "zeta")
    if kind == "stanley":
        return ("k_e", "k_s", "k_h", "d")
    if kind in ("pursuit", "rpp"):
        return tuple(RPP_DEFAULTS)
    return tuple(LQR_DEFAULTS)


def params_lines(spec, literal) -> tuple[list[str], str]:
    """(designated initialisers of LINTERP_PARAMS, text before it: LQR's gains table)."""
    if spec.kind == "ramsete":
        return [f".{g} = {literal(spec.gains[g])}" for g in ("b", "zeta")], ""
    ctrl = spec.controller()
    table = ctrl.table[0].reshape(-1)
    rows = [", ".join(repr(float(v)) for v in table[i : i + 6]) for i in range(0, table.size, 6)]
    body = "".join(f"    {r},\n" for r in rows)
    pre = (f"/* K(v_j), v_j = j * dv, row-major 2 x 3 (u = K e): Bryson's rule from the\n"
           f" * tolerances, DARE at each v_j (v_0 = 1e-4, WPILib's floor) */\n"
           f"static const double LINTERP_LQR_TABLE[{table.size}] = {{\n{body}}};\n\n")  # fmt: skip
    dv = ctrl.v_max / (ctrl.size - 1)
    return [f".dv = {literal(dv)}", f".nv = {int(ctrl.size)}", ".K = LINTERP_LQR_TABLE"], pre


_GLUE = """\
typedef lt_real ctrl_state; /* theta_r */

static void ctrl_init(ctrl_state *s, const double *v)
{
    *s = tracker_theta_r0(R(THETA), R(DX_REF), R(DY_REF));
}

static void ctrl_step(ctrl_state *s, const double *v, lt_real *V, lt_real *W)
{
    const lt_ref_sample r = {R(X_REF), R(Y_REF), R(DX_REF), R(DY_REF), R(DDX_REF), R(DDY_REF)};
    STEP(&LINTERP_PARAMS, s, R(X), R(Y), R(THETA), &r, V, W);
}

static void ctrl_set(ctrl_state *s, const double *v)
{
    *s = R(ST0);
}
"""
GLUE = {k: _GLUE.replace("STEP", f"{k}_step") for k in KINDS}

_LOOP = """\
```c
#include "linterp_params.h" /* LINTERP_PARAMS, LINTERP_TS; includes linterp_trackers.h */

static lt_real theta_r;  /* the controller's memory, owned by the caller */
static unsigned n;

void control_start(void)
{{
    theta_r = tracker_theta_r0(odom_theta(), ref_dx(0), ref_dy(0));
    n = 0;
}}

void control_tick(void)         /* from a {hz} Hz timer: every LINTERP_TS = {Ts} s */
{{
    const lt_ref_sample r = {{ref_x(n), ref_y(n), ref_dx(n), ref_dy(n), ref_ddx(n), ref_ddy(n)}};
    lt_real V, W;
    STEP(&LINTERP_PARAMS, &theta_r, odom_x(), odom_y(), odom_theta(), &r, &V, &W);
    set_body_velocity(V, W);
    ++n;
}}
```

The law is continuous-time, sampled with a zero-order hold: its step takes the
reference position, velocity (m/s) and acceleration (m/s²) at the current sample t_n.
"""
LOOP = {k: _LOOP.replace("STEP", f"{k}_step") for k in KINDS}
