/* linterp: the batched closed loop (see linterp_loop.h): engine.simulate, one member at a
 * time, everything accumulated online. */
#include "linterp_loop.h"

#include "linterp_baselines.h"
#include "linterp_plants.h"
#include "linterp_trackers.h"

typedef struct { /* one member's controller, whatever its kind */
    li_params li;
    li_state lis;
    vfo_params vfo;
    kanayama_params kan;
    ramsete_params ram;
    ltvlqr_params lqr;
    stanley_params stan;
    pursuit_params pp;
    lt_real memory; /* theta_a (VFO) or theta_r (Kanayama) */
} member_ctrl;

typedef struct { /* one member's plant */
    pioneer_params pio;
    mobilesim_params ms;
} member_plant;

int lt_min_gains(int ctrl, int li_p)
{
    switch (ctrl) {
    case LT_CTRL_LI: return 1 + li_p;
    case LT_CTRL_VFO: return 2;
    case LT_CTRL_KANAYAMA: return 3;
    case LT_CTRL_RAMSETE: return 2;
    case LT_CTRL_LTVLQR: return 2 + 6 * 2; /* dv, nv, then at least two table rows */
    case LT_CTRL_STANLEY: return 4;
    case LT_CTRL_PURSUIT: return 11; /* 8 parameters, 3 switches */
    default: return 1;
    }
}

/* the field's trackers: RAMSETE (b, zeta); LTV-LQR (dv, nv, the nv x 6 gains table) */
static void init_tracker(const lt_loop *L, const double *g, member_ctrl *c)
{
    if (L->ctrl == LT_CTRL_RAMSETE) {
        c->ram.b = g[0];
        c->ram.zeta = g[1];
        return;
    }
    if (L->ctrl == LT_CTRL_STANLEY) {
        c->stan.k_e = g[0], c->stan.k_s = g[1], c->stan.k_h = g[2], c->stan.d = g[3];
        return;
    }
    if (L->ctrl == LT_CTRL_PURSUIT) {
        pursuit_params *q = &c->pp;
        q->lookahead_dist = g[0], q->lookahead_time = g[1], q->min_lookahead_dist = g[2];
        q->max_lookahead_dist = g[3], q->regulated_linear_scaling_min_radius = g[4];
        q->regulated_linear_scaling_min_speed = g[5], q->rotate_to_heading_min_angle = g[6];
        q->rotate_to_heading_angular_vel = g[7];
        q->use_velocity_scaled_lookahead_dist = g[8] != 0.0;
        q->use_regulated_linear_velocity_scaling = g[9] != 0.0;
        q->use_rotate_to_heading = g[10] != 0.0;
        return;
    }
    int nv = (int)g[1], room = (L->ng - 2) / 6;
    c->lqr.dv = g[0];
    c->lqr.nv = nv < 2 ? 2 : nv > room ? room : nv; /* never read outside the row */
    c->lqr.K = g + 2;
}

static void init_ctrl(const lt_loop *L, int b, member_ctrl *c)
{
    const double *g = L->G + (int64_t)b * L->ng;
    double m0 = L->cs0 ? L->cs0[b] : 0.0; /* a single step loads its memory afterwards */
    if (L->ctrl == LT_CTRL_LI) {
        c->li = L->li;
        c->li.k = g[0];
        for (int j = 0; j < c->li.p; j++) c->li.K[j] = g[1 + j];
        c->li.hold_delta = L->hold * L->ref_scale[L->ref_idx[b]];
        li_init(&c->lis, m0);
    } else if (L->ctrl >= LT_CTRL_RAMSETE) {
        init_tracker(L, g, c);
    } else if (L->ctrl == LT_CTRL_VFO) {
        c->vfo.k_p = g[0];
        c->vfo.k_a = g[1];
    } else {
        c->kan.K_x = g[0];
        c->kan.K_y = g[1];
        c->kan.K_theta = g[2];
    }
    c->memory = m0;
}

