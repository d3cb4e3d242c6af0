/* linterp.native._loop: the CPython binding of the batched closed loop.
 *
 * One function, run(), takes the packed arrays of linterp.native.loop (any object with
 * the buffer protocol: numpy arrays) and runs the batch on `threads` threads with the
 * GIL released. The sizes are checked here again, so a wrong call is a ValueError, never
 * a read outside a buffer. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <pthread.h>
#include <string.h>

#include "linterp_loop.h"

enum { /* the int64 header: ints[] */
    I_N, I_B, I_NS, I_CTRL, I_NG, I_R, I_PLANT, I_NPP, I_P, I_D, I_HAS_E, I_RECORD,
    I_THREADS, I_LI_P, I_LI_LAW, I_LI_AW, I_LI_SAT, I_NINTS
};
enum { /* the float64 header: flts[] */
    F_TS, F_START, F_REACH2, F_DIV2, F_SAT_V, F_SAT_W, F_HOLD, F_VMAX, F_WMAX, F_CLAMP,
    F_GATE, F_KAW, F_DVMAX, F_DWMAX, F_NFLTS
};
#define NBUF 19

/* The members are handed out in small blocks from a shared counter, not cut into one
 * range per thread: runs that diverge stop early, so equal ranges are unequal work.
 * Which thread runs a member never changes its numbers (members do not interact). */
#define GRAIN 8

typedef struct {
    const lt_loop *L;
    pthread_mutex_t lock;
    int next;
} work_queue;

static int take(work_queue *q, int *lo, int *hi)
{
    pthread_mutex_lock(&q->lock);
    *lo = q->next;
    *hi = *lo + GRAIN < q->L->B ? *lo + GRAIN : q->L->B;
    q->next = *hi;
    pthread_mutex_unlock(&q->lock);
    return *lo < *hi;
}

static void *run_job(void *arg)
{
    work_queue *q = (work_queue *)arg;
    int lo, hi;
    while (take(q, &lo, &hi)) lt_run_members(q->L, lo, hi);
    return NULL;
}

static int check(Py_buffer *b, Py_ssize_t items, Py_ssize_t itemsize, const char *name)
{
    if (b->len < items * itemsize) {
        PyErr_Format(PyExc_ValueError, "linterp native loop: buffer %s holds %zd bytes, "
                     "needs %zd", name, b->len, items * itemsize);
        return 0;
    }
    return 1;
}

static int fill(lt_loop *L, const int64_t *I, const double *F)
{
    memset(L, 0, sizeof *L);
    L->end_time = -1.0; /* the window never closes unless run_ext says otherwise */
    L->N = (int)I[I_N], L->B = (int)I[I_B], L->ns = (int)I[I_NS], L->ctrl = (int)I[I_CTRL];
    L->ng = (int)I[I_NG], L->plant = (int)I[I_PLANT], L->npp = (int)I[I_NPP];
    L->record = (int)I[I_RECORD];
    L->li.p = (int)I[I_LI_P], L->li.v_law = (int)I[I_LI_LAW];
    L->li.antiwindup = (int)I[I_LI_AW], L->li.saturate_output = (int)I[I_LI_SAT];
    L->Ts = F[F_TS], L->start_time = F[F_START], L->reach2 = F[F_REACH2];
    L->div2 = F[F_DIV2], L->sat_V = F[F_SAT_V], L->sat_W = F[F_SAT_W], L->hold = F[F_HOLD];
    L->li.Ts = F[F_TS], L->li.V_max = F[F_VMAX], L->li.W_max = F[F_WMAX];
    L->li.clamp = F[F_CLAMP], L->li.gate = F[F_GATE], L->li.k_aw = F[F_KAW];
    L->li.dV_max = F[F_DVMAX], L->li.dW_max = F[F_DWMAX];
    if (L->N < 1 || L->B < 1 || (L->ns != 3 && L->ns != 5) || L->li.p < 0 ||
        L->li.p > LI_PMAX || L->ctrl < 0 || L->ctrl > LT_CTRL_LAST || L->plant < 0 || L->plant > 2 ||
        (L->plant != LT_PLANT_KINEMATIC && L->ns != 5)) {
        PyErr_SetString(PyExc_ValueError, "linterp native loop: bad sizes or codes");
        return 0;
    }
    return 1;
}

