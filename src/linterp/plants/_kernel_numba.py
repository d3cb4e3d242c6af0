"""Compiled closed-loop kernel (numba): whole simulations, the loop over time inside.

Imported only by :mod:`linterp.kernel`, and only when numba is installed. Every function
here is the scalar transcription of one numpy function of the reference path (named in
its comment), with the same floating-point operations in the same order, no fast-math
(no reassociation, no fused multiply-add) and the same libm sin, cos, hypot, sqrt. The
one function whose numpy implementation is not libm's is ``arctan2`` (numpy dispatches
it to a SIMD routine that differs from libm by one ulp on some inputs), so the kernel
calls numpy's own arctan2 loop through its C function pointer, on a block of rows at a
time (:func:`_atan2`); that makes the kernel bit-identical to the numpy path.

Layout: ``prange`` over blocks of ``block`` rows; inside a block the loop over time
runs outside and the loop over the block's rows inside, so that the arctan2 of every row
of a sample is one call. Rows never interact: the result of a row does not depend on the
block size, the other rows or the number of threads.
"""

from __future__ import annotations

import ctypes
import math

import numba
import numpy as np
from llvmlite import ir
from numba import prange, types
from numba.core import cgutils
from numba.extending import intrinsic

# integer codes shared with linterp.kernel
LI, VFO, KANAYAMA = 0, 1, 2
LAW_PAPER, LAW_ARC, LAW_LSQ = 0, 1, 2
AW_NONE, AW_CONDITIONAL, AW_CLAMP = 0, 1, 2
KINEMATIC, PIONEER, MOBILESIM = 0, 1, 2

_PI = np.pi
_TWO_PI = 2.0 * np.pi
_EPS = float(np.finfo(float).eps)
_TINY = 1e-12  # controllers._TINY

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)


@intrinsic
def _call_ufunc_loop(typingctx, fn, args, dims, steps):
    """Call a numpy ufunc inner loop ``void f(char **args, npy_intp *dims, npy_intp *steps,
    void *data)`` given as integer addresses (an argument, so the kernel stays cacheable)."""
    sig = types.void(types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, a):
        i8p = ir.IntType(8).as_pointer()
        i64p = ir.IntType(64).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p.as_pointer(), i64p, i64p, i8p])
        f = builder.inttoptr(a[0], fnty.as_pointer())
        argv = builder.inttoptr(a[1], i8p.as_pointer())
        builder.call(
            f,
            [
                argv,
                builder.inttoptr(a[2], i64p),
                builder.inttoptr(a[3], i64p),
                ir.Constant(i8p, None),
            ],
        )
        return context.get_dummy_value()

    return sig, codegen


# glibc's sincos gives the bits of its sin and cos (one shared argument reduction), as the
# tests check; elsewhere the kernel calls sin and cos.
try:
    _HAVE_SINCOS = hasattr(ctypes.CDLL(None), "sincos")
except OSError:
    _HAVE_SINCOS = False


@intrinsic
def _libm_sincos(typingctx, x):
    """(sin x, cos x) from one call of the C library's sincos."""
    sig = types.UniTuple(types.float64, 2)(types.float64)

    def codegen(context, builder, signature, args):
        dbl = ir.DoubleType()
        fnty = ir.FunctionType(ir.VoidType(), [dbl, dbl.as_pointer(), dbl.as_pointer()])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "sincos")
        ps = cgutils.alloca_once(builder, dbl)
        pc = cgutils.alloca_once(builder, dbl)
        builder.call(fn, [args[0], ps, pc])
        vals = [builder.load(ps), builder.load(pc)]
        return context.make_tuple(builder, signature.return_type, vals)

    return sig, codegen


@_jit
def _sincos(x):  # pragma: no cover - compiled
    if _HAVE_SINCOS:
        return _libm_sincos(x)
    return math.sin(x), math.cos(x)


@_jit
def _atan2(fp, Y, X, out, m, ptrs, dims, steps):  # pragma: no cover - compiled
    """out[:m] = arctan2(Y[:m], X[:m]) with numpy's loop (fp != 0) or libm's (fp == 0)."""
    if fp == 0:
        for i in range(m):
            out[i] = math.atan2(Y[i], X[i])
        return
    ptrs[0] = Y.ctypes.data
    ptrs[1] = X.ctypes.data
    ptrs[2] = out.ctypes.data
    dims[0] = m
    steps[0] = 8
    steps[1] = 8
    steps[2] = 8
    _call_ufunc_loop(fp, ptrs.ctypes.data, dims.ctypes.data, steps.ctypes.data)