static void init_plant(const lt_loop *L, int b, member_plant *p)
{
    const double *r = L->pp + L->pp_idx[b] * L->npp;
    if (L->plant == LT_PLANT_PIONEER) {
        pioneer_params *c = &p->pio;
        c->theta1 = r[0], c->theta2 = r[1], c->c3 = r[2], c->c4 = r[3], c->c5 = r[4];
        c->c6 = r[5], c->a = r[6], c->u_max = r[7], c->w_max = r[8], c->du_max = r[9];
        c->dw_max = r[10], c->saturate = r[11] != 0.0, c->saturate_accel = r[12] != 0.0;
        c->substeps = (int)r[13], c->h = r[14], c->hh = r[15], c->h6 = r[16];
    } else if (L->plant == LT_PLANT_MOBILESIM) {
        mobilesim_params *c = &p->ms;
        c->v_max = r[0], c->w_max = r[1], c->accel = r[2], c->decel = r[3];
        c->rot_accel = r[4], c->rot_decel = r[5], c->substeps = (int)r[6];
    }
}

static void control(const lt_loop *L, const double *ref, int n, member_ctrl *c,
                    const double *s, double *V, double *W)
{
    const int stride = L->N + 1;
    if (L->ctrl == LT_CTRL_LI) {
        li_step(&c->li, &c->lis, s[0], s[1], s[2], ref[n], ref[stride + n], ref[n + 1],
                ref[stride + n + 1], V, W);
        return;
    }
    if (L->ctrl == LT_CTRL_STANLEY || L->ctrl == LT_CTRL_PURSUIT) { /* path followers */
        lt_path path = {ref, ref + stride, ref + 2 * stride, ref + 3 * stride,
                        ref + 4 * stride, ref + 5 * stride, stride};
        int segment = (int)c->memory;
        if (L->ctrl == LT_CTRL_STANLEY)
            stanley_step(&c->stan, &segment, s[0], s[1], s[2], &path, V, W);
        else
            pursuit_step(&c->pp, &segment, s[0], s[1], s[2], &path, V, W);
        c->memory = segment;
        return;
    }
    lt_ref_sample r = {ref[n], ref[stride + n], ref[2 * stride + n], ref[3 * stride + n],
                       ref[4 * stride + n], ref[5 * stride + n]};
    if (L->ctrl == LT_CTRL_RAMSETE)
        ramsete_step(&c->ram, &c->memory, s[0], s[1], s[2], &r, V, W);
    else if (L->ctrl == LT_CTRL_LTVLQR)
        ltvlqr_step(&c->lqr, &c->memory, s[0], s[1], s[2], &r, V, W);
    else if (L->ctrl == LT_CTRL_VFO)
        vfo_step(&c->vfo, &c->memory, s[0], s[1], s[2], &r, V, W);
    else
        kanayama_step(&c->kan, &c->memory, s[0], s[1], s[2], &r, V, W);
}

/* one Ts of the plant: the disturbance of Sec. 5.2, the plant, then E_n of eq. (18) */
static void plant_step(const lt_loop *L, int b, int n, const member_plant *p, double *s,
                       double V, double W)
{
    if (L->dist) {
        const double *d = L->dist + (L->dist_idx[b] * L->N + n) * 2;
        V = V * (1.0 + d[0]);
        W = W * (1.0 + d[1]);
    }
    if (L->plant == LT_PLANT_PIONEER)
        pioneer_step(&p->pio, s, V, W);
    else if (L->plant == LT_PLANT_MOBILESIM)
        mobilesim_step(&p->ms, s, V, W, L->Ts);
    else
        kinematic_step(s, V, W, L->Ts);
    if (L->E)
        for (int q = 0; q < 3; q++) s[q] = s[q] + L->E[n * 3 + q];
    if (L->E_rows) {
        const double *e = L->E_rows + (L->E_idx[b] * (int64_t)L->N + n) * 3;
        for (int q = 0; q < 3; q++) s[q] = s[q] + e[q];
    }
}

static void record_state(const lt_loop *L, int b, int n, const double *s)
{
    for (int q = 0; q < L->ns; q++) L->states[((int64_t)n * L->ns + q) * L->B + b] = s[q];
}

