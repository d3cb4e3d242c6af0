/* linterp: the field's trajectory trackers, one robot per call: RAMSETE (WPILib's
 * RamseteController) and LTV-LQR (the robot-frame error LQR with a gains table over the
 * reference speed, as WPILib's LTVUnicycleController builds it). Continuous-time laws
 * applied with a zero-order hold at Ts. The numpy references are
 * linterp.core.trackers.Ramsete and linterp.core.ltvlqr.LTVLQR (same operations, same
 * order). C99, <math.h> only, no heap, no globals. */
#ifndef LINTERP_TRACKERS_H
#define LINTERP_TRACKERS_H

#include "linterp_baselines.h"
#include "lt_real.h"

#define TRACKER_SPEED_MIN LT_C(1e-9) /* reference speed below which theta_r is held */
#define TRACKER_SINC_SERIES LT_C(1e-3) /* |x| below which sinc is its series */

typedef struct { lt_real b, zeta; } ramsete_params; /* rad^2/m^2 and 1/rad, > 0 */

/* LTV-LQR: K(v_j) at v_j = j * dv, j = 0..nv-1, row-major 2 x 3 each (6 numbers), the
 * table computed offline (linterp.core.ltvlqr.gain_table); linear in between, clamped. */
typedef struct { lt_real dv; int nv; const double *K; } ltvlqr_params;

/* sin(x)/x, by 1 - x^2/6 + x^4/120 near 0 */
lt_real tracker_sinc(lt_real x);

/* theta_r,0: the reference's direction at t = 0, or the robot's heading theta0 when the
 * reference starts at rest (as Kanayama's). */
lt_real tracker_theta_r0(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0);

/* RAMSETE: theta_r is its memory (the last defined reference heading). */
void ramsete_step(const ramsete_params *c, lt_real *theta_r, lt_real x, lt_real y,
                  lt_real theta, const lt_ref_sample *r, lt_real *V, lt_real *W);

/* LTV-LQR: theta_r is its memory. */
void ltvlqr_step(const ltvlqr_params *c, lt_real *theta_r, lt_real x, lt_real y,
                 lt_real theta, const lt_ref_sample *r, lt_real *V, lt_real *W);

/* ---- path followers: the reference as a polyline of n samples (linterp.core.paths) */
#define PATH_WINDOW 50 /* segments searched ahead of the previous projection */
#define PATH_SEGMENT_MIN2 LT_C(1e-18) /* squared length below which a segment has no direction */

/* the reference's samples 0..n-1: positions, velocities, accelerations */
typedef struct { const double *x, *y, *dx, *dy, *ddx, *ddy; int n; } lt_path;

/* Stanley for a unicycle: k_e (1/s), k_s (m/s), k_h (1/s), d (m, >= 0) */
typedef struct { lt_real k_e, k_s, k_h, d; } stanley_params;

/* the nearest point of segments *segment..*segment+PATH_WINDOW-1 to (px, py): its
 * segment (into *segment), its fraction t of that segment and the point (qx, qy) */
void path_project(const lt_path *p, lt_real px, lt_real py, int *segment, lt_real *t,
                  lt_real *qx, lt_real *qy);

/* heading, curvature and speed of the path at fraction t of segment j; theta the
 * robot's heading */
void path_motion(const lt_path *p, int j, lt_real t, lt_real theta, lt_real *heading,
                 lt_real *kappa, lt_real *v);

/* Stanley: the segment of the last projection is its memory (0 at n = 0). */
void stanley_step(const stanley_params *c, int *segment, lt_real x, lt_real y, lt_real theta,
                  const lt_path *p, lt_real *V, lt_real *W);

/* Pure pursuit and Nav2's Regulated Pure Pursuit (Nav2's parameter names) */
#define PATH_LOOKAHEAD_SAMPLES 200 /* samples searched past the projection for the carrot */
typedef struct {
    lt_real lookahead_dist, lookahead_time, min_lookahead_dist, max_lookahead_dist;
    lt_real regulated_linear_scaling_min_radius, regulated_linear_scaling_min_speed;
    lt_real rotate_to_heading_min_angle, rotate_to_heading_angular_vel;
    int use_velocity_scaled_lookahead_dist, use_regulated_linear_velocity_scaling;
    int use_rotate_to_heading;
} pursuit_params;

/* the carrot: where the path, walked on from (qx, qy) on segment j, leaves the circle of
 * radius Ld around (x, y) */
void path_lookahead(const lt_path *p, lt_real x, lt_real y, int j, lt_real qx, lt_real qy,
                    lt_real Ld, lt_real *cx, lt_real *cy);

/* (regulated) pure pursuit: the segment of the last projection is its memory */
void pursuit_step(const pursuit_params *c, int *segment, lt_real x, lt_real y, lt_real theta,
                  const lt_path *p, lt_real *V, lt_real *W);

#endif /* LINTERP_TRACKERS_H */
