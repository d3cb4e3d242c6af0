/* linterp: the linear-interpolation controller (see linterp_li.h). Each function is the
 * scalar form of one function of linterp.core.controllers, same operations, same order. */
#include "linterp_li.h"

#define LI_TINY LT_C(1e-12) /* below it the displacement to the target is zero */

/* sin(h)/h with the limit 1 at h = 0 (controllers._sinc) */
static lt_real li_sinc(lt_real h)
{
    lt_real x = h / LT_PI;
    if (x == LT_C(0.0)) x = LT_C(1.0e-20);
    lt_real y = LT_PI * x;
    return LT_SIN(y) / y;
}

lt_real li_linear_velocity(int law, lt_real d, lt_real alpha, lt_real half,
                           lt_real sigma, lt_real dtheta, lt_real Ts)
{
    if (law == LI_LAW_ARC) /* arc length to the target, from the un-smoothed turn */
        return sigma * d / (Ts * li_sinc(half));
    if (law == LI_LAW_LSQ) { /* least squares of the first two rows of eq. (4) */
        lt_real h = LT_C(0.5) * dtheta;
        lt_real s = li_sinc(h);
        lt_real num = d * LT_COS(alpha - h);
        return LT_FABS(s) > LT_C(1e-9) ? num / (Ts * s) : LT_C(0.0);
    }
    /* paper: eq. (10) literally; the denominator floored so V stays finite */
    lt_real s = LT_C(2.0) * LT_SIN(half);
    lt_real eps = LT_C(1e-9), ratio;
    if (LT_FABS(s) < eps)
        ratio = LT_FABS(dtheta) < eps ? LT_C(1.0) : dtheta / (s < 0 ? -eps : eps);
    else
        ratio = dtheta / s;
    return sigma * d * ratio / Ts;
}

void li_init(li_state *s, lt_real theta_ref0)
{
    s->theta_ref = theta_ref0;
    for (int j = 0; j < LI_PMAX; j++)
        s->U[j][0] = s->U[j][1] = s->U[j][2] = LT_C(0.0);
    s->V_feas = s->W_feas = LT_C(0.0);
    s->has_feasible = 0;
}

lt_real li_theta_ref0_tangent(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0)
{
    return theta0 + lt_wrap(LT_ATAN2(dy_ref0, dx_ref0) - theta0);
}

/* (V, W, theta_ref,n+1) toward the target (steps 3-6, eqs. 9, 10, 12); a held member
 * keeps theta_ref,n (the `hold` rule of LinearInterpolation) */
static void li_command(const li_params *c, lt_real x, lt_real y, lt_real th,
                       const lt_real target[3], int held, lt_real theta_ref,
                       lt_real *V, lt_real *W, lt_real *theta_next)
{
    lt_real dx = target[0] - x, dy = target[1] - y;
    lt_real d = LT_HYPOT(dx, dy);
    lt_real alpha = lt_wrap(LT_ATAN2(dy, dx) - th);
    if (!(d > LI_TINY)) alpha = LT_C(0.0); /* nothing to reach */
    if (held) {
        lt_real dtheta = (theta_ref - th) + target[2];
        *V = li_linear_velocity(LI_LAW_LSQ, d, alpha, LT_C(0.0), LT_C(1.0), dtheta, c->Ts);
        *W = dtheta / c->Ts;
        *theta_next = theta_ref;
        return;
    }
    lt_real turn = lt_wrap(LT_C(2.0) * alpha); /* theta_ref,n+1 - theta_n, eq. (9) */
    lt_real half = LT_C(0.5) * turn;
    lt_real sigma = LT_FABS(alpha - half) < LT_C(1.0) ? LT_C(1.0) : LT_C(-1.0);
    lt_real dtheta = turn + target[2]; /* step 5 */
    *W = dtheta / c->Ts;               /* eq. (12) */
    *V = li_linear_velocity(c->v_law, d, alpha, half, sigma, dtheta, c->Ts);
    *theta_next = th + turn;
}

/* sum_j K_j U_j of component q, accumulated from +0.0 as np.einsum does */
static lt_real li_correction(const li_params *c, lt_real U[][3], int q)
{
    lt_real corr = LT_C(0.0);
    for (int j = 0; j < c->p; j++) corr = corr + c->K[j] * U[j][q];
    return corr;
}

/* back-calculation: U_1 += k_aw * (feasible - commanded) displacement / K_1 */
static void li_back_calculate(const li_params *c, li_state *s, lt_real V, lt_real W,
                              lt_real th)
{
    lt_real Vs = V, Ws = W;
    if (c->dV_max > 0 && s->has_feasible) {
        lt_real dv = c->dV_max * c->Ts, dw = c->dW_max * c->Ts;
        Vs = lt_clip(Vs, s->V_feas - dv, s->V_feas + dv);
        Ws = lt_clip(Ws, s->W_feas - dw, s->W_feas + dw);
    }
    Vs = lt_clip(Vs, -c->V_max, c->V_max);
    Ws = lt_clip(Ws, -c->W_max, c->W_max);
    lt_real dV = Vs - V, dW = Ws - W;
    lt_real delta[3] = {dV * c->Ts * LT_COS(th), dV * c->Ts * LT_SIN(th), dW * c->Ts};
    if (c->K[0] != LT_C(0.0)) /* K_1 = 0: nothing to feed back into */
        for (int q = 0; q < 3; q++) s->U[0][q] = s->U[0][q] + c->k_aw * delta[q] / c->K[0];
    s->V_feas = Vs;
    s->W_feas = Ws;
    s->has_feasible = 1;
}

