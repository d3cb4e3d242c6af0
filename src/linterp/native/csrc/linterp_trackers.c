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

/* ---- path followers */

void path_project(const lt_path *p, lt_real px, lt_real py, int *segment, lt_real *t_out,
                  lt_real *qx, lt_real *qy)
{
    int last = p->n - 2, i0 = *segment < 0 ? 0 : *segment > last ? last : *segment, bj = i0;
    lt_real best = LT_C(0.0), bt = LT_C(0.0);
    int found = 0;
    for (int k = 0; k < PATH_WINDOW && i0 + k <= last; k++) {
        int j = i0 + k;
        lt_real ax = (lt_real)p->x[j], ay = (lt_real)p->y[j];
        lt_real dx = (lt_real)p->x[j + 1] - ax, dy = (lt_real)p->y[j + 1] - ay;
        lt_real L2 = dx * dx + dy * dy, t = LT_C(0.0);
        if (L2 > PATH_SEGMENT_MIN2)
            t = lt_clip(((px - ax) * dx + (py - ay) * dy) / L2, LT_C(0.0), LT_C(1.0));
        lt_real ex = ax + t * dx - px, ey = ay + t * dy - py;
        lt_real d2 = ex * ex + ey * ey;
        if (!found || d2 < best) {
            best = d2, bj = j, bt = t, found = 1;
        }
    }
    lt_real ax = (lt_real)p->x[bj], ay = (lt_real)p->y[bj];
    *qx = ax + bt * ((lt_real)p->x[bj + 1] - ax);
    *qy = ay + bt * ((lt_real)p->y[bj + 1] - ay);
    *segment = bj;
    *t_out = bt;
}

static lt_real path_speed(const lt_path *p, int j)
{
    lt_real v = LT_HYPOT((lt_real)p->dx[j], (lt_real)p->dy[j]);
    return v > TRACKER_SPEED_MIN ? v : LT_C(0.0);
}

void path_motion(const lt_path *p, int j, lt_real t, lt_real theta, lt_real *heading,
                 lt_real *kappa, lt_real *v)
{
    lt_real ax = (lt_real)p->x[j], ay = (lt_real)p->y[j];
    lt_real sx = (lt_real)p->x[j + 1] - ax, sy = (lt_real)p->y[j + 1] - ay;
    lt_real dx = (lt_real)p->dx[j], dy = (lt_real)p->dy[j];
    lt_real speed = LT_HYPOT(dx, dy);
    int moving = speed > TRACKER_SPEED_MIN;
    lt_real tangent = moving ? LT_ATAN2(dy, dx) : theta;
    *heading = sx * sx + sy * sy > PATH_SEGMENT_MIN2 ? LT_ATAN2(sy, sx) : tangent;
    lt_real num = dx * (lt_real)p->ddy[j] - dy * (lt_real)p->ddx[j];
    *kappa = moving ? num / (speed * speed * speed) : LT_C(0.0);
    lt_real v0 = path_speed(p, j), v1 = path_speed(p, j + 1);
    *v = v0 + t * (v1 - v0);
}

void stanley_step(const stanley_params *c, int *segment, lt_real x, lt_real y, lt_real th,
                  const lt_path *p, lt_real *V, lt_real *W)
{
    lt_real px = x + c->d * LT_COS(th);
    lt_real py = y + c->d * LT_SIN(th);
    lt_real t, qx, qy, heading, kappa, v;
    path_project(p, px, py, segment, &t, &qx, &qy);
    path_motion(p, *segment, t, th, &heading, &kappa, &v);
    lt_real ey = -(qx - px) * LT_SIN(heading) + (qy - py) * LT_COS(heading);
    lt_real cmd = heading + LT_ATAN2(c->k_e * ey, c->k_s + LT_FABS(v));
    *V = v;
    *W = v * kappa + c->k_h * lt_wrap(cmd - th);
}