@_jit
def _clip(v, lo, hi):  # pragma: no cover - compiled
    # np.clip: NaN stays NaN (both comparisons are false)
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@_jit
def _wrap(a):  # pragma: no cover - compiled
    # controllers.wrap_angle: a − 2π·round(a / 2π), np.round = rint (half to even)
    return a - _TWO_PI * np.rint(a / _TWO_PI)


@_jit
def _sinc_ctrl(h):  # pragma: no cover - compiled
    # controllers._sinc
    x = h / _PI
    if x == 0.0:
        x = 1.0e-20
    y = _PI * x
    return math.sin(y) / y


@_jit
def _sinc_plant(h):  # pragma: no cover - compiled
    # plants._sinc = np.sinc(h / π): y = π·x, eps where y == 0
    y = _PI * (h / _PI)
    if y == 0.0:
        y = _EPS
    return math.sin(y) / y


@_jit
def _vlaw(law, d, alpha, half, sigma, dtheta, Ts):  # pragma: no cover - compiled
    """controllers.linear_velocity (the three laws of docs/reproduction.md), one row."""
    if law == LAW_ARC:
        return sigma * d / (Ts * _sinc_ctrl(half))
    if law == LAW_LSQ:
        h = 0.5 * dtheta
        s = _sinc_ctrl(h)
        num = d * math.cos(alpha - h)
        if abs(s) > 1e-9:
            return num / (Ts * s)
        return 0.0
    # paper: eq. (10) literally, the denominator floored at 1e-9
    s = 2.0 * math.sin(half)
    eps = 1e-9
    if abs(s) < eps:
        if abs(dtheta) < eps:
            ratio = 1.0
        else:
            ratio = dtheta / (-eps if s < 0 else eps)
    else:
        ratio = dtheta / s
    return sigma * d * ratio / Ts


@_jit
def _command(law, x, th, dx, dy, atn, t2, Ts, held, thr):  # pragma: no cover - compiled
    """LinearInterpolation._command after the arctan2: (V, W, θ_ref,n+1) (eqs. 9, 10, 12);
    a held row (the reference stands still, ``hold``) keeps θ_ref,n = thr."""
    d = math.hypot(dx, dy)
    alpha = _wrap(atn - th)
    if not d > _TINY:
        alpha = 0.0
    if held:
        dtheta = (thr - th) + t2
        V = _vlaw(LAW_LSQ, d, alpha, 0.0, 1.0, dtheta, Ts)
        return V, dtheta / Ts, thr
    turn = _wrap(2.0 * alpha)
    half = 0.5 * turn
    sigma = 1.0 if abs(alpha - half) < 1.0 else -1.0
    dtheta = turn + t2
    W = dtheta / Ts
    V = _vlaw(law, d, alpha, half, sigma, dtheta, Ts)
    return V, W, th + turn


@_jit
def _arc_step(x, y, th, V, W, h):  # pragma: no cover - compiled
    # plants.arc_step (eq. 4)
    half = 0.5 * W * h
    s = V * h * _sinc_plant(half)
    mid = th + half
    sm, cm = _sincos(mid)
    return x + s * cm, y + s * sm, th + W * h


@_jit
def _ramp(v, target, up, down, h):  # pragma: no cover - compiled
    # plants.MobileSim._ramp
    dv = target - v
    rate = (up if (v * dv > 0) or (v == 0) else down) * h
    return v + _clip(dv, -rate, rate)


@_jit
def _mobilesim(s, i, V, W, Ts, pp):  # pragma: no cover - compiled
    """plants.MobileSim.step for row i of s (5, m), in place; pp = (v_max, w_max, accel,
    decel, rot_accel, rot_decel, substeps)."""
    V = _clip(V, -pp[0], pp[0])
    W = _clip(W, -pp[1], pp[1])
    m = int(pp[6])
    h = Ts / m
    x, y, th, v, w = s[0, i], s[1, i], s[2, i], s[3, i], s[4, i]
    for _ in range(m):
        v1 = _ramp(v, V, pp[2], pp[3], h)
        w1 = _ramp(w, W, pp[4], pp[5], h)
        x, y, th = _arc_step(x, y, th, 0.5 * (v + v1), 0.5 * (w + w1), h)
        v, w = v1, w1
    s[0, i], s[1, i], s[2, i], s[3, i], s[4, i] = x, y, th, v, w


