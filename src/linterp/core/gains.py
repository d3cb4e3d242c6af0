"""Controller gains from the roots of the closed-loop error polynomial (eqs. 22, 24, 26, 27).

With p integrators the position error obeys P(z)·e = −(z − 1)^p·E (docs/reproduction.md), where

    P(z) = (z − k)(z − 1)^p + Σ_{j=1..p} K_j·Ts^j·z^j·(z − 1)^(p−j).

Matching P(z) = Π_i (z − r_i) gives k = Π r_i and a triangular linear system for
c_j = K_j·Ts^j. For p = 1 and p = 2 this is exactly eqs. (26) and (27).
"""

from __future__ import annotations

import numpy as np

from ..errors import LinterpError

__all__ = [
    "gains_from_roots",
    "gains_from_pair",
    "characteristic_polynomial",
    "roots_from_uniform",
]


def _poly_from_roots(roots: np.ndarray) -> np.ndarray:
    """Coefficients (highest power first) of Π(z − r_i), row by row: (batch, m) -> (batch, m+1)."""
    batch, m = roots.shape
    coef = np.zeros((batch, m + 1))
    coef[:, 0] = 1.0
    for i in range(m):
        # multiply by (z - r_i): shift and subtract
        coef[:, 1 : i + 2] = coef[:, 1 : i + 2] - roots[:, i : i + 1] * coef[:, 0 : i + 1]
    return coef


def _basis_matrix(p: int) -> np.ndarray:
    """Columns: coefficients (highest first) of z^(j-1)(z-1)^(p-j), j = 1..p; degree p-1."""
    m = np.zeros((p, p))
    for j in range(1, p + 1):
        low_first = np.concatenate(
            [np.zeros(j - 1), np.polynomial.polynomial.polypow([-1.0, 1.0], p - j)]
        )
        m[:, j - 1] = low_first[::-1]
    return m


def _validate_roots(roots) -> np.ndarray:
    arr = np.asarray(roots)
    if np.iscomplexobj(arr):
        bad = arr[np.abs(arr.imag) > 0]
        if bad.size:
            raise LinterpError(
                f"roots must be real numbers in the open interval (0, 1); got {bad.flat[0].item()!r}"
            )
        arr = arr.real
    try:
        arr = arr.astype(float)
    except (TypeError, ValueError) as exc:
        raise LinterpError(f"roots must be real numbers in (0, 1); got {roots!r}") from exc
    if arr.ndim not in (1, 2) or arr.shape[-1] < 1:
        raise LinterpError(
            f"roots must have shape (p+1,) or (batch, p+1) with p >= 0; got shape {arr.shape}"
        )
    bad = ~(np.isfinite(arr) & (arr > 0.0) & (arr < 1.0))
    if bad.any():
        raise LinterpError(
            "roots must be real numbers in the open interval (0, 1) (stable and "
            f"non-oscillating error dynamics); got {arr[bad].flat[0].item()!r}"
        )
    return arr


def check_Ts(Ts) -> None:
    """The sampling period every controller and gain formula needs: finite and > 0 s."""
    if not (np.isfinite(Ts) and Ts > 0):
        raise LinterpError(f"Ts must be a finite number > 0 seconds; got {Ts!r}")


