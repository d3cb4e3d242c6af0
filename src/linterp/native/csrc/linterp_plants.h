/* linterp: the analytic plants, one robot per call, over one sampling period Ts under a
 * zero-order hold: the exact kinematic unicycle (eq. 4), the velocity-input dynamic model
 * of the Pioneer (RK4 with saturations) and the MobileSim model (ramped, clamped speeds).
 * The numpy references are linterp.plants.Kinematic, .Pioneer and .MobileSim. */
#ifndef LINTERP_PLANTS_H
#define LINTERP_PLANTS_H

#include "lt_real.h"

/* The Pioneer model with its constants computed once (what Pioneer.step computes):
 * c3 = theta3/theta1, c4 = theta4/theta1, c5 = -(theta5/theta2), c6 = theta6/theta2,
 * h = Ts/substeps, hh = h/2, h6 = h/6. */
typedef struct {
    lt_real theta1, theta2, c3, c4, c5, c6, a;
    lt_real u_max, w_max, du_max, dw_max;
    int saturate, saturate_accel, substeps;
    lt_real h, hh, h6;
} pioneer_params;

typedef struct {
    lt_real v_max, w_max, accel, decel, rot_accel, rot_decel;
    int substeps;
} mobilesim_params;

/* The exact arc of eq. (4) over a time h: s = (x, y, theta), in place. */
void kinematic_step(lt_real s[3], lt_real V, lt_real W, lt_real h);

/* One Ts of the Pioneer: s = (x, y, psi, u, omega), in place. */
void pioneer_step(const pioneer_params *c, lt_real s[5], lt_real V, lt_real W);

/* One Ts of MobileSim: s = (x, y, theta, v, w), in place. */
void mobilesim_step(const mobilesim_params *c, lt_real s[5], lt_real V, lt_real W, lt_real Ts);

#endif /* LINTERP_PLANTS_H */