@_jit
def _rhs_uw(u, w, du_drive, dw_drive, c3, c4, c5, c6, sat_acc, du_max, dw_max):  # pragma: no cover
    # Pioneer._rhs for (u̇, ω̇), in the order of _pioneer_numba.pioneer_rk4
    ku = c3 * w * w - c4 * u + du_drive
    kw = c5 * u * w - c6 * w + dw_drive
    if sat_acc:
        ku = _clip(ku, -du_max, du_max)
        kw = _clip(kw, -dw_max, dw_max)
    return ku, kw


@_jit
def _pioneer(s, i, V, W, Ts, pp):  # pragma: no cover - compiled
    """plants.Pioneer.step (RK4, the arithmetic of _pioneer_numba.pioneer_rk4) for row i, in
    place; pp = (θ1, θ2, θ3/θ1, θ4/θ1, −θ5/θ2, θ6/θ2, a, u_max, w_max, du_max, dw_max,
    saturate, saturate_accel, substeps, h, h/2, h/6) with h = Ts/substeps, computed once
    by the caller in the same IEEE arithmetic."""
    t1, t2, c3, c4, c5, c6 = pp[0], pp[1], pp[2], pp[3], pp[4], pp[5]
    a, u_max, w_max, du_max, dw_max = pp[6], pp[7], pp[8], pp[9], pp[10]
    sat, sat_acc, m = pp[11] != 0.0, pp[12] != 0.0, int(pp[13])
    h, hh, h6 = pp[14], pp[15], pp[16]
    if sat:
        V = _clip(V, -u_max, u_max)
        W = _clip(W, -w_max, w_max)
    dud, dwd = V / t1, W / t2
    x, y, psi, u, w = s[0, i], s[1, i], s[2, i], s[3, i], s[4, i]
    for _ in range(m):
        # the four stages, unrolled; (u, ω, ψ) stages only, no derivative needs (x, y)
        sn, c = _sincos(psi)
        kx1, ky1, kp1 = u * c - a * w * sn, u * sn + a * w * c, w
        ku1, kw1 = _rhs_uw(u, w, dud, dwd, c3, c4, c5, c6, sat_acc, du_max, dw_max)
        p2, u2, w2 = psi + hh * kp1, u + hh * ku1, w + hh * kw1
        sn, c = _sincos(p2)
        kx2, ky2, kp2 = u2 * c - a * w2 * sn, u2 * sn + a * w2 * c, w2
        ku2, kw2 = _rhs_uw(u2, w2, dud, dwd, c3, c4, c5, c6, sat_acc, du_max, dw_max)
        p3, u3, w3 = psi + hh * kp2, u + hh * ku2, w + hh * kw2
        sn, c = _sincos(p3)
        kx3, ky3, kp3 = u3 * c - a * w3 * sn, u3 * sn + a * w3 * c, w3
        ku3, kw3 = _rhs_uw(u3, w3, dud, dwd, c3, c4, c5, c6, sat_acc, du_max, dw_max)
        p4, u4, w4 = psi + h * kp3, u + h * ku3, w + h * kw3
        sn, c = _sincos(p4)
        kx4, ky4, kp4 = u4 * c - a * w4 * sn, u4 * sn + a * w4 * c, w4
        ku4, kw4 = _rhs_uw(u4, w4, dud, dwd, c3, c4, c5, c6, sat_acc, du_max, dw_max)
        # s + (h/6)·(((k1 + 2·k2) + 2·k3) + k4)
        x = x + h6 * (kx1 + 2.0 * kx2 + 2.0 * kx3 + kx4)
        y = y + h6 * (ky1 + 2.0 * ky2 + 2.0 * ky3 + ky4)
        psi = psi + h6 * (kp1 + 2.0 * kp2 + 2.0 * kp3 + kp4)
        u = u + h6 * (ku1 + 2.0 * ku2 + 2.0 * ku3 + ku4)
        w = w + h6 * (kw1 + 2.0 * kw2 + 2.0 * kw3 + kw4)
        if sat:
            u = _clip(u, -u_max, u_max)
            w = _clip(w, -w_max, w_max)
    s[0, i], s[1, i], s[2, i], s[3, i], s[4, i] = x, y, psi, u, w


