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

#endif /* LINTERP_TRACKERS_H */
