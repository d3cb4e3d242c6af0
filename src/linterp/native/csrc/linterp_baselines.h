/* linterp: the baseline tracking controllers, one robot per call: VFO (Michalek &
 * Kozlowski 2010, the paper's C4) and Kanayama et al. (1990, C5). Continuous-time laws
 * applied with a zero-order hold at Ts. The numpy references are
 * linterp.core.baselines.VFO and .Kanayama. C99, <math.h> only, no heap, no globals. */
#ifndef LINTERP_BASELINES_H
#define LINTERP_BASELINES_H

#include "lt_real.h"

#define VFO_H_MIN LT_C(1e-9)     /* |h*| below which theta_a is held (m/s) */
#define KANAYAMA_SPEED_MIN LT_C(1e-9) /* reference speed below which theta_r is held */

typedef struct { lt_real k_p, k_a; } vfo_params;          /* 1/s, k_a > k_p > 0 */
typedef struct { lt_real K_x, K_y, K_theta; } kanayama_params; /* 1/s, 1/m^2, 1/m */

/* The reference at sample n: position (m), velocity (m/s), acceleration (m/s^2). */
typedef struct { lt_real x, y, dx, dy, ddx, ddy; } lt_ref_sample;

/* VFO: theta_a is its memory (the continuous atan2), theta_a,0 = the robot's heading. */
void vfo_step(const vfo_params *c, lt_real *theta_a, lt_real x, lt_real y, lt_real theta,
              const lt_ref_sample *r, lt_real *V, lt_real *W);

/* Kanayama's theta_r,0: the reference's direction at t = 0, or the robot's heading theta0
 * when the reference starts at rest (Kanayama.initial_state). */
lt_real kanayama_theta_r0(lt_real theta0, lt_real dx_ref0, lt_real dy_ref0);

/* Kanayama: theta_r is its memory (the last defined reference heading). */
void kanayama_step(const kanayama_params *c, lt_real *theta_r, lt_real x, lt_real y,
                   lt_real theta, const lt_ref_sample *r, lt_real *V, lt_real *W);

#endif /* LINTERP_BASELINES_H */