@_jit
def _plant_step(s, i, V, W, n, Ts, plant, pp, E, dist, col):  # pragma: no cover - compiled
    """One Ts of the plant for row i of s, in place: ActuatorDisturbance (dist, Sec. 5.2),
    then the plant, then UncertainKinematic's additive E_n (eq. 18)."""
    if dist.shape[0] > 0:
        j = col if dist.shape[2] > 1 else 0
        V = V * (1.0 + dist[n, 0, j])
        W = W * (1.0 + dist[n, 1, j])
    if plant == PIONEER:
        _pioneer(s, i, V, W, Ts, pp)
    elif plant == MOBILESIM:
        _mobilesim(s, i, V, W, Ts, pp)
    else:
        s[0, i], s[1, i], s[2, i] = _arc_step(s[0, i], s[1, i], s[2, i], V, W, Ts)
    if E.shape[0] > 0:
        for c in range(3):
            s[c, i] = s[c, i] + E[n, c]


@_jit
def _sample(n, i, s, xr, yr, fpar, acc, opened, start, div, active, cnt):  # pragma: no cover
    """engine.simulate's divergence test at sample n and CostAccumulator.add_sample, row i.

    fpar = (Ts, start_time − 1e-12, reach_distance² or −1, divergence_distance², ...)."""
    ex = xr[n] - s[0, i]
    ey = yr[n] - s[1, i]
    e2 = ex * ex + ey * ey
    finite = True
    for c in range(s.shape[0]):
        finite = finite and np.isfinite(s[c, i])
    if not (finite and e2 <= fpar[3]):
        div[i] = n
        active[i] = False
        return
    Ts = fpar[0]
    ok = n * Ts >= fpar[1]
    if fpar[2] >= 0.0:
        ok = ok and e2 <= fpar[2]
    if ok and not opened[i]:
        start[i] = n
        opened[i] = True
    cnt[i] = opened[i]
    if opened[i]:
        acc[0, i] += 0.5 * e2
        acc[1, i] += np.sqrt(e2) * Ts
        acc[2, i] += e2 * Ts


@_jit
def _li_target(i, n, s, xr, yr, thref, U, Uold, G, p, aw, fpar, wk, still):  # pragma: no cover
    """LinearInterpolation.step up to the target z_d,n+1 (eqs. 11, 20–23), row i.

    wk[0:3, i] = target, wk[3:6, i] = the target without ΣK_j·U_j (conditional mode),
    wk[6:8, i] = (e_x, e_y), wk[15, i] = 1 where held (``still``: the reference stands
    still at n; then |e| < δ = fpar[9]: the integrators keep their values);
    G[i] = (k, K_1..K_p); fpar[4] = clamp."""
    Ts = fpar[0]
    k = G[i, 0]
    held = still and math.hypot(xr[n] - s[0, i], yr[n] - s[1, i]) < fpar[9]
    wk[15, i] = 1.0 if held else 0.0
    for c in range(3):
        if c == 0:
            e, nxt = xr[n] - s[0, i], xr[n + 1]
        elif c == 1:
            e, nxt = yr[n] - s[1, i], yr[n + 1]
        else:
            e, nxt = thref[i] - s[2, i], 0.0
        if c < 2:
            wk[6 + c, i] = e
        t = nxt - k * e
        wk[3 + c, i] = t
        if p == 0:
            wk[c, i] = t + 0.0
            continue
        if aw == AW_CONDITIONAL:
            for j in range(p):
                Uold[j, c, i] = U[j, c, i]
        if not held:
            U[0, c, i] = U[0, c, i] + Ts * e  # eq. (20)
            for j in range(1, p):
                U[j, c, i] = U[j, c, i] + Ts * U[j - 1, c, i]  # eq. (23), generalised
        corr = 0.0  # np.einsum accumulates from +0.0, which matters for the sign of a zero
        for j in range(p):
            corr = corr + G[i, 1 + j] * U[j, c, i]
        if aw == AW_CLAMP:
            corr = _clip(corr, -fpar[4], fpar[4])
        wk[c, i] = t + corr


