/* linterp: the batched closed loop. Every member of a batch is one robot: a controller
 * (LI, VFO or Kanayama, with its own gains), a reference row, a plant row, an optional
 * actuator disturbance row, and the cost window. Members never interact, so a member's
 * numbers do not depend on the batch around it, on the blocks or on the threads.
 * The numpy reference is linterp.core.engine.simulate with linterp.core.cost. */
#ifndef LINTERP_LOOP_H
#define LINTERP_LOOP_H

#include <stdint.h>

#include "linterp_li.h"

enum { LT_CTRL_LI = 0, LT_CTRL_VFO = 1, LT_CTRL_KANAYAMA = 2 };
/* the field's trackers (linterp_trackers.h); LT_CTRL_LAST is the largest code */
enum {
    LT_CTRL_RAMSETE = 3, LT_CTRL_LTVLQR = 4, LT_CTRL_STANLEY = 5, LT_CTRL_PURSUIT = 6,
    LT_CTRL_LAST = 6
};
/* the fewest gains per member a controller kind needs (LI: 1 + p) */
int lt_min_gains(int ctrl, int li_p);
enum { LT_PLANT_KINEMATIC = 0, LT_PLANT_PIONEER = 1, LT_PLANT_MOBILESIM = 2 };
/* the raw sums per member; +inf for diverged or never-reached runs is set by the caller */
enum {
    LT_M_COST, LT_M_IAE, LT_M_ISE, LT_M_EFFORT, /* over the cost window (eq. 25) */
    LT_M_COST_WHOLE, LT_M_IAE_WHOLE, LT_M_EFFORT_WHOLE, /* over the whole run */
    LT_M_SATURATED, LT_M_REVERSING, LT_M_CONTROLS, /* counts of applied controls */
    LT_M_PEAK, /* the largest position error inside the cost window */
    LT_M_JERK, /* sum over n >= 1 of ((V_n - V_n-1)^2 + (W_n - W_n-1)^2) / Ts, whole run */
    LT_NMET
};
#define LT_NREF 6       /* x, y, dx, dy, ddx, ddy */
#define LT_NPIONEER 17  /* the doubles of one pioneer_params row */
#define LT_NMOBILESIM 7

typedef struct {
    int N, B, ns;               /* steps, members, state size (3 or 5) */
    int ctrl, ng;               /* controller kind, gains per member */
    li_params li;               /* LI settings; k, K and hold_delta are set per member */
    double hold;                /* LI stand-still fraction eta (delta = eta * step scale) */
    const double *G;            /* (B, ng) gains */
    const double *cs0;          /* (B) initial controller memory (theta_ref, theta_a, theta_r) */
    const double *s0;           /* (B, ns) initial states */
    const double *ref;          /* (R, 6, N + 1) references */
    const double *ref_scale;    /* (R) largest step of each reference, m */
    const int64_t *ref_idx;     /* (B) member -> reference row */
    int plant, npp;             /* plant kind, doubles per plant row */
    const double *pp;           /* (P, npp) plant rows */
    const int64_t *pp_idx;      /* (B) member -> plant row */
    const double *E;            /* (N, 3) additive uncertainty of eq. (18), or NULL */
    const double *dist;         /* (D, N, 2) actuator disturbance rows, or NULL */
    const int64_t *dist_idx;    /* (B) member -> disturbance row */
    double Ts, start_time, reach2, div2; /* window opens at start_time, |e|^2 <= reach2 */
    double sat_V, sat_W;        /* what counts as a saturated command */
    double *met;                /* (B, LT_NMET) */
    int64_t *div, *wstart;      /* (B) divergence sample, window start (-1: never) */
    int record;                 /* also write the traces below */
    double *states, *Vs, *Ws;   /* (N + 1, ns, B), (N, B), (N, B) */
    /* persistent mismatch and named windows (all NULL / -1 by default: the paper's loop) */
    const double *E_rows;       /* (RE, N, 3) per-member additive E_n of eq. (18), or NULL */
    const int64_t *E_idx;       /* (B) member -> E row */
    const double *noise;        /* (RN, N + 1, 3) pose measurement noise, or NULL */
    const int64_t *noise_idx;   /* (B) member -> noise row */
    const int64_t *delay;       /* (B) control delay in samples (<= LT_DMAX), or NULL */
    const int64_t *start_n;     /* (B) first sample the window may open at, or NULL */
    double end_time;            /* the window closes after this time; < 0: never */
} lt_loop;

#define LT_DMAX 64 /* the longest control delay, in samples */

/* Run members lo..hi-1 of the batch. */
void lt_run_members(const lt_loop *L, int lo, int hi);

/* The controller memory of one member as doubles: theta_ref (or theta_a, theta_r), then
 * for LI U[LI_PMAX][3], V_feas, W_feas, has_feasible. */
#define LT_NMEM (1 + 3 * LI_PMAX + 3)

/* One sample of members lo..hi-1 from given states and memories (mem (B, LT_NMEM), in
 * place): the commands into V, W (B), and, with a plant, the next states into s_next
 * (B, ns). ref is (R, 6, 2): each member's reference at n and n + 1; dist (D, 2) and E
 * (3) are the disturbance and uncertainty of this sample, or NULL. The loop above calls
 * the same functions. */
void lt_step_members(const lt_loop *L, double *mem, const double *s, double *V, double *W,
                     double *s_next, int with_plant, int lo, int hi);

#endif /* LINTERP_LOOP_H */
