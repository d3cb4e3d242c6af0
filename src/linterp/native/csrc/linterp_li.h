/* linterp: the linear-interpolation controller with p integrators (Scaglia et al.,
 * Sec. 2.3 steps 1-6, eqs. 9-12 and 20-23), one robot per call.
 *
 * This file is the controller that linterp tunes and simulates (its batched closed loop
 * calls li_step for every member) and the one `linterp export --lang c` copies, so the
 * code a robot runs is the code that produced the tables. C99, <math.h> only, no heap,
 * no globals. The numpy implementation linterp.core.controllers.LinearInterpolation is
 * the readable reference; the two agree to round-off (tests/native).
 */
#ifndef LINTERP_LI_H
#define LINTERP_LI_H

#include "lt_real.h"

#ifndef LI_PMAX
#define LI_PMAX 8 /* the largest number of integrators p a state can hold */
#endif

enum { LI_LAW_PAPER = 0, LI_LAW_ARC = 1, LI_LAW_LSQ = 2 };
enum { LI_AW_NONE = 0, LI_AW_CONDITIONAL = 1, LI_AW_CLAMP = 2, LI_AW_BACKCALC = 3 };

typedef struct {
    lt_real Ts;            /* sampling period, s */
    lt_real k;             /* proportional gain of eq. (11), 0 <= k < 1 */
    lt_real K[LI_PMAX];    /* integral gains K_1..K_p of eqs. (21), (23), s^-j */
    int p;                 /* number of integrators, 0..LI_PMAX */
    int v_law;             /* LI_LAW_*: the linear velocity law */
    int antiwindup;        /* LI_AW_*: linterp's extension, not the paper's */
    int saturate_output;   /* clip (V, W) to (V_max, W_max) */
    lt_real V_max, W_max;  /* output limits, m/s and rad/s (conditional, backcalc, saturate) */
    lt_real clamp;         /* bound of the clamp mode, m and rad */
    lt_real gate;          /* conditional mode: freeze while |e| > gate m (<= 0: no gate) */
    lt_real k_aw;          /* back-calculation gain, (0, 1] */
    lt_real dV_max, dW_max; /* back-calculation rate limits per s (<= 0: none) */
    lt_real hold_delta;    /* stand-still threshold delta in m (0: never held) */
} li_params;

typedef struct {
    lt_real theta_ref;      /* theta_ref,n in rad (eq. 9) */
    lt_real U[LI_PMAX][3];  /* U_1..U_p of (e_x, e_y, e_theta), eqs. (20), (23) */
    lt_real V_feas, W_feas; /* the last feasible command (back-calculation) */
    int has_feasible;
} li_state;

/* Reset at n = 0 with theta_ref,0 (the robot's heading, or the reference's tangent). */
void li_init(li_state *s, lt_real theta_ref0);

/* theta_ref,0 = the reference's tangent at t = 0, atan2(dy_ref0, dx_ref0), unwrapped next
 * to the robot's heading theta0 (theta_ref0 = "tangent" of LinearInterpolation; with the
 * default "state", theta_ref,0 is theta0 itself). */
lt_real li_theta_ref0_tangent(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0);

/* Command (V_n, W_n) for sample n from the measured pose (x, y, theta; theta continuous,
 * not wrapped) and the reference position at n and n + 1; updates the state. */
void li_step(const li_params *c, li_state *s, lt_real x, lt_real y, lt_real theta,
             lt_real x_ref, lt_real y_ref, lt_real x_ref_next, lt_real y_ref_next,
             lt_real *V, lt_real *W);

/* What li_step_checked did: LI_STEP_OK (the command of li_step), or a safe stop. */
enum {
    LI_STEP_OK = 0,
    LI_STEP_NONFINITE_INPUT = 1, /* a pose or reference value is NaN or infinite */
    LI_STEP_HEADING_JUMP = 2,    /* |theta_ref - theta| > LI_HEADING_JUMP: not a heading */
    LI_STEP_NONFINITE_OUTPUT = 3 /* the command came out NaN or infinite */
};

#ifndef LI_HEADING_JUMP
/* the largest heading error a continuous heading can show: theta_ref,n+1 - theta_n lies
 * in [-pi, pi] (eq. 9 with a wrapped turn), and a robot turns far less than pi per Ts */
#define LI_HEADING_JUMP LT_TWO_PI
#endif

/* li_step for a robot: with every input finite and the heading within LI_HEADING_JUMP of
 * theta_ref, the command of li_step and LI_STEP_OK. Otherwise a safe stop: V = W = 0, the
 * state left exactly as it was (the next good sample continues from it) and the status
 * says why. A wrapped yaw (in (-pi, pi]) must go through li_unwrap first. */
int li_step_checked(const li_params *c, li_state *s, lt_real x, lt_real y, lt_real theta,
                    lt_real x_ref, lt_real y_ref, lt_real x_ref_next, lt_real y_ref_next,
                    lt_real *V, lt_real *W);

/* The continuous heading li_step needs, from a wrapped measurement: the angle congruent to
 * theta_wrapped (mod 2 pi) nearest to theta_prev, the previous call's result (or the
 * first measurement itself). */
lt_real li_unwrap(lt_real theta_prev, lt_real theta_wrapped);

/* Linear velocity of one of the three laws (docs/reproduction.md). */
lt_real li_linear_velocity(int law, lt_real d, lt_real alpha, lt_real half,
                           lt_real sigma, lt_real dtheta, lt_real Ts);

#endif /* LINTERP_LI_H */