@_jit
def _li_step(n, m, s, xr, yr, thref, U, Uold, G, p, law, aw, has_gate, sat_out, fpar, wk, at):
    # pragma: no cover - compiled
    """LinearInterpolation.step for the active rows of a block: wk rows are scratch
    (0–2 target, 3–5 base, 6–7 error, 8–9 Δx Δy, 10 arctan2, 11 sat flag, 12 V, 13 W,
    15 held flag)."""
    Ts, Vmax, Wmax, gate = fpar[0], fpar[5], fpar[6], fpar[7]
    act = wk[14]
    # LinearInterpolation._held: the reference stands still over sample n (δ = fpar[9])
    still = math.hypot(xr[n + 1] - xr[n], yr[n + 1] - yr[n]) < fpar[9]
    for i in range(m):
        if act[i] != 0.0:
            _li_target(i, n, s, xr, yr, thref, U, Uold, G, p, aw, fpar, wk, still)
        wk[8, i] = wk[0, i] - s[0, i]
        wk[9, i] = wk[1, i] - s[1, i]
    _atan2(at[0], wk[9], wk[8], wk[10], m, at[1:4], at[4:5], at[5:8])
    any_sat = False
    for i in range(m):
        wk[11, i] = 0.0
        if act[i] == 0.0:
            continue
        V, W, thn = _command(law, s[0, i], s[2, i], wk[8, i], wk[9, i], wk[10, i], wk[2, i], Ts,
                             wk[15, i] != 0.0, thref[i])  # fmt: skip
        if aw == AW_CONDITIONAL and p > 0:
            sat = abs(V) > Vmax or abs(W) > Wmax
            if has_gate:
                sat = sat or math.hypot(wk[6, i], wk[7, i]) > gate
            if sat:  # conditional integration: the command from the previous integrators
                wk[11, i] = 1.0
                any_sat = True
                for c in range(3):
                    corr = 0.0
                    for j in range(p):
                        corr = corr + G[i, 1 + j] * Uold[j, c, i]
                        U[j, c, i] = Uold[j, c, i]
                    wk[3 + c, i] = wk[3 + c, i] + corr
                wk[8, i] = wk[3, i] - s[0, i]
                wk[9, i] = wk[4, i] - s[1, i]
        wk[12, i], wk[13, i], thref[i] = V, W, thn
    if any_sat:
        _atan2(at[0], wk[9], wk[8], wk[10], m, at[1:4], at[4:5], at[5:8])
        for i in range(m):
            if wk[11, i] != 0.0:
                V, W, thn = _command(law, s[0, i], s[2, i], wk[8, i], wk[9, i], wk[10, i],
                                     wk[5, i], Ts, wk[15, i] != 0.0, thref[i])  # fmt: skip
                wk[12, i], wk[13, i], thref[i] = V, W, thn
    if sat_out:
        for i in range(m):
            wk[12, i] = _clip(wk[12, i], -Vmax, Vmax)
            wk[13, i] = _clip(wk[13, i], -Wmax, Wmax)


@_jit
def _vfo_step(n, m, s, ref, tha, G, fpar, wk, at):  # pragma: no cover - compiled
    """baselines.VFO.step for the active rows of a block (rows 8–9 h2, h3; 12–13 V, W)."""
    xt, yt, dxt, dyt, ddxt, ddyt = ref[0, n], ref[1, n], ref[2, n], ref[3, n], ref[4, n], ref[5, n]
    for i in range(m):
        kp = G[i, 0]
        wk[8, i] = kp * (xt - s[0, i]) + dxt
        wk[9, i] = kp * (yt - s[1, i]) + dyt
    _atan2(at[0], wk[9], wk[8], wk[10], m, at[1:4], at[4:5], at[5:8])
    for i in range(m):
        if wk[14, i] == 0.0:
            continue
        kp, ka, th = G[i, 0], G[i, 1], s[2, i]
        h2, h3 = wk[8, i], wk[9, i]
        hn2 = h2 * h2 + h3 * h3
        regular = hn2 > fpar[8]
        prev = tha[i]
        theta_a = prev + _wrap(wk[10, i] - prev) if regular else prev
        c, sn = math.cos(th), math.sin(th)
        V = h2 * c + h3 * sn
        dh2 = kp * (dxt - V * c) + ddxt
        dh3 = kp * (dyt - V * sn) + ddyt
        dtheta_a = (dh3 * h2 - h3 * dh2) / hn2 if regular else 0.0
        wk[12, i] = V
        wk[13, i] = ka * (theta_a - th) + dtheta_a
        tha[i] = theta_a


@_jit
def _kanayama_step(n, m, s, ref, kan, thr, G, wk):  # pragma: no cover - compiled
    """baselines.Kanayama.step for the active rows of a block; kan[:, n] = (speed defined,
    θ_r, ω_r, v_r) of the reference, computed by the numpy code."""
    for i in range(m):
        if wk[14, i] == 0.0:
            continue
        if kan[0, n] != 0.0:
            thr[i] = kan[1, n]
        wr, vr = kan[2, n], kan[3, n]
        ex, ey = ref[0, n] - s[0, i], ref[1, n] - s[1, i]
        th = s[2, i]
        c, sn = math.cos(th), math.sin(th)
        xe = c * ex + sn * ey
        ye = -sn * ex + c * ey
        te = thr[i] - th
        wk[12, i] = vr * math.cos(te) + G[i, 0] * xe
        wk[13, i] = wr + vr * (G[i, 1] * ye + G[i, 2] * math.sin(te))