static int check_all(const lt_loop *L, const int64_t *I, Py_buffer *b)
{
    Py_ssize_t B = L->B, N = L->N, R = I[I_R], P = I[I_P], D = I[I_D];
    Py_ssize_t T = L->record ? (N + 1) * L->ns * B : 0, C = L->record ? N * B : 0;
    Py_ssize_t need_pp = L->plant == LT_PLANT_PIONEER ? LT_NPIONEER
                         : L->plant == LT_PLANT_MOBILESIM ? LT_NMOBILESIM : 0;
    if (L->npp < need_pp || L->ng < lt_min_gains(L->ctrl, L->li.p)) {
        PyErr_SetString(PyExc_ValueError, "linterp native loop: too few parameters");
        return 0;
    }
    return check(&b[2], B * L->ng, 8, "G") && check(&b[3], B, 8, "cs0") &&
           check(&b[4], B * L->ns, 8, "s0") && check(&b[5], R * LT_NREF * (N + 1), 8, "ref") &&
           check(&b[6], B, 8, "ref_idx") && check(&b[7], R, 8, "ref_scale") &&
           check(&b[8], P * L->npp, 8, "pp") && check(&b[9], B, 8, "pp_idx") &&
           check(&b[10], I[I_HAS_E] ? N * 3 : 0, 8, "E") && check(&b[11], D * N * 2, 8, "dist") &&
           check(&b[12], D ? B : 0, 8, "dist_idx") && check(&b[13], B * LT_NMET, 8, "met") &&
           check(&b[14], B, 8, "div") && check(&b[15], B, 8, "wstart") &&
           check(&b[16], T, 8, "states") && check(&b[17], C, 8, "Vs") && check(&b[18], C, 8, "Ws");
}

/* the member -> row indices must point inside their tables */
static int check_indices(const int64_t *idx, Py_ssize_t B, int64_t rows, const char *name)
{
    for (Py_ssize_t b = 0; b < B; b++)
        if (idx[b] < 0 || idx[b] >= rows) {
            PyErr_Format(PyExc_ValueError, "linterp native loop: %s out of range", name);
            return 0;
        }
    return 1;
}

static void attach(lt_loop *L, const int64_t *I, Py_buffer *b)
{
    L->G = b[2].buf, L->cs0 = b[3].buf, L->s0 = b[4].buf, L->ref = b[5].buf;
    L->ref_idx = b[6].buf, L->ref_scale = b[7].buf, L->pp = b[8].buf, L->pp_idx = b[9].buf;
    L->E = I[I_HAS_E] ? b[10].buf : NULL;
    L->dist = I[I_D] ? b[11].buf : NULL;
    L->dist_idx = I[I_D] ? b[12].buf : NULL;
    L->met = b[13].buf, L->div = b[14].buf, L->wstart = b[15].buf;
    L->states = b[16].buf, L->Vs = b[17].buf, L->Ws = b[18].buf;
}

static void run_threads(const lt_loop *L, int threads)
{
    pthread_t tid[64];
    int started[64] = {0};
    work_queue q = {L, PTHREAD_MUTEX_INITIALIZER, 0};
    if (threads < 1) threads = 1;
    if (threads > 64) threads = 64;
    if (threads > (L->B + GRAIN - 1) / GRAIN) threads = (L->B + GRAIN - 1) / GRAIN;
    for (int t = 1; t < threads; t++)
        started[t] = pthread_create(&tid[t], NULL, run_job, &q) == 0;
    run_job(&q); /* this thread works too; with no thread to be had it does it all */
    for (int t = 1; t < threads; t++)
        if (started[t]) pthread_join(tid[t], NULL);
    pthread_mutex_destroy(&q.lock);
}