void path_lookahead(const lt_path *p, lt_real x, lt_real y, int j, lt_real qx, lt_real qy,
                    lt_real Ld, lt_real *cx, lt_real *cy)
{
    int last = p->n - 1;
    lt_real px = qx, py = qy, r2 = Ld * Ld;
    *cx = qx, *cy = qy;
    if ((qx - x) * (qx - x) + (qy - y) * (qy - y) >= r2) return; /* the projection itself */
    for (int k = 1; k <= PATH_LOOKAHEAD_SAMPLES; k++) {
        int i = j + k < last ? j + k : last;
        lt_real zx = (lt_real)p->x[i], zy = (lt_real)p->y[i];
        lt_real ux = zx - x, uy = zy - y;
        if (j + k <= last && ux * ux + uy * uy >= r2) { /* the circle is crossed here */
            lt_real ax = px - x, ay = py - y, dx = zx - px, dy = zy - py;
            lt_real a = dx * dx + dy * dy;
            lt_real b = LT_C(2.0) * (ax * dx + ay * dy);
            lt_real cc = ax * ax + ay * ay - r2;
            lt_real disc = b * b - LT_C(4.0) * a * cc;
            if (disc < LT_C(0.0)) disc = LT_C(0.0);
            lt_real s = (-b + LT_SQRT(disc)) / (LT_C(2.0) * a);
            *cx = px + s * dx, *cy = py + s * dy;
            return;
        }
        *cx = zx, *cy = zy;
        px = zx, py = zy;
    }
}

static lt_real pursuit_lookahead(const pursuit_params *c, lt_real v)
{
    if (!c->use_velocity_scaled_lookahead_dist) return c->lookahead_dist;
    lt_real scaled = c->lookahead_time * LT_FABS(v);
    if (scaled < c->min_lookahead_dist) scaled = c->min_lookahead_dist; /* np.maximum */
    if (c->max_lookahead_dist < scaled) scaled = c->max_lookahead_dist; /* np.minimum */
    return scaled;
}

static lt_real pursuit_regulate(const pursuit_params *c, lt_real v, lt_real kappa)
{
    if (!c->use_regulated_linear_velocity_scaling) return v;
    lt_real r_min = c->regulated_linear_scaling_min_radius;
    int tight = LT_FABS(kappa) * r_min > LT_C(1.0); /* R = 1/|kappa| < r_min */
    lt_real scaled = tight ? v / (LT_FABS(kappa) * r_min) : v;
    if (scaled < c->regulated_linear_scaling_min_speed)
        scaled = c->regulated_linear_scaling_min_speed;
    return v < scaled ? v : scaled; /* never above the path's speed */
}

void pursuit_step(const pursuit_params *c, int *segment, lt_real x, lt_real y, lt_real th,
                  const lt_path *p, lt_real *V, lt_real *W)
{
    lt_real t, qx, qy, heading, kappa_path, v, cx, cy;
    path_project(p, x, y, segment, &t, &qx, &qy);
    path_motion(p, *segment, t, th, &heading, &kappa_path, &v);
    path_lookahead(p, x, y, *segment, qx, qy, pursuit_lookahead(c, v), &cx, &cy);
    lt_real co = LT_COS(th), sn = LT_SIN(th);
    lt_real xL = co * (cx - x) + sn * (cy - y);
    lt_real yL = -sn * (cx - x) + co * (cy - y);
    lt_real d2 = xL * xL + yL * yL;
    lt_real kappa = d2 > PATH_SEGMENT_MIN2 ? LT_C(2.0) * yL / d2 : LT_C(0.0);
    *V = pursuit_regulate(c, v, kappa);
    *W = *V * kappa;
    if (c->use_rotate_to_heading) {
        lt_real angle = LT_ATAN2(yL, xL);
        if (LT_FABS(angle) > c->rotate_to_heading_min_angle) {
            *V = LT_C(0.0);
            *W = (angle > LT_C(0.0) ? LT_C(1.0) : LT_C(-1.0)) * c->rotate_to_heading_angular_vel;
        }
    }
}
