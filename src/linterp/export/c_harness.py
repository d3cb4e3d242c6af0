"""The files that come with an exported C controller: test_golden.c (replays golden.csv
through the C step), bench.c (ns per step call) and the Makefile.

Both programs are the same text for the double and the float build: the precision is the
``LINTERP_FLOAT`` flag of the Makefile, and test_golden.c picks its bound and its judged
comparisons with ``#ifdef LINTERP_FLOAT``. What differs per family is the glue below:
the state type, its initialisation at n = 0, the step call and the copy of a recorded
state (``ctrl_*``).
"""

from __future__ import annotations

from linterp.export import trackers

__all__ = ["test_golden_c", "bench_c", "makefile", "GLUE"]

# per family: the controller's state, its init at n = 0, one step, and the state recorded
# in golden.csv; R(NAME) is an input of the current row, as the controller receives it
GLUE = {
    "li": """\
typedef li_state ctrl_state;

static void ctrl_init(ctrl_state *s, const double *v)
{
    li_init(s, linterp_theta_ref0(R(THETA), R(DX_REF), R(DY_REF)));
}

static void ctrl_step(ctrl_state *s, const double *v, lt_real *V, lt_real *W)
{
    li_step(&LINTERP_PARAMS, s, R(X), R(Y), R(THETA), R(X_REF), R(Y_REF), R(X_REF_NEXT),
            R(Y_REF_NEXT), V, W);
}

/* the memory that step n starts from: theta_ref, then U_j of (e_x, e_y, e_theta) */
static void ctrl_set(ctrl_state *s, const double *v)
{
    li_init(s, R(ST0));
{set_u}}

/* the memory a step stored, in the order of the state columns */
static void ctrl_get(const ctrl_state *s, double *out)
{
    out[0] = (double)s->theta_ref;
{get_u}}
""",
    "vfo": """\
typedef lt_real ctrl_state; /* theta_a */

static void ctrl_init(ctrl_state *s, const double *v)
{
    *s = R(THETA); /* theta_a,0 = the robot's heading */
}

static void ctrl_step(ctrl_state *s, const double *v, lt_real *V, lt_real *W)
{
    const lt_ref_sample r = {R(X_REF), R(Y_REF), R(DX_REF), R(DY_REF), R(DDX_REF), R(DDY_REF)};
    vfo_step(&LINTERP_PARAMS, s, R(X), R(Y), R(THETA), &r, V, W);
}

static void ctrl_set(ctrl_state *s, const double *v)
{
    *s = R(ST0);
}

static void ctrl_get(const ctrl_state *s, double *out)
{
    out[0] = (double)*s;
}
""",
    "kanayama": """\
typedef lt_real ctrl_state; /* theta_r */

static void ctrl_init(ctrl_state *s, const double *v)
{
    *s = kanayama_theta_r0(R(THETA), R(DX_REF), R(DY_REF));
}

static void ctrl_step(ctrl_state *s, const double *v, lt_real *V, lt_real *W)
{
    const lt_ref_sample r = {R(X_REF), R(Y_REF), R(DX_REF), R(DY_REF), R(DDX_REF), R(DDY_REF)};
    kanayama_step(&LINTERP_PARAMS, s, R(X), R(Y), R(THETA), &r, V, W);
}

static void ctrl_set(ctrl_state *s, const double *v)
{
    *s = R(ST0);
}

static void ctrl_get(const ctrl_state *s, double *out)
{
    out[0] = (double)*s;
}
""",
}
GLUE.update(trackers.GLUE)
SET_U = """\
    for (int j = 0; j < {p}; ++j)
        for (int c = 0; c < 3; ++c)
            s->U[j][c] = R(ST0 + 1 + 3 * j + c);
"""
GET_U = """\
    for (int j = 0; j < {p}; ++j)
        for (int c = 0; c < 3; ++c)
            out[1 + 3 * j + c] = (double)s->U[j][c];
"""