@_jit
def _record(n, lo, m, s, states):  # pragma: no cover - compiled
    """Full-trace mode: the states of the block at sample n (held for frozen rows)."""
    for i in range(m):
        for c in range(s.shape[0]):
            states[n, c, lo + i] = s[c, i]


@_jit
def _control(n, m, s, ref, kan, cs, U, Uold, G, ipar, fpar, wk, at):  # pragma: no cover
    """The controller of ipar[0] for the active rows; V, W into wk[12], wk[13]."""
    ctrl = ipar[0]
    if ctrl == LI:
        _li_step(n, m, s, ref[0], ref[1], cs, U, Uold, G, ipar[3], ipar[1], ipar[2],
                 ipar[5] != 0, ipar[4] != 0, fpar, wk, at)  # fmt: skip
    elif ctrl == VFO:
        _vfo_step(n, m, s, ref, cs, G, fpar, wk, at)
    else:
        _kanayama_step(n, m, s, ref, kan, cs, G, wk)


@_jit
def _block(lo, hi, N, ref, kan, G, cs0, s0, ipar, fpar, pp, E, dist, met, div, wstart,
           record, states, Vs, Ws, at0):  # fmt: skip
    # pragma: no cover - compiled
    """engine.simulate for rows lo..hi−1: sample test and cost, control, freeze, plant."""
    m = hi - lo
    Ts = fpar[0]
    s = s0[:, lo:hi].copy()
    cs = cs0[lo:hi].copy()
    p = ipar[3]
    U = np.zeros((p, 3, m))
    Uold = np.zeros((p, 3, m))
    wk = np.zeros((16, m))
    at = at0.copy()  # per-block arctan2 call buffers (pointers, dims, steps)
    acc = np.zeros((4, m))
    opened = np.zeros(m, dtype=np.bool_)
    start = np.full(m, -1, dtype=np.int64)
    dv = np.full(m, -1, dtype=np.int64)
    active = np.ones(m, dtype=np.bool_)
    cnt = np.zeros(m, dtype=np.bool_)
    Gb = G[lo:hi]
    for n in range(N + 1):
        n_active = 0
        for i in range(m):
            if active[i]:
                _sample(n, i, s, ref[0], ref[1], fpar, acc, opened, start, dv, active, cnt)
            wk[14, i] = 1.0 if active[i] else 0.0
            n_active += active[i]
        if record:
            _record(n, lo, m, s, states)
        if n == N:
            break
        if n_active == 0 and not record:
            break  # every row is frozen: nothing changes any more
        _control(n, m, s, ref, kan, cs, U, Uold, Gb, ipar, fpar, wk, at)
        for i in range(m):
            V, W = wk[12, i], wk[13, i]
            if active[i] and not (np.isfinite(V) and np.isfinite(W)):
                dv[i] = n
                active[i] = False
            if not active[i]:
                V, W = 0.0, 0.0
            elif cnt[i]:
                acc[3, i] += (V * V + W * W) * Ts
            if record:
                Vs[n, lo + i] = V
                Ws[n, lo + i] = W
            if active[i]:
                _plant_step(s, i, V, W, n, Ts, ipar[6], pp, E, dist, lo + i)
    for i in range(m):
        bad = dv[i] >= 0 or start[i] < 0  # CostAccumulator.finish
        for q in range(4):
            met[q, lo + i] = np.inf if bad else acc[q, i]
        div[lo + i] = dv[i]
        wstart[lo + i] = start[i]


@numba.njit(cache=True, error_model="numpy", nogil=True, parallel=True)
def closed_loop(N, ref, kan, G, cs0, s0, ipar, fpar, pp, E, dist, met, div, wstart,
                record, states, Vs, Ws, at0, block):  # fmt: skip
    # pragma: no cover - compiled
    """Whole closed-loop runs of a batch: prange over blocks of ``block`` rows."""
    B = G.shape[0]
    nblk = (B + block - 1) // block
    for b in prange(nblk):
        lo = b * block
        hi = min(lo + block, B)
        _block(lo, hi, N, ref, kan, G, cs0, s0, ipar, fpar, pp, E, dist, met, div, wstart,
               record, states, Vs, Ws, at0)  # fmt: skip
