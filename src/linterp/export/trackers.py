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
    "PATHS",
    "PATH_HEADER",
    "STEPS",
    "TITLES",
    "controller",
    "gains_names",
    "params_lines",
]

KINDS = {k: (f"linterp_{k}", k) for k in ("ramsete", "ltvlqr", "stanley", "pursuit", "rpp")}
# the path followers: their step reads the path; the golden test's is golden_path.h
PATHS = ("stanley", "pursuit", "rpp")
PATH_HEADER = "golden_path.h"
# the trackers whose parameters an export writes but whose law has no C step
PARAMS_ONLY = {
    "ltvmpc": "the ltvmpc controller has no C export (it solves a QP with OSQP every sample); "
    "export its parameters with --lang json, toml or yaml",
}
_FILES = ("lt_real.h", "linterp_baselines.h", "linterp_trackers.h", "linterp_trackers.c")
COPIED = {k: _FILES for k in KINDS}
TITLES = {"ramsete": "RAMSETE tracking controller (WPILib RamseteController)",
          "ltvlqr": "LTV-LQR tracking controller (WPILib LTVUnicycleController style)",
          "stanley": "Stanley path follower for a unicycle (linterp's adaptation)",
          "pursuit": "pure pursuit path follower (Nav2 RPP, regulation off)",
          "rpp": "Regulated Pure Pursuit path follower (Nav2)"}  # fmt: skip
NAMES = {"ramsete": "ramsete_params", "ltvlqr": "ltvlqr_params", "stanley": "stanley_params",
         "pursuit": "pursuit_params", "rpp": "pursuit_params"}  # fmt: skip
STEPS = {"ramsete": "ramsete_step", "ltvlqr": "ltvlqr_step", "stanley": "stanley_step",
         "pursuit": "pursuit_step", "rpp": "pursuit_step"}  # fmt: skip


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


def controller(kind: str, gains: dict, Ts: float):
    """The batch-1 tracker with these parameters (by name, as the table stores them)."""
    from linterp.core.ltvlqr import LTVLQR
    from linterp.core.paths import PurePursuit, Stanley
    from linterp.core.trackers import Ramsete

    kw = {k: [float(gains[k])] for k in gains_names(kind)}
    if kind == "rpp":
        return PurePursuit.regulated(Ts, **kw)
    if kind == "ltvmpc":
        from linterp.core.mpc import LTVMPC

        return LTVMPC(**kw, Ts=Ts)
    cls = {"ramsete": Ramsete, "ltvlqr": LTVLQR, "stanley": Stanley, "pursuit": PurePursuit}
    return cls[kind](**kw, Ts=Ts)


def params_lines(spec, literal) -> tuple[list[str], str]:
    """(designated initialisers of LINTERP_PARAMS, text before it: LQR's gains table)."""
    if spec.kind in ("ramsete", "stanley"):
        return [f".{g} = {literal(spec.gains[g])}" for g in gains_names(spec.kind)], ""
    ctrl = spec.controller()
    if spec.kind in ("pursuit", "rpp"):
        from linterp.core.paths import RPP_SWITCHES

        lines = [f".{g} = {literal(spec.gains[g])}" for g in gains_names(spec.kind)]
        return lines + [f".{s} = {int(getattr(ctrl, s))}" for s in RPP_SWITCHES], ""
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

/* the memory a step stored, in the order of the state columns */
static void ctrl_get(const ctrl_state *s, double *out)
{
    out[0] = (double)*s;
}
"""
_PATH_GLUE = """\
#include "golden_path.h"

typedef int ctrl_state; /* the segment of the last projection */
static const lt_path PATH = {GOLDEN_X, GOLDEN_Y, GOLDEN_DX, GOLDEN_DY, GOLDEN_DDX, GOLDEN_DDY,
                             GOLDEN_N};

static void ctrl_init(ctrl_state *s, const double *v)
{
    (void)v;
    *s = 0;
}

static void ctrl_step(ctrl_state *s, const double *v, lt_real *V, lt_real *W)
{
    STEP(&LINTERP_PARAMS, s, R(X), R(Y), R(THETA), &PATH, V, W);
}

static void ctrl_set(ctrl_state *s, const double *v)
{
    *s = (int)v[ST0];
}

/* the memory a step stored, in the order of the state columns */
static void ctrl_get(const ctrl_state *s, double *out)
{
    out[0] = (double)*s;
}
"""
GLUE = {k: (_PATH_GLUE if k in PATHS else _GLUE).replace("STEP", STEPS[k]) for k in KINDS}


def path_header(spec) -> str:
    """golden_path.h: the tuning scenario's reference as the path the golden test follows."""
    from linterp.scenario import Scenario

    ref = Scenario.from_config(spec.config).reference
    out = ["/* the path of the golden test: the tuning scenario's reference samples */\n"]
    out.append(f"#define GOLDEN_N {ref.x.shape[0]}\n")
    for name in ("x", "y", "dx", "dy", "ddx", "ddy"):
        vals = ", ".join(repr(float(v)) for v in getattr(ref, name))
        out.append(f"static const double GOLDEN_{name.upper()}[GOLDEN_N] = {{{vals}}};\n")
    return "".join(out)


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
_PATH_LOOP = """\
```c
#include "linterp_params.h" /* LINTERP_PARAMS, LINTERP_TS; includes linterp_trackers.h */

/* your path: n samples of position, velocity and acceleration (a reference sampled at Ts) */
static const lt_path path = {{path_x, path_y, path_dx, path_dy, path_ddx, path_ddy, n}};
static int segment;  /* the controller's memory, owned by the caller */

void control_start(void) {{ segment = 0; }}

void control_tick(void)         /* from a {hz} Hz timer: every LINTERP_TS = {Ts} s */
{{
    lt_real V, W;
    STEP(&LINTERP_PARAMS, &segment, odom_x(), odom_y(), odom_theta(), &path, &V, &W);
    set_body_velocity(V, W);
}}
```

A path follower takes the whole path, not a sample of the clock: each step projects the
robot onto the segments from `segment` on (50 of them) and follows the path's speed
profile. `golden_path.h` holds the path of the golden test (the tuning scenario's).
"""
LOOP = {k: (_PATH_LOOP if k in PATHS else _LOOP).replace("STEP", STEPS[k]) for k in KINDS}