READER = """\
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "linterp_params.h"

#ifdef LINTERP_FLOAT
#define REAL_NAME "float"
#else
#define REAL_NAME "double"
#endif

/* the columns of golden.csv this program reads, in this order; ST0.. are the memory
   (state) that step n starts from */
enum { N, X, Y, THETA, X_REF, Y_REF, X_REF_NEXT, Y_REF_NEXT, DX_REF, DY_REF, DDX_REF,
       DDY_REF, V_PY, W_PY, V_F32, W_F32, {st_enum}NCOL };
static const char *const NAMES[NCOL] = {
    "n", "x", "y", "theta", "x_ref", "y_ref", "x_ref_next", "y_ref_next", "dx_ref",
    "dy_ref", "ddx_ref", "ddy_ref", "V", "W", "V_f32", "W_f32",
    {st_names}};

/* an input as the controller receives it: the double of the file, cast to lt_real */
#define R(c) ((lt_real)v[c])

{glue}
/* Split a CSV line in place; returns the number of fields (at most max). */
static int split(char *line, char **fields, int max)
{
    int n = 0;
    char *p = line;
    while (n < max) {
        fields[n++] = p;
        p = strchr(p, ',');
        if (p == NULL) {
            break;
        }
        *p++ = '\\0';
    }
    return n;
}

/* Column positions of NAMES in the header line; 0 on success. */
static int find_columns(char *header, int *pos)
{
    char *f[64];
    int n = split(header, f, 64), i, j;
    for (i = 0; i < NCOL; ++i) {
        pos[i] = -1;
        for (j = 0; j < n; ++j) {
            f[j][strcspn(f[j], "\\r\\n")] = '\\0';
            if (strcmp(f[j], NAMES[i]) == 0) {
                pos[i] = j;
            }
        }
        if (pos[i] < 0) {
            fprintf(stderr, "golden.csv has no column %s\\n", NAMES[i]);
            return 1;
        }
    }
    return 0;
}

/* The NCOL values of one data line, each field a whole number; 0 on success. */
static int read_row(char *line, const int *pos, double *v)
{
    char *f[64], *end;
    int n = split(line, f, 64), i;
    for (i = 0; i < NCOL; ++i) {
        if (pos[i] >= n) {
            return 1;
        }
        v[i] = strtod(f[pos[i]], &end);
        if (end == f[pos[i]] || end[strspn(end, " \\r\\n")] != '\\0') {
            return 1; /* empty, or not a number up to the field's end */
        }
    }
    return 0;
}
"""

