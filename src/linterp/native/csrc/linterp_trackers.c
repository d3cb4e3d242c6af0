/* linterp: RAMSETE and LTV-LQR (see linterp_trackers.h); the scalar form of
 * linterp.core.trackers and linterp.core.ltvlqr, same operations, same order. */
#include "linterp_trackers.h"

lt_real tracker_sinc(lt_real x)
{
    lt_real x2 = x * x;
    if (LT_FABS(x) < TRACKER_SINC_SERIES)
        return LT_C(1.0) - x2 / LT_C(6.0) + x2 * x2 / LT_C(120.0);
    return LT_SIN(x) / x;
}

lt_real tracker_theta_r0(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0)
{
    return LT_HYPOT(dx_ref0, dy_ref0) > TRACKER_SPEED_MIN ? LT_ATAN2(dy_ref0, dx_ref0) : theta0;
}

/* the reference's unicycle motion; theta_r is held while the reference stands still */
static void reference_motion(const lt_ref_sample *r, lt_real *theta_r, lt_real *vr,
                             lt_real *wr)
{
    lt_real v = LT_HYPOT(r->dx, r->dy);
    if (v > TRACKER_SPEED_MIN) {
        *theta_r = LT_ATAN2(r->dy, r->dx);
        *wr = (r->dx * r->ddy - r->dy * r->ddx) / (v * v);
        *vr = v;
    } else {
        *wr = LT_C(0.0);
        *vr = LT_C(0.0);
    }
}

/* e = R(theta)^T (p_r - p), wrap(theta_r - theta) */
static void robot_frame_error(const lt_ref_sample *r, lt_real x, lt_real y, lt_real th,
                              lt_real theta_r, lt_real e[3])
{
    lt_real ex = r->x - x, ey = r->y - y;
    lt_real co = LT_COS(th), sn = LT_SIN(th);
    e[0] = co * ex + sn * ey;
    e[1] = -sn * ex + co * ey;
    e[2] = lt_wrap(theta_r - th);
}

void ramsete_step(const ramsete_params *c, lt_real *theta_r, lt_real x, lt_real y,
                  lt_real th, const lt_ref_sample *r, lt_real *V, lt_real *W)
{
    lt_real vd, wd, e[3];
    reference_motion(r, theta_r, &vd, &wd);
    robot_frame_error(r, x, y, th, *theta_r, e);
    lt_real k = LT_C(2.0) * c->zeta * LT_SQRT(wd * wd + c->b * (vd * vd));
    *V = vd * LT_COS(e[2]) + k * e[0];
    *W = wd + k * e[2] + c->b * vd * tracker_sinc(e[2]) * e[1];
}

void ltvlqr_step(const ltvlqr_params *c, lt_real *theta_r, lt_real x, lt_real y,
                 lt_real th, const lt_ref_sample *r, lt_real *V, lt_real *W)
{
    lt_real vr, wr, e[3], K[6];
    reference_motion(r, theta_r, &vr, &wr);
    robot_frame_error(r, x, y, th, *theta_r, e);
    lt_real pos = lt_clip(vr / c->dv, LT_C(0.0), (lt_real)(c->nv - 1));
    int j = (int)pos; /* floor: pos >= 0 (a NaN speed gives row 0, never a wild index) */
    if (!(pos >= LT_C(0.0))) j = 0;
    if (j > c->nv - 2) j = c->nv - 2;
    lt_real frac = pos - (lt_real)j;
    const double *lo = c->K + 6 * j, *hi = lo + 6;
    for (int q = 0; q < 6; q++) K[q] = (lt_real)lo[q] + frac * ((lt_real)hi[q] - (lt_real)lo[q]);
    lt_real u1 = K[0] * e[0] + K[1] * e[1] + K[2] * e[2];
    lt_real u2 = K[3] * e[0] + K[4] * e[1] + K[5] * e[2];
    *V = vr * LT_COS(e[2]) + u1;
    *W = wr + u2;
}
