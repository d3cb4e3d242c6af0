/* linterp: the analytic plants (see linterp_plants.h); the scalar form of linterp.plants,
 * same operations, same order. */
#include "linterp_plants.h"

/* np.sinc(h / pi) */
static lt_real plant_sinc(lt_real h)
{
    lt_real y = LT_PI * (h / LT_PI);
    if (y == LT_C(0.0)) y = LT_EPS;
    return LT_SIN(y) / y;
}

void kinematic_step(lt_real s[3], lt_real V, lt_real W, lt_real h)
{
    lt_real half = LT_C(0.5) * W * h;
    lt_real arc = V * h * plant_sinc(half); /* B_n of eq. (4), its W -> 0 limit built in */
    lt_real mid = s[2] + half;
    s[0] = s[0] + arc * LT_COS(mid);
    s[1] = s[1] + arc * LT_SIN(mid);
    s[2] = s[2] + W * h;
}

/* (du, dw) of the dynamic model at (u, w), the accelerations clamped */
LT_HOT_INLINE void pioneer_rhs(const pioneer_params *c, lt_real u, lt_real w, lt_real drive_u,
                        lt_real drive_w, lt_real *du, lt_real *dw)
{
    lt_real ku = c->c3 * w * w - c->c4 * u + drive_u;
    lt_real kw = c->c5 * u * w - c->c6 * w + drive_w;
    if (c->saturate_accel) {
        ku = lt_clip(ku, -c->du_max, c->du_max);
        kw = lt_clip(kw, -c->dw_max, c->dw_max);
    }
    *du = ku;
    *dw = kw;
}

/* the derivative of (x, y, psi, u, omega) at one RK4 stage */
typedef struct {
    lt_real x, y, psi, u, w;
} pioneer_deriv;

/* (x, y) move as u cos psi - a w sin psi, u sin psi + a w cos psi. With offset = 0 (the
 * tracked point on the axle, a = 0) the a terms are left out: they are exact zeros
 * there, and a constant offset lets the compiler drop them from the whole substep. */
LT_HOT_INLINE pioneer_deriv pioneer_stage(const pioneer_params *c, int offset, lt_real psi,
                                          lt_real u, lt_real w, lt_real drive_u,
                                          lt_real drive_w)
{
    pioneer_deriv k;
    lt_real sn, co;
    lt_sincos(psi, &sn, &co);
    k.x = offset ? u * co - c->a * w * sn : u * co;
    k.y = offset ? u * sn + c->a * w * co : u * sn;
    k.psi = w;
    pioneer_rhs(c, u, w, drive_u, drive_w, &k.u, &k.w);
    return k;
}

/* acc + f k, per component: the sum ((k1 + 2 k2) + 2 k3) + k4 built one stage at a time,
 * in the same order as written out (f = 1 adds k exactly) */
LT_HOT_INLINE void rk4_add(pioneer_deriv *acc, const pioneer_deriv *k, lt_real f)
{
    acc->x = acc->x + f * k->x;
    acc->y = acc->y + f * k->y;
    acc->psi = acc->psi + f * k->psi;
    acc->u = acc->u + f * k->u;
    acc->w = acc->w + f * k->w;
}

/* One RK4 substep of length h: s + (h/6)(((k1 + 2 k2) + 2 k3) + k4). The stages are
 * written out and summed as they come, so that few values stay live across the sin and
 * cos calls (about a quarter fewer instructions per substep than a loop over stored
 * stages). */
LT_HOT_INLINE void pioneer_substep(const pioneer_params *c, int offset, lt_real *x, lt_real *y,
                                   lt_real *psi, lt_real *u, lt_real *w, lt_real dud,
                                   lt_real dwd)
{
    const lt_real h = c->h, hh = c->hh;
    pioneer_deriv k = pioneer_stage(c, offset, *psi, *u, *w, dud, dwd), acc = k;
    k = pioneer_stage(c, offset, *psi + hh * k.psi, *u + hh * k.u, *w + hh * k.w, dud, dwd);
    rk4_add(&acc, &k, LT_C(2.0));
    k = pioneer_stage(c, offset, *psi + hh * k.psi, *u + hh * k.u, *w + hh * k.w, dud, dwd);
    rk4_add(&acc, &k, LT_C(2.0));
    k = pioneer_stage(c, offset, *psi + h * k.psi, *u + h * k.u, *w + h * k.w, dud, dwd);
    rk4_add(&acc, &k, LT_C(1.0));
    *x = *x + c->h6 * acc.x;
    *y = *y + c->h6 * acc.y;
    *psi = *psi + c->h6 * acc.psi;
    *u = *u + c->h6 * acc.u;
    *w = *w + c->h6 * acc.w;
}

void pioneer_step(const pioneer_params *c, lt_real s[5], lt_real V, lt_real W)
{
    if (c->saturate) {
        V = lt_clip(V, -c->u_max, c->u_max);
        W = lt_clip(W, -c->w_max, c->w_max);
    }
    const lt_real dud = V / c->theta1, dwd = W / c->theta2;
    lt_real x = s[0], y = s[1], psi = s[2], u = s[3], w = s[4];
    const int offset = c->a != LT_C(0.0);
    for (int m = 0; m < c->substeps; m++) {
        if (offset)
            pioneer_substep(c, 1, &x, &y, &psi, &u, &w, dud, dwd);
        else
            pioneer_substep(c, 0, &x, &y, &psi, &u, &w, dud, dwd);
        if (c->saturate) {
            u = lt_clip(u, -c->u_max, c->u_max);
            w = lt_clip(w, -c->w_max, c->w_max);
        }
    }
    s[0] = x;
    s[1] = y;
    s[2] = psi;
    s[3] = u;
    s[4] = w;
}

/* a speed toward its target by at most up*h (speeding up) or down*h (slowing down) */
static lt_real mobilesim_ramp(lt_real v, lt_real target, lt_real up, lt_real down, lt_real h)
{
    lt_real dv = target - v;
    lt_real rate = ((v * dv > 0) || (v == LT_C(0.0)) ? up : down) * h;
    return v + lt_clip(dv, -rate, rate);
}

void mobilesim_step(const mobilesim_params *c, lt_real s[5], lt_real V, lt_real W, lt_real Ts)
{
    V = lt_clip(V, -c->v_max, c->v_max);
    W = lt_clip(W, -c->w_max, c->w_max);
    lt_real h = Ts / (lt_real)c->substeps;
    for (int m = 0; m < c->substeps; m++) {
        lt_real v1 = mobilesim_ramp(s[3], V, c->accel, c->decel, h);
        lt_real w1 = mobilesim_ramp(s[4], W, c->rot_accel, c->rot_decel, h);
        kinematic_step(s, LT_C(0.5) * (s[3] + v1), LT_C(0.5) * (s[4] + w1), h);
        s[3] = v1;
        s[4] = w1;
    }
}