TEST_MAIN = """
/* bound of max|dV| / max|V| and of max|dW| / max|W|; the float free run (no recorded
   memory to start from: its integrators drift open loop) is held to the loose FREE_TOL,
   and each stored state column to STATE_TOL of its largest value (in float, the inputs'
   rounding, about 6e-8 of |x|, enters U_1 through e = x_ref - x) */
#ifdef LINTERP_FLOAT
#define TOL {tol_float}
#define FREE_TOL {tol_free}
#define STATE_TOL {tol_state}
#else
#define TOL {tol_double}
#define FREE_TOL {tol_double}
#define STATE_TOL {tol_double}
#endif
#define ROWS {rows} /* the rows this export wrote, n = 0 .. ROWS - 1 (-1: any) */
#define NST (NCOL - ST0)

/* largest |C - Python| and largest |Python| of V and W over the trace */
typedef struct {
    double dV, dW, aV, aW;
} deviation;

/* largest |stored - recorded| and largest |recorded| of each state column */
typedef struct {
    double d[NST], a[NST];
} state_deviation;

static void update(deviation *d, double V, double W, double V_py, double W_py)
{
    d->dV = fmax(d->dV, fabs(V - V_py));
    d->dW = fmax(d->dW, fabs(W - W_py));
    d->aV = fmax(d->aV, fabs(V_py));
    d->aW = fmax(d->aW, fabs(W_py));
}

/* the memory step n - 1 stored against the one recorded for step n, as lt_real holds it */
static void update_state(state_deviation *d, const double *stored, const double *v)
{
    for (int i = 0; i < NST; ++i) {
        const double want = (double)(lt_real)v[ST0 + i];
        d->d[i] = fmax(d->d[i], fabs(stored[i] - want));
        d->a[i] = fmax(d->a[i], fabs(want));
    }
}

static double rel(double dmax, double amax)
{
    return amax > 0.0 ? dmax / amax : dmax;
}

/* print one comparison; returns 1 when it is within tol */
static int report(const char *what, const deviation *d, int judged, double tol)
{
    const int ok = rel(d->dV, d->aV) <= tol && rel(d->dW, d->aW) <= tol;
    printf("  %-44s max|dV| %.3e m/s (%.2e of max|V|), max|dW| %.3e rad/s (%.2e of max|W|)%s\\n",
           what, d->dV, rel(d->dV, d->aV), d->dW, rel(d->dW, d->aW),
           judged ? (ok ? "  ok" : "  FAIL") : "  (reported)");
    return ok || !judged;
}

/* print the worst state column; returns 1 when every column is within tol */
static int report_state(const char *what, const state_deviation *d, int judged, double tol)
{
    int worst = 0, ok = 1;
    for (int i = 0; i < NST; ++i) {
        ok &= rel(d->d[i], d->a[i]) <= tol;
        if (rel(d->d[i], d->a[i]) > rel(d->d[worst], d->a[worst])) {
            worst = i;
        }
    }
    printf("  %-44s worst %s: max|d| %.3e (%.2e of its max)%s\\n", what, NAMES[ST0 + worst],
           d->d[worst], rel(d->d[worst], d->a[worst]),
           judged ? (ok ? "  ok" : "  FAIL") : "  (reported)");
    return ok || !judged;
}

/* Replays golden.csv: "free" carries the C state from step to step (as on the robot);
   "one step" starts every step from the recorded Python state, and the memory each step
   stores is judged against the memory recorded for the next. The double build is
   judged on the Python trace itself, the float build on the single steps from
   float-rounded inputs and memory (V_f32, W_f32) and its free run on FREE_TOL. The file
   must have exactly ROWS rows, numbered n = 0, 1, ... */
int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "golden.csv";
    FILE *f = fopen(path, "r");
    char line[4096];
    int pos[NCOL], ok = 1;
    double v[NCOL], kept_one[NST] = {0}, kept_free[NST] = {0};
    deviation free_py = {0, 0, 0, 0}, one_py = {0, 0, 0, 0}, one_f32 = {0, 0, 0, 0};
    state_deviation st_one, st_free;
    long rows = 0;
    ctrl_state s, one;
    memset(&st_one, 0, sizeof st_one);
    memset(&st_free, 0, sizeof st_free);
    if (f == NULL || fgets(line, sizeof line, f) == NULL || find_columns(line, pos) != 0) {
        fprintf(stderr, "cannot read %s\\n", path);
        return 2;
    }
    while (fgets(line, sizeof line, f) != NULL) {
        lt_real V, W;
        if (read_row(line, pos, v) != 0 || v[N] != (double)rows) {
            fprintf(stderr, "%s: bad row %ld (a field that is not a number, or n != %ld)\\n",
                    path, rows + 1, rows);
            return 2;
        }
        if (rows == 0) {
            ctrl_init(&s, v);
        } else {
            update_state(&st_one, kept_one, v);
            update_state(&st_free, kept_free, v);
        }
        ctrl_step(&s, v, &V, &W);
        update(&free_py, (double)V, (double)W, v[V_PY], v[W_PY]);
        ctrl_get(&s, kept_free);
        ctrl_set(&one, v);
        ctrl_step(&one, v, &V, &W);
        ctrl_get(&one, kept_one);
        update(&one_py, (double)V, (double)W, v[V_PY], v[W_PY]);
        update(&one_f32, (double)V, (double)W, v[V_F32], v[W_F32]);
        ++rows;
    }
    fclose(f);
    if (ROWS >= 0 && rows != ROWS) {
        fprintf(stderr, "%s has %ld rows; this export wrote %d\\n", path, rows, ROWS);
        return 2;
    }
    printf("{kind} (%s): %ld steps, tolerance %.0e\\n", REAL_NAME, rows, TOL);
#ifdef LINTERP_FLOAT
    ok &= report("one step vs Python on float inputs (V_f32)", &one_f32, 1, TOL);
    ok &= report("one step vs the double trace V, W", &one_py, 0, TOL);
    ok &= report("free run vs the double trace V, W", &free_py, 1, FREE_TOL);
#else
    ok &= report("free run vs Python V, W", &free_py, 1, TOL);
    ok &= report("one step from the Python state vs V, W", &one_py, 1, TOL);
    ok &= report_state("free run: stored state vs the recorded next", &st_free, 0, TOL);
#endif
    ok &= report_state("one step: stored state vs the recorded next", &st_one, 1, STATE_TOL);
    if (rows == 0 || !ok) {
        printf("FAIL\\n");
        return 1;
    }
    printf("PASS\\n");
    return 0;
}
"""