static PyObject *loop_run(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer b[NBUF];
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*y*y*y*w*w*w*w*w*w*", &b[0], &b[1], &b[2],
                          &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9], &b[10], &b[11],
                          &b[12], &b[13], &b[14], &b[15], &b[16], &b[17], &b[18]))
        return NULL;
    PyObject *result = NULL;
    lt_loop L;
    const int64_t *I = b[0].buf;
    if (check(&b[0], I_NINTS, 8, "ints") && check(&b[1], F_NFLTS, 8, "floats") &&
        fill(&L, I, b[1].buf) && check_all(&L, I, b) &&
        check_indices(b[6].buf, L.B, I[I_R], "ref_idx") &&
        check_indices(b[9].buf, L.B, I[I_P], "pp_idx") &&
        (!I[I_D] || check_indices(b[12].buf, L.B, I[I_D], "dist_idx"))) {
        attach(&L, I, b);
        int threads = (int)I[I_THREADS];
        Py_BEGIN_ALLOW_THREADS
        run_threads(&L, threads);
        Py_END_ALLOW_THREADS
        result = Py_NewRef(Py_None);
    }
    for (int i = 0; i < NBUF; i++)
        if (b[i].obj) PyBuffer_Release(&b[i]);
    return result;
}

/* step(ints, floats, G, mem, s, ref, ref_idx, ref_scale, pp, pp_idx, E, dist, dist_idx,
 *      V, W, s_next): one sample of every member (ints[I_RECORD]: also step the plant) */
static PyObject *loop_step(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer b[16];
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "y*y*y*w*y*y*y*y*y*y*y*y*y*w*w*w*", &b[0], &b[1], &b[2],
                          &b[3], &b[4], &b[5], &b[6], &b[7], &b[8], &b[9], &b[10], &b[11],
                          &b[12], &b[13], &b[14], &b[15]))
        return NULL;
    PyObject *result = NULL;
    lt_loop L;
    const int64_t *I = b[0].buf;
    if (check(&b[0], I_NINTS, 8, "ints") && check(&b[1], F_NFLTS, 8, "floats") &&
        fill(&L, I, b[1].buf) && L.N == 1) {
        Py_ssize_t B = L.B, R = I[I_R], P = I[I_P], D = I[I_D];
        int with_plant = L.record;
        L.record = 0;
        if (check(&b[2], B * L.ng, 8, "G") && check(&b[3], B * LT_NMEM, 8, "mem") &&
            check(&b[4], B * L.ns, 8, "s") && check(&b[5], R * LT_NREF * 2, 8, "ref") &&
            check(&b[6], B, 8, "ref_idx") && check(&b[7], R, 8, "ref_scale") &&
            check(&b[8], P * L.npp, 8, "pp") && check(&b[9], B, 8, "pp_idx") &&
            check(&b[10], I[I_HAS_E] ? 3 : 0, 8, "E") && check(&b[11], D * 2, 8, "dist") &&
            check(&b[12], D ? B : 0, 8, "dist_idx") && check(&b[13], B, 8, "V") &&
            check(&b[14], B, 8, "W") && check(&b[15], with_plant ? B * L.ns : 0, 8, "s_next") &&
            check_indices(b[6].buf, B, R, "ref_idx") && check_indices(b[9].buf, B, P, "pp_idx") &&
            (!D || check_indices(b[12].buf, B, D, "dist_idx"))) {
            L.G = b[2].buf, L.ref = b[5].buf, L.ref_idx = b[6].buf, L.ref_scale = b[7].buf;
            L.pp = b[8].buf, L.pp_idx = b[9].buf, L.E = I[I_HAS_E] ? b[10].buf : NULL;
            L.dist = D ? b[11].buf : NULL, L.dist_idx = D ? b[12].buf : NULL;
            Py_BEGIN_ALLOW_THREADS
            lt_step_members(&L, b[3].buf, b[4].buf, b[13].buf, b[14].buf, b[15].buf,
                            with_plant, 0, L.B);
            Py_END_ALLOW_THREADS
            result = Py_NewRef(Py_None);
        }
    } else if (!PyErr_Occurred()) {
        PyErr_SetString(PyExc_ValueError, "linterp native step: N must be 1");
    }
    for (int i = 0; i < 16; i++)
        if (b[i].obj) PyBuffer_Release(&b[i]);
    return result;
}

enum { /* the int64 header of run_ext's extras: xints[] */
    X_HAS_E, X_RE, X_HAS_NOISE, X_RN, X_HAS_DELAY, X_HAS_START, X_NINTS
};

