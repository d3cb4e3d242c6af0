/* linterp: the floating-point type of the compiled controllers and plants.
 *
 * Everything is written once, in lt_real; the default is double (what linterp tunes
 * with). An embedded build may define LINTERP_FLOAT to get float, with the float
 * versions of the <math.h> functions. No fast-math: the order of operations is part
 * of the definition (it follows the numpy reference operation by operation).
 */
#ifndef LINTERP_LT_REAL_H
#define LINTERP_LT_REAL_H

#include <math.h>

#ifdef LINTERP_FLOAT
typedef float lt_real;
#define LT_SIN sinf
#define LT_COS cosf
#define LT_ATAN2 atan2f
#define LT_HYPOT hypotf
#define LT_SQRT sqrtf
#define LT_FABS fabsf
#define LT_RINT rintf
#define LT_EPS 1.1920928955078125e-07f
#else
typedef double lt_real;
#define LT_SIN sin
#define LT_COS cos
#define LT_ATAN2 atan2
#define LT_HYPOT hypot
#define LT_SQRT sqrt
#define LT_FABS fabs
#define LT_RINT rint
#define LT_EPS 2.220446049250313e-16
#endif

#define LT_C(x) ((lt_real)(x))

/* for small hot helpers that must be inlined into a caller specialised on a constant */
#if defined(__GNUC__) || defined(__clang__)
#define LT_HOT_INLINE static inline __attribute__((always_inline))
#else
#define LT_HOT_INLINE static inline
#endif
#define LT_PI LT_C(3.141592653589793)
#define LT_TWO_PI LT_C(6.283185307179586)

/* sin and cos of one angle in one call where the compiler offers it (the C library's
 * sincos computes both as sin and cos do, bit for bit); plain C99 elsewhere */
LT_HOT_INLINE void lt_sincos(lt_real x, lt_real *s, lt_real *c)
{
#if (defined(__GNUC__) || defined(__clang__)) && !defined(LINTERP_FLOAT)
    __builtin_sincos(x, s, c);
#elif defined(__GNUC__) || defined(__clang__)
    __builtin_sincosf(x, s, c);
#else
    *s = LT_SIN(x);
    *c = LT_COS(x);
#endif
}

/* a - 2*pi*round(a / 2*pi), round half to even: linterp.core.controllers.wrap_angle */
static inline lt_real lt_wrap(lt_real a) { return a - LT_TWO_PI * LT_RINT(a / LT_TWO_PI); }

/* np.clip of one value: NaN stays NaN (both comparisons are false) */
static inline lt_real lt_clip(lt_real v, lt_real lo, lt_real hi)
{
    if (v < lo) return lo;
    if (v > hi) return hi;
    return v;
}

static inline int lt_finite(lt_real v) { return isfinite(v); }

#endif /* LINTERP_LT_REAL_H */