BENCH_MAIN = """
#include <time.h>

#define MAX_ROWS 100000
#define REPEATS 9

static double rows_v[MAX_ROWS][NCOL];

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* ns per step call: the golden inputs replayed many times; median of REPEATS timings */
int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "golden.csv";
    FILE *f = fopen(path, "r");
    char line[4096];
    int pos[NCOL];
    long rows = 0, i, pass, passes;
    double ns[REPEATS];
    volatile double sink = 0.0;
    int r;
    (void)ctrl_set; /* the glue is test_golden.c's; a benchmark starts from ctrl_init only */
    (void)ctrl_get;
    if (f == NULL || fgets(line, sizeof line, f) == NULL || find_columns(line, pos) != 0) {
        fprintf(stderr, "cannot read %s\\n", path);
        return 2;
    }
    while (rows < MAX_ROWS && fgets(line, sizeof line, f) != NULL) {
        if (read_row(line, pos, rows_v[rows]) != 0) {
            return 2;
        }
        ++rows;
    }
    fclose(f);
    passes = rows > 0 ? 2000000 / rows + 1 : 0;
    for (r = 0; r < REPEATS; ++r) {
        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (pass = 0; pass < passes; ++pass) {
            ctrl_state s;
            ctrl_init(&s, rows_v[0]);
            for (i = 0; i < rows; ++i) {
                lt_real V, W;
                ctrl_step(&s, rows_v[i], &V, &W);
                sink += (double)V + (double)W;
            }
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        ns[r] = ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) /
                ((double)passes * (double)rows);
    }
    qsort(ns, REPEATS, sizeof ns[0], cmp);
    printf("{kind} (%s): %.1f ns per step (median of %d runs of %ld calls; min %.1f, "
           "max %.1f)\\n", REAL_NAME, ns[REPEATS / 2], REPEATS, passes * rows, ns[0],
           ns[REPEATS - 1]);
    return sink == 12345.678 ? 3 : 0;
}
"""

MAKEFILE = """\
# Build and check the exported controller (GNU make; any C99 compiler).
#   make check   compile and replay golden.csv through the C step (fails beyond tolerance)
#   make bench   nanoseconds per step call on this machine
#   make size    text/data/bss of the controller object
# {controller} are linterp's own controller sources, unchanged; linterp_params.h holds the
# tuned row. LINTERP_FLAGS is the build: this export's is {precision}
# (-DLINTERP_FLOAT selects float), and every file must be compiled with the same flags.
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Werror -pedantic
LINTERP_FLAGS ?= {flags}
LDLIBS ?= -lm

OBJ = {obj}
HEADERS = {headers} linterp_params.h

.PHONY: all check bench size clean

all: test_golden

$(OBJ): {source} {headers}
\t$(CC) $(CFLAGS) $(LINTERP_FLAGS) -c -o $@ {source}

test_golden: test_golden.c $(OBJ) $(HEADERS)
\t$(CC) $(CFLAGS) $(LINTERP_FLAGS) -o $@ test_golden.c $(OBJ) $(LDLIBS)

bench: bench.c $(OBJ) $(HEADERS)
\t$(CC) $(CFLAGS) $(LINTERP_FLAGS) -D_POSIX_C_SOURCE=199309L -o $@ bench.c $(OBJ) $(LDLIBS)

check: test_golden
\t./test_golden golden.csv

size: $(OBJ)
\tsize $(OBJ)

clean:
\trm -f $(OBJ) test_golden bench
"""


def _reader(kind: str, p: int) -> str:
    from linterp.export.golden import state_columns

    names = state_columns(kind, p)
    glue = GLUE[kind].replace("{set_u}", SET_U.replace("{p}", str(p)) if p else "")
    glue = glue.replace("{get_u}", GET_U.replace("{p}", str(p)) if p else "")
    return (
        READER.replace("{st_enum}", "".join(f"ST{i}, " for i in range(len(names))))
        .replace("{st_names}", ", ".join(f'"{n}"' for n in names))
        .replace("{glue}", glue)
    )


def test_golden_c(kind: str, p: int, tolerance: dict, rows: int | None = None) -> str:
    """test_golden.c of an export: the bound of the build's precision is chosen at compile
    time (TOLERANCE of linterp.export.c: double, float and the float free run's
    ``free``); ``rows`` is the length of the golden.csv it must read."""
    main = TEST_MAIN.replace("{kind}", kind).replace("{rows}", str(-1 if rows is None else rows))
    main = main.replace("{tol_double}", f"{tolerance['double']:.1e}")
    main = main.replace("{tol_float}", f"{tolerance['float']:.1e}")
    main = main.replace("{tol_free}", f"{tolerance['free']:.1e}")
    main = main.replace("{tol_state}", f"{tolerance['state']:.1e}")
    return _reader(kind, p) + main


def bench_c(kind: str, p: int) -> str:
    return _reader(kind, p) + BENCH_MAIN.replace("{kind}", kind)


def makefile(copied: tuple, flags: tuple, precision: str) -> str:
    """The Makefile: the copied controller's object and the two programs, built with
    ``flags`` (:func:`linterp.export.c.build_flags`)."""
    source = copied[-1]
    headers = " ".join(copied[:-1])
    return MAKEFILE.format(
        controller=", ".join(copied), precision=precision, flags=" ".join(flags),
        obj=source[:-2] + ".o", source=source, headers=headers,
    )  # fmt: skip