/* the persistent mismatch and the named windows of run_ext (see linterp_loop.h) */
static int attach_ext(lt_loop *L, const int64_t *X, const double *XF, Py_buffer *e)
{
    Py_ssize_t B = L->B, N = L->N, RE = X[X_RE], RN = X[X_RN];
    if (!(check(&e[0], X[X_HAS_E] ? RE * N * 3 : 0, 8, "E_rows") &&
          check(&e[1], X[X_HAS_E] ? B : 0, 8, "E_idx") &&
          check(&e[2], X[X_HAS_NOISE] ? RN * (N + 1) * 3 : 0, 8, "noise") &&
          check(&e[3], X[X_HAS_NOISE] ? B : 0, 8, "noise_idx") &&
          check(&e[4], X[X_HAS_DELAY] ? B : 0, 8, "delay") &&
          check(&e[5], X[X_HAS_START] ? B : 0, 8, "start_n")))
        return 0;
    if ((X[X_HAS_E] && !check_indices(e[1].buf, B, RE, "E_idx")) ||
        (X[X_HAS_NOISE] && !check_indices(e[3].buf, B, RN, "noise_idx")) ||
        (X[X_HAS_DELAY] && !check_indices(e[4].buf, B, LT_DMAX + 1, "delay")))
        return 0;
    L->E_rows = X[X_HAS_E] ? e[0].buf : NULL, L->E_idx = X[X_HAS_E] ? e[1].buf : NULL;
    L->noise = X[X_HAS_NOISE] ? e[2].buf : NULL;
    L->noise_idx = X[X_HAS_NOISE] ? e[3].buf : NULL;
    L->delay = X[X_HAS_DELAY] ? e[4].buf : NULL;
    L->start_n = X[X_HAS_START] ? e[5].buf : NULL;
    L->end_time = XF[0];
    return 1;
}

/* run_ext(<the 19 buffers of run>, xints, xflts, E_rows, E_idx, noise, noise_idx, delay,
 *         start_n): run() with the persistent mismatch and the named windows */
static PyObject *loop_run_ext(PyObject *self, PyObject *args)
{
    (void)self;
    Py_buffer b[NBUF + 8];
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "y*y*y*y*y*y*y*y*y*y*y*y*y*w*w*w*w*w*w*y*y*y*y*y*y*y*y*",
                          &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &b[6], &b[7], &b[8],
                          &b[9], &b[10], &b[11], &b[12], &b[13], &b[14], &b[15], &b[16],
                          &b[17], &b[18], &b[19], &b[20], &b[21], &b[22], &b[23], &b[24],
                          &b[25], &b[26]))
        return NULL;
    PyObject *result = NULL;
    lt_loop L;
    const int64_t *I = b[0].buf;
    if (check(&b[0], I_NINTS, 8, "ints") && check(&b[1], F_NFLTS, 8, "floats") &&
        check(&b[19], X_NINTS, 8, "xints") && check(&b[20], 1, 8, "xflts") &&
        fill(&L, I, b[1].buf) && check_all(&L, I, b) &&
        check_indices(b[6].buf, L.B, I[I_R], "ref_idx") &&
        check_indices(b[9].buf, L.B, I[I_P], "pp_idx") &&
        (!I[I_D] || check_indices(b[12].buf, L.B, I[I_D], "dist_idx"))) {
        attach(&L, I, b);
        if (attach_ext(&L, b[19].buf, b[20].buf, &b[21])) {
            int threads = (int)I[I_THREADS];
            Py_BEGIN_ALLOW_THREADS
            run_threads(&L, threads);
            Py_END_ALLOW_THREADS
            result = Py_NewRef(Py_None);
        }
    }
    for (int i = 0; i < NBUF + 8; i++)
        if (b[i].obj) PyBuffer_Release(&b[i]);
    return result;
}

static PyMethodDef methods[] = {
    {"run", loop_run, METH_VARARGS, "Run a packed batch of closed loops (linterp.native.loop)."},
    {"step", loop_step, METH_VARARGS, "One sample of a packed batch (linterp.native.loop)."},
    {"run_ext", loop_run_ext, METH_VARARGS,
     "run() with persistent mismatch and named windows (linterp.native.loop)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_loop", "linterp's compiled closed loop.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__loop(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m && (PyModule_AddIntConstant(m, "NMET", LT_NMET) < 0 ||
              PyModule_AddIntConstant(m, "PMAX", LI_PMAX) < 0 ||
              PyModule_AddIntConstant(m, "NMEM", LT_NMEM) < 0 ||
              PyModule_AddIntConstant(m, "DMAX", LT_DMAX) < 0)) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