/* the rest of a frozen member's trace: its state held, its controls zero */
static void record_frozen(const lt_loop *L, int b, int from_state, int from_ctrl,
                          const double *s)
{
    for (int n = from_state; n <= L->N; n++) record_state(L, b, n, s);
    for (int n = from_ctrl; n < L->N; n++) {
        L->Vs[(int64_t)n * L->B + b] = 0.0;
        L->Ws[(int64_t)n * L->B + b] = 0.0;
    }
}

/* sample n: divergence test, then the cost window and the whole-run sums; 0 if diverged */
static int sample(const lt_loop *L, int b, const double *ref, int n, const double *s,
                  double *m, int *open, int64_t *start)
{
    double ex = ref[n] - s[0], ey = ref[L->N + 1 + n] - s[1];
    double e2 = ex * ex + ey * ey;
    int finite = 1;
    for (int q = 0; q < L->ns; q++) finite = finite && lt_finite(s[q]);
    if (!(finite && e2 <= L->div2)) return 0;
    int ok = n * L->Ts >= L->start_time - 1e-12 && (L->reach2 < 0 || e2 <= L->reach2);
    if (L->start_n) ok = ok && n >= L->start_n[b];
    if (ok && !*open) {
        *start = n;
        *open = 1;
    }
    if (*open && (L->end_time < 0 || n * L->Ts <= L->end_time + 1e-12)) {
        m[LT_M_COST] += 0.5 * e2;
        m[LT_M_IAE] += sqrt(e2) * L->Ts;
        m[LT_M_ISE] += e2 * L->Ts;
        m[LT_M_PEAK] = fmax(m[LT_M_PEAK], sqrt(e2));
    }
    m[LT_M_COST_WHOLE] += 0.5 * e2;
    m[LT_M_IAE_WHOLE] += sqrt(e2) * L->Ts;
    return 1;
}

static void count_control(const lt_loop *L, int n, double V, double W, int open, double *m)
{
    double vw = V * V + W * W;
    if (open && (L->end_time < 0 || n * L->Ts <= L->end_time + 1e-12)) m[LT_M_EFFORT] += vw * L->Ts;
    m[LT_M_EFFORT_WHOLE] += vw * L->Ts;
    m[LT_M_SATURATED] += fabs(V) > L->sat_V || fabs(W) > L->sat_W;
    m[LT_M_REVERSING] += V < 0.0;
    m[LT_M_CONTROLS] += 1.0;
}

/* the change of the command since the previous sample, for LT_M_JERK */
static void count_jerk(const lt_loop *L, int n, double V, double W, double *prev, double *m)
{
    if (n > 0) {
        double dv = V - prev[0], dw = W - prev[1];
        m[LT_M_JERK] += (dv * dv + dw * dw) / L->Ts;
    }
    prev[0] = V;
    prev[1] = W;
}

/* the pose the controller sees: the plant's, plus the member's measurement noise at n */
static const double *measured(const lt_loop *L, int b, int n, const double *s, double *buf)
{
    if (!L->noise) return s;
    const double *w = L->noise + (L->noise_idx[b] * (int64_t)(L->N + 1) + n) * 3;
    for (int q = 0; q < L->ns; q++) buf[q] = s[q];
    for (int q = 0; q < 3; q++) buf[q] = s[q] + w[q];
    return buf;
}

/* the command the plant gets at n: the one computed d samples before, or, before
 * sample d, the initial speeds of the state (zero for the kinematic plant) */
static void delayed(const lt_loop *L, int b, int n, double *ring, double *V, double *W)
{
    int64_t d = L->delay ? L->delay[b] : 0;
    if (d <= 0) return;
    int slot = n % (LT_DMAX + 1);
    ring[2 * slot] = *V, ring[2 * slot + 1] = *W;
    if (n < d) {
        *V = L->ns == 5 ? L->s0[(int64_t)b * L->ns + 3] : 0.0;
        *W = L->ns == 5 ? L->s0[(int64_t)b * L->ns + 4] : 0.0;
        return;
    }
    int old = (int)((n - d) % (LT_DMAX + 1));
    *V = ring[2 * old], *W = ring[2 * old + 1];
}

