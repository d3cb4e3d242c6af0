/* linterp: VFO and Kanayama (see linterp_baselines.h); the scalar form of
 * linterp.core.baselines, same operations, same order. */
#include "linterp_baselines.h"

void vfo_step(const vfo_params *c, lt_real *theta_a, lt_real x, lt_real y, lt_real th,
              const lt_ref_sample *r, lt_real *V, lt_real *W)
{
    lt_real kp = c->k_p;
    lt_real h2 = kp * (r->x - x) + r->dx; /* the convergence field h* */
    lt_real h3 = kp * (r->y - y) + r->dy;
    lt_real hn2 = h2 * h2 + h3 * h3;
    int regular = hn2 > VFO_H_MIN * VFO_H_MIN; /* else the direction is undefined */
    lt_real prev = *theta_a;
    lt_real ta = regular ? prev + lt_wrap(LT_ATAN2(h3, h2) - prev) : prev;
    lt_real co = LT_COS(th), sn = LT_SIN(th);
    lt_real v = h2 * co + h3 * sn;
    lt_real dh2 = kp * (r->dx - v * co) + r->ddx;
    lt_real dh3 = kp * (r->dy - v * sn) + r->ddy;
    lt_real dta = regular ? (dh3 * h2 - h3 * dh2) / hn2 : LT_C(0.0);
    *V = v;
    *W = c->k_a * (ta - th) + dta;
    *theta_a = ta;
}

lt_real kanayama_theta_r0(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0)
{
    return LT_HYPOT(dx_ref0, dy_ref0) > KANAYAMA_SPEED_MIN ? LT_ATAN2(dy_ref0, dx_ref0) : theta0;
}

void kanayama_step(const kanayama_params *c, lt_real *theta_r, lt_real x, lt_real y,
                   lt_real th, const lt_ref_sample *r, lt_real *V, lt_real *W)
{
    lt_real vr = LT_HYPOT(r->dx, r->dy), wr = LT_C(0.0);
    if (vr > KANAYAMA_SPEED_MIN) {
        *theta_r = LT_ATAN2(r->dy, r->dx);
        wr = (r->dx * r->ddy - r->dy * r->ddx) / (vr * vr);
    } else {
        vr = LT_C(0.0); /* theta_r keeps its last defined value; harmless times v_r = 0 */
    }
    lt_real ex = r->x - x, ey = r->y - y;
    lt_real co = LT_COS(th), sn = LT_SIN(th);
    lt_real xe = co * ex + sn * ey; /* the error in the robot frame */
    lt_real ye = -sn * ex + co * ey;
    lt_real te = *theta_r - th;
    *V = vr * LT_COS(te) + c->K_x * xe;
    *W = wr + vr * (c->K_y * ye + c->K_theta * LT_SIN(te));
}
