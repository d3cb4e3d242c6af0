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
static void pioneer_rhs(const pioneer_params *c, lt_real u, lt_real w, lt_real drive_u,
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

/* the (x, y) derivative at a stage: u cos psi - a w sin psi, u sin psi + a w cos psi */
static void pioneer_xy(const pioneer_params *c, lt_real psi, lt_real u, lt_real w,
                       lt_real *kx, lt_real *ky)
{
    lt_real sn = LT_SIN(psi), co = LT_COS(psi);
    *kx = u * co - c->a * w * sn;
    *ky = u * sn + c->a * w * co;
}

void pioneer_step(const pioneer_params *c, lt_real s[5], lt_real V, lt_real W)
{
    if (c->saturate) {
        V = lt_clip(V, -c->u_max, c->u_max);
        W = lt_clip(W, -c->w_max, c->w_max);
    }
    lt_real dud = V / c->theta1, dwd = W / c->theta2;
    lt_real x = s[0], y = s[1], psi = s[2], u = s[3], w = s[4];
    static const lt_real stage_c[3] = {0.5, 0.5, 1.0}; /* h/2, h/2, h */
    for (int m = 0; m < c->substeps; m++) {
        lt_real kx[4], ky[4], kp[4], ku[4], kw[4];
        lt_real ps = psi, us = u, ws = w;
        for (int i = 0; i < 4; i++) { /* the four RK4 stages */
            pioneer_xy(c, ps, us, ws, &kx[i], &ky[i]);
            kp[i] = ws;
            pioneer_rhs(c, us, ws, dud, dwd, &ku[i], &kw[i]);
            if (i < 3) {
                lt_real hs = stage_c[i] == LT_C(1.0) ? c->h : c->hh;
                ps = psi + hs * kp[i];
                us = u + hs * ku[i];
                ws = w + hs * kw[i];
            }
        }
        /* s + (h/6)(((k1 + 2 k2) + 2 k3) + k4) */
        x = x + c->h6 * (kx[0] + LT_C(2.0) * kx[1] + LT_C(2.0) * kx[2] + kx[3]);
        y = y + c->h6 * (ky[0] + LT_C(2.0) * ky[1] + LT_C(2.0) * ky[2] + ky[3]);
        psi = psi + c->h6 * (kp[0] + LT_C(2.0) * kp[1] + LT_C(2.0) * kp[2] + kp[3]);
        u = u + c->h6 * (ku[0] + LT_C(2.0) * ku[1] + LT_C(2.0) * ku[2] + ku[3]);
        w = w + c->h6 * (kw[0] + LT_C(2.0) * kw[1] + LT_C(2.0) * kw[2] + kw[3]);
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