def gains_from_roots(roots, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Map closed-loop roots to the gains (k, K_1..K_p), eqs. (26)–(27) generalised.

    Parameters
    ----------
    roots : array_like, shape (p+1,) or (batch, p+1)
        Real roots strictly inside (0, 1).
    Ts : float
        Sampling period in seconds, > 0.

    Returns
    -------
    k : ndarray, shape (batch,) (or scalar array for 1-D input)
        Proportional gain, k = Π r_i.
    K : ndarray, shape (batch, p) (or (p,) for 1-D input)
        Integral gains K_1..K_p, in units of s^-j.
    """
    check_Ts(Ts)
    arr = _validate_roots(roots)
    single = arr.ndim == 1
    r = np.atleast_2d(arr)
    k, K = _gains_from_polynomial(_poly_from_roots(r), np.prod(r, axis=1), Ts)
    if single:
        return k[0], K[0]
    return k, K


def _gains_from_polynomial(target: np.ndarray, k: np.ndarray, Ts: float):
    """(k, K) whose P(z) is ``target`` (batch, p+2), highest power first, with k = Π r_i."""
    batch, p = target.shape[0], target.shape[1] - 2
    if p == 0:
        return k, np.zeros((batch, 0))
    # (z - k)(z - 1)^p, highest first
    base = np.polynomial.polynomial.polypow([-1.0, 1.0], p)[::-1]  # (z-1)^p high first
    zk = np.zeros((batch, p + 2))
    zk[:, :-1] += base
    zk[:, 1:] -= k[:, None] * base
    q = target - zk  # leading coefficient and constant term are zero
    rhs = q[:, 1:-1]  # coefficients of z^p .. z^1 -> divided by z: degree p-1 .. 0
    c = np.linalg.solve(_basis_matrix(p), rhs.T).T  # c_j = K_j Ts^j
    return k, c / Ts ** np.arange(1, p + 1)


def gains_from_pair(roots, rho, phi, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Gains whose error polynomial has real roots ``roots`` and the complex-conjugate
    pair ρ·e^{±iφ}: P(z) = Π(z − r_i)·(z² − 2ρ cos φ·z + ρ²).

    The gain maps of eqs. (26)–(27) are symmetric polynomials of the roots, so a
    conjugate pair gives real gains; for p = 1 they read k = ρ², K_1 = (1 − 2ρ cos φ +
    ρ²)/Ts. The pair lies inside the unit circle for 0 < ρ < 1 (eq. 22's stability
    condition); φ ∈ (0, π) is its angle (φ → 0 is the double real root ρ).

    Parameters
    ----------
    roots : (batch, p−1) real roots in (0, 1) (width 0 for p = 1).
    rho, phi : (batch,) modulus in (0, 1) and angle in (0, π) of the pair.
    Ts : sampling period, s.

    Returns (k (batch,), K (batch, p)) as :func:`gains_from_roots`.
    """
    check_Ts(Ts)
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    phi = np.atleast_1d(np.asarray(phi, dtype=float))
    r = np.asarray(roots, dtype=float).reshape(rho.size, -1)
    if r.size:
        _validate_roots(r)
    if not (np.isfinite(rho).all() and ((rho > 0) & (rho < 1)).all()):
        raise LinterpError(f"rho must be in the open interval (0, 1); got {rho!r}", param="rho")
    if not (np.isfinite(phi).all() and ((phi > 0) & (phi < np.pi)).all()):
        raise LinterpError(f"phi must be in the open interval (0, pi); got {phi!r}", param="phi")
    real = _poly_from_roots(r)  # (batch, p)
    pair = np.stack([np.ones_like(rho), -2.0 * rho * np.cos(phi), rho * rho], axis=1)
    target = np.stack([np.convolve(a, b) for a, b in zip(real, pair, strict=True)])
    return _gains_from_polynomial(target, np.prod(r, axis=1) * rho * rho, Ts)


def characteristic_polynomial(k, K, Ts: float) -> np.ndarray:
    """Coefficients (highest power first) of P(z) of docs/reproduction.md for gains (k, K).

    Shapes as returned by :func:`gains_from_roots`; returns (batch, p+2) or (p+2,).
    """
    k = np.asarray(k, dtype=float)
    K = np.asarray(K, dtype=float)
    single = k.ndim == 0
    k = np.atleast_1d(k)
    K = np.atleast_2d(K) if K.ndim else K.reshape(1, 0)
    if K.shape[0] != k.shape[0]:
        K = K.reshape(k.shape[0], -1)
    batch, p = K.shape
    P = np.zeros((batch, p + 2))
    base = np.polynomial.polynomial.polypow([-1.0, 1.0], p)[::-1]
    P[:, :-1] += base
    P[:, 1:] -= k[:, None] * base
    for j in range(1, p + 1):
        term = np.polynomial.polynomial.polypow([-1.0, 1.0], p - j)
        term = np.concatenate([np.zeros(j), term])[::-1]  # z^j (z-1)^(p-j), high first
        P[:, p + 2 - term.size :] += (K[:, j - 1] * Ts**j)[:, None] * term
    return P[0] if single else P


def roots_from_uniform(rng: np.random.Generator, n: int, p: int, low: float, high: float):
    """Draw n root vectors r_i ~ U(low, high), shape (n, p+1) (paper Sec. 4.1)."""
    if not (0.0 < low < high < 1.0):
        raise LinterpError(f"root interval must satisfy 0 < a < b < 1; got a={low!r}, b={high!r}")
    return rng.uniform(low, high, size=(n, p + 1))