static void run_member(const lt_loop *L, int b)
{
    member_ctrl c;
    member_plant p;
    double s[5], *m = L->met + (int64_t)b * LT_NMET;
    const double *ref = L->ref + L->ref_idx[b] * LT_NREF * (int64_t)(L->N + 1);
    int open = 0;
    int64_t start = -1, div = -1;
    init_ctrl(L, b, &c);
    init_plant(L, b, &p);
    for (int q = 0; q < L->ns; q++) s[q] = L->s0[(int64_t)b * L->ns + q];
    for (int q = 0; q < LT_NMET; q++) m[q] = 0.0;
    double sm[5], prev[2] = {0.0, 0.0}, ring[2 * (LT_DMAX + 1)];
    for (int n = 0; n <= L->N; n++) {
        if (L->record) record_state(L, b, n, s);
        if (!sample(L, b, ref, n, s, m, &open, &start)) {
            div = n;
            if (L->record) record_frozen(L, b, n + 1, n, s);
            break;
        }
        if (n == L->N) break;
        double V, W;
        control(L, ref, n, &c, measured(L, b, n, s, sm), &V, &W);
        if (!(lt_finite(V) && lt_finite(W))) {
            div = n;
            if (L->record) record_frozen(L, b, n + 1, n, s);
            break;
        }
        count_control(L, n, V, W, open, m);
        count_jerk(L, n, V, W, prev, m);
        if (L->record) {
            L->Vs[(int64_t)n * L->B + b] = V;
            L->Ws[(int64_t)n * L->B + b] = W;
        }
        delayed(L, b, n, ring, &V, &W);
        plant_step(L, b, n, &p, s, V, W);
    }
    L->div[b] = div;
    L->wstart[b] = start;
}

void lt_run_members(const lt_loop *L, int lo, int hi)
{
    for (int b = lo; b < hi; b++) run_member(L, b);
}

static void load_memory(const lt_loop *L, const double *mem, member_ctrl *c)
{
    c->memory = mem[0];
    if (L->ctrl != LT_CTRL_LI) return;
    c->lis.theta_ref = mem[0];
    for (int j = 0; j < LI_PMAX; j++)
        for (int q = 0; q < 3; q++) c->lis.U[j][q] = mem[1 + 3 * j + q];
    c->lis.V_feas = mem[1 + 3 * LI_PMAX];
    c->lis.W_feas = mem[2 + 3 * LI_PMAX];
    c->lis.has_feasible = mem[3 + 3 * LI_PMAX] != 0.0;
}

static void store_memory(const lt_loop *L, double *mem, const member_ctrl *c)
{
    if (L->ctrl != LT_CTRL_LI) {
        mem[0] = c->memory;
        return;
    }
    mem[0] = c->lis.theta_ref;
    for (int j = 0; j < LI_PMAX; j++)
        for (int q = 0; q < 3; q++) mem[1 + 3 * j + q] = c->lis.U[j][q];
    mem[1 + 3 * LI_PMAX] = c->lis.V_feas;
    mem[2 + 3 * LI_PMAX] = c->lis.W_feas;
    mem[3 + 3 * LI_PMAX] = c->lis.has_feasible;
}

void lt_step_members(const lt_loop *L, double *mem, const double *s, double *V, double *W,
                     double *s_next, int with_plant, int lo, int hi)
{
    for (int b = lo; b < hi; b++) {
        member_ctrl c;
        member_plant p;
        double *m = mem + (int64_t)b * LT_NMEM;
        const double *ref = L->ref + L->ref_idx[b] * LT_NREF * (int64_t)(L->N + 1);
        init_ctrl(L, b, &c);
        load_memory(L, m, &c);
        control(L, ref, 0, &c, s + (int64_t)b * L->ns, &V[b], &W[b]);
        store_memory(L, m, &c);
        if (!with_plant) continue;
        init_plant(L, b, &p);
        double *sn = s_next + (int64_t)b * L->ns;
        for (int q = 0; q < L->ns; q++) sn[q] = s[(int64_t)b * L->ns + q];
        plant_step(L, b, 0, &p, sn, V[b], W[b]);
    }
}