/* conditional integration: is this command saturated (or the robot outside the gate)? */
static int li_saturated(const li_params *c, lt_real V, lt_real W, lt_real ex, lt_real ey)
{
    int sat = LT_FABS(V) > c->V_max || LT_FABS(W) > c->W_max;
    if (c->gate > 0) sat = sat || LT_HYPOT(ex, ey) > c->gate;
    return sat;
}

void li_step(const li_params *c, li_state *s, lt_real x, lt_real y, lt_real th,
             lt_real x_ref, lt_real y_ref, lt_real x_ref_next, lt_real y_ref_next,
             lt_real *V, lt_real *W)
{
    lt_real e[3] = {x_ref - x, y_ref - y, s->theta_ref - th}; /* step 1 */
#ifdef LINTERP_FLOAT
    /* float: the target relative to the robot, x_ref,n+1 - x first. The difference of
     * two nearby floats is exact (Sterbenz), so a robot 12 m from the origin keeps its
     * digits; the double order below would cost ~1e-6 m of offset per step in float. */
    lt_real nxt[3] = {x_ref_next - x, y_ref_next - y, LT_C(0.0)};
    lt_real px = LT_C(0.0), py = LT_C(0.0);
#else
    lt_real nxt[3] = {x_ref_next, y_ref_next, LT_C(0.0)}; /* the numpy reference's order */
    lt_real px = x, py = y;
#endif
    lt_real step = LT_HYPOT(x_ref_next - x_ref, y_ref_next - y_ref);
    int held = step < c->hold_delta && LT_HYPOT(e[0], e[1]) < c->hold_delta;
    lt_real Uold[LI_PMAX][3], base[3], target[3], theta_next;
    for (int q = 0; q < 3; q++) {
        base[q] = nxt[q] - c->k * e[q]; /* eq. (11) */
        for (int j = 0; j < c->p; j++) Uold[j][q] = s->U[j][q];
        if (c->p > 0 && !held) {
            s->U[0][q] = s->U[0][q] + c->Ts * e[q]; /* eq. (20) */
            for (int j = 1; j < c->p; j++)           /* eq. (23), generalised */
                s->U[j][q] = s->U[j][q] + c->Ts * s->U[j - 1][q];
        }
        lt_real corr = li_correction(c, s->U, q);
        if (c->antiwindup == LI_AW_CLAMP) corr = lt_clip(corr, -c->clamp, c->clamp);
        target[q] = base[q] + corr; /* eqs. (21), (23); p = 0 adds +0.0 */
    }
    li_command(c, px, py, th, target, held, s->theta_ref, V, W, &theta_next);
    if (c->antiwindup == LI_AW_CONDITIONAL && c->p > 0 && li_saturated(c, *V, *W, e[0], e[1])) {
        for (int q = 0; q < 3; q++) { /* the command of the previous integrators */
            target[q] = base[q] + li_correction(c, Uold, q);
            for (int j = 0; j < c->p; j++) s->U[j][q] = Uold[j][q];
        }
        li_command(c, px, py, th, target, held, s->theta_ref, V, W, &theta_next);
    }
    s->theta_ref = theta_next;
    if (c->antiwindup == LI_AW_BACKCALC && c->p > 0) li_back_calculate(c, s, *V, *W, th);
    if (c->saturate_output) {
        *V = lt_clip(*V, -c->V_max, c->V_max);
        *W = lt_clip(*W, -c->W_max, c->W_max);
    }
}

lt_real li_unwrap(lt_real theta_prev, lt_real theta_wrapped)
{
    return theta_prev + lt_wrap(theta_wrapped - theta_prev);
}

int li_step_checked(const li_params *c, li_state *s, lt_real x, lt_real y, lt_real theta,
                    lt_real x_ref, lt_real y_ref, lt_real x_ref_next, lt_real y_ref_next,
                    lt_real *V, lt_real *W)
{
    const lt_real in[7] = {x, y, theta, x_ref, y_ref, x_ref_next, y_ref_next};
    int status = LI_STEP_OK;
    for (int i = 0; i < 7; i++)
        if (!lt_finite(in[i])) status = LI_STEP_NONFINITE_INPUT;
    if (status == LI_STEP_OK && !(LT_FABS(s->theta_ref - theta) <= LI_HEADING_JUMP))
        status = LI_STEP_HEADING_JUMP;
    if (status == LI_STEP_OK) {
        const li_state before = *s;
        li_step(c, s, x, y, theta, x_ref, y_ref, x_ref_next, y_ref_next, V, W);
        if (!lt_finite(*V) || !lt_finite(*W)) {
            *s = before; /* a bad command must not leave its integrators behind */
            status = LI_STEP_NONFINITE_OUTPUT;
        }
    }
    if (status != LI_STEP_OK) *V = *W = LT_C(0.0); /* the safe stop */
    return status;
}
