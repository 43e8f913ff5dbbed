"""Compiled rotation coefficients and 3-vector and 3 x 3 algebra on tuples.

Scalar versions, for the compiled kernels, of the maps of
:mod:`skfem_reissner.math.rotations`: they use the same Taylor coefficients and
switch points (taken from that module), so the two agree to round-off on both
sides of every switch. Vectors are 3-tuples and matrices 9-tuples (row-major),
kept in registers."""

from __future__ import annotations

import numpy as np

from .._jit import _JIT, njit
from .rotations import _SERIES

# ---------------------------------------------------------------------------
# coefficient tables (shared with rotations.py)
# ---------------------------------------------------------------------------

# The tables are passed to the compiled functions as arguments (not read as
# globals, which numba would freeze into its on-disk cache), so a change of
# the series in rotations.py always takes effect.
_NAMES = ("sinc", "half_sinc", "alpha", "beta", "a1", "b1", "a2", "b2", "gamma")


def _tables():
    """Taylor coefficients (rows zero-padded at the top degree) and switches."""
    ncoef = max(len(_SERIES[n][0]) for n in _NAMES)
    coef = np.zeros((len(_NAMES), ncoef))
    xs = np.zeros(len(_NAMES) + 1)
    for i, name in enumerate(_NAMES):
        c, x = _SERIES[name]
        coef[i, : len(c)] = c
        xs[i] = x
    xs[-1] = xs[:-1].min()
    return coef, xs
_ZERO33 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


# ---------------------------------------------------------------------------
# 3-vectors and 3x3 matrices as tuples (row-major), kept in registers
# ---------------------------------------------------------------------------


@njit(**_JIT)
def _coefficients(x, C, XS):
    """The nine even coefficient functions of ``x = theta**2``.

    The Taylor series (Horner, zero-padded to a common length, which leaves
    the result unchanged) below each function's switch point, the closed
    form of rotations.py above it. Returns ``(sinc, half_sinc, alpha, beta,
    a1, b1, a2, b2, gamma)``. ``C`` (9, m) and ``XS`` (10,: the nine switch
    points and their minimum) come from :func:`_tables`.
    """
    r0 = r1 = r2 = r3 = r4 = r5 = r6 = r7 = r8 = 0.0
    for k in range(C.shape[1] - 1, -1, -1):
        r0 = r0 * x + C[0, k]
        r1 = r1 * x + C[1, k]
        r2 = r2 * x + C[2, k]
        r3 = r3 * x + C[3, k]
        r4 = r4 * x + C[4, k]
        r5 = r5 * x + C[5, k]
        r6 = r6 * x + C[6, k]
        r7 = r7 * x + C[7, k]
        r8 = r8 * x + C[8, k]
    if x >= XS[9]:
        t = np.sqrt(x)
        h = np.sin(0.5 * t)
        hc = np.cos(0.5 * t)
        s = 2.0 * h * hc
        c = (hc - h) * (hc + h)
        if x >= XS[0]:
            r0 = s / t
        if x >= XS[1]:
            r1 = h / t
        if x >= XS[2]:
            r2 = 2.0 * h * h / x
        if x >= XS[3]:
            r3 = (t - s) / (x * t)
        if x >= XS[4]:
            r4 = (t * s - 4.0 * h * h) / (x * x)
        if x >= XS[5]:
            r5 = (3.0 * s - t * c - 2.0 * t) / (x * x * t)
        if x >= XS[6]:
            r6 = (x * c - 5.0 * t * s + 16.0 * h * h) / (x * x * x)
        if x >= XS[7]:
            r7 = (x * s - 14.0 * t * h * h + 15.0 * (t - s)) / (x * x * x * t)
        if x >= XS[8]:
            r8 = (1.0 - 0.5 * t * hc / h) / x
    return r0, r1, r2, r3, r4, r5, r6, r7, r8


@njit(**_JIT)
def _qmul(p, q):
    """Quaternion product ``p o q``."""
    p0, p1, p2, p3 = p
    q0, q1, q2, q3 = q
    return (
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    )


@njit(**_JIT)
def _closure_mismatch(qa, qb, phi, x, hs):
    """``q_b o (q_a o exp(phi / 2))*`` with a non-negative scalar part.

    ``x = |phi|^2`` and ``hs`` its half-sinc coefficient (from
    :func:`_coefficients`).
    """
    p = _qmul(qa, (np.cos(0.5 * np.sqrt(x)), hs * phi[0], hs * phi[1], hs * phi[2]))
    eq = _qmul(qb, (p[0], -p[1], -p[2], -p[3]))
    if eq[0] < 0.0:
        eq = (-eq[0], -eq[1], -eq[2], -eq[3])
    return eq


@njit(**_JIT)
def _to_matrix(q):
    """Rotation matrix of a quaternion (homogeneous quadratic form)."""
    w, x, y, z = q
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        ww + xx - yy - zz, 2.0 * (xy - wz), 2.0 * (xz + wy),
        2.0 * (xy + wz), ww - xx + yy - zz, 2.0 * (yz - wx),
        2.0 * (xz - wy), 2.0 * (yz + wx), ww - xx - yy + zz,
    )


@njit(**_JIT)
def _spin(diag, k_skew, k_outer, p):
    """``diag I + k_skew [p]x + k_outer p p^T``."""
    p0, p1, p2 = p
    o01 = k_outer * p0 * p1
    o02 = k_outer * p0 * p2
    o12 = k_outer * p1 * p2
    s0, s1, s2 = k_skew * p0, k_skew * p1, k_skew * p2
    return (
        diag + k_outer * p0 * p0, o01 - s2, o02 + s1,
        o01 + s2, diag + k_outer * p1 * p1, o12 - s0,
        o02 - s1, o12 + s0, diag + k_outer * p2 * p2,
    )


@njit(**_JIT)
def _skew(v):
    return (0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)


@njit(**_JIT)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_JIT)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_JIT)
def _vadd(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**_JIT)
def _vsub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_JIT)
def _vneg(a):
    return (-a[0], -a[1], -a[2])


@njit(**_JIT)
def _mv(A, v):
    """``A @ v``."""
    return (
        A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
        A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
        A[6] * v[0] + A[7] * v[1] + A[8] * v[2],
    )


@njit(**_JIT)
def _mtv(A, v):
    """``A^T @ v``."""
    return (
        A[0] * v[0] + A[3] * v[1] + A[6] * v[2],
        A[1] * v[0] + A[4] * v[1] + A[7] * v[2],
        A[2] * v[0] + A[5] * v[1] + A[8] * v[2],
    )


@njit(**_JIT)
def _mm(A, B):
    """``A @ B``."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )


@njit(**_JIT)
def _tr(A):
    return (A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])


@njit(**_JIT)
def _madd(A, B):
    return (A[0] + B[0], A[1] + B[1], A[2] + B[2], A[3] + B[3], A[4] + B[4], A[5] + B[5],
            A[6] + B[6], A[7] + B[7], A[8] + B[8])


@njit(**_JIT)
def _msub(A, B):
    return (A[0] - B[0], A[1] - B[1], A[2] - B[2], A[3] - B[3], A[4] - B[4], A[5] - B[5],
            A[6] - B[6], A[7] - B[7], A[8] - B[8])


@njit(**_JIT)
def _msc(s, A):
    """``s * A``."""
    return (s * A[0], s * A[1], s * A[2], s * A[3], s * A[4], s * A[5], s * A[6], s * A[7],
            s * A[8])


@njit(**_JIT)
def _tangent_derivative(phi, a, alpha, beta, a1, b1):
    """``D(phi, a) = d(T(phi) a)/dphi``."""
    c = _cross(phi, a)
    d = _cross(phi, c)
    g0 = a1 * c[0] + b1 * d[0] - beta * a[0]
    g1 = a1 * c[1] + b1 * d[1] - beta * a[1]
    g2 = a1 * c[2] + b1 * d[2] - beta * a[2]
    h0 = alpha * a[0] + beta * c[0]
    h1 = alpha * a[1] + beta * c[1]
    h2 = alpha * a[2] + beta * c[2]
    e = beta * _dot(phi, a)
    p0, p1, p2 = phi
    return (
        g0 * p0 + e, g0 * p1 + h2, g0 * p2 - h1,
        g1 * p0 - h2, g1 * p1 + e, g1 * p2 + h0,
        g2 * p0 + h1, g2 * p1 - h0, g2 * p2 + e,
    )


@njit(**_JIT)
def _tangent_second_derivative(phi, a, y, x, beta, a1, b1, a2, b2):
    """``H(phi, a, y) = d[D(phi, a)^T y]/dphi`` (symmetric)."""
    u = _cross(a, y)
    pa, py, ay = _dot(phi, a), _dot(phi, y), _dot(a, y)
    s1 = _dot(phi, u)
    s2 = pa * py - x * ay
    k = 0.5 * (a2 * s1 + b2 * s2)
    e = a1 * s1 + b1 * s2 - 2.0 * beta * ay
    w0 = py * a[0] + pa * y[0] - 2.0 * ay * phi[0]
    w1 = py * a[1] + pa * y[1] - 2.0 * ay * phi[1]
    w2 = py * a[2] + pa * y[2] - 2.0 * ay * phi[2]
    q0 = a1 * u[0] + b1 * w0 + k * phi[0]
    q1 = a1 * u[1] + b1 * w1 + k * phi[1]
    q2 = a1 * u[2] + b1 * w2 + k * phi[2]
    f0, f1, f2 = beta * a[0], beta * a[1], beta * a[2]
    p0, p1, p2 = phi
    y0, y1, y2 = y
    h01 = p0 * q1 + q0 * p1 + f0 * y1 + y0 * f1
    h02 = p0 * q2 + q0 * p2 + f0 * y2 + y0 * f2
    h12 = p1 * q2 + q1 * p2 + f1 * y2 + y1 * f2
    return (
        p0 * q0 + q0 * p0 + f0 * y0 + y0 * f0 + e, h01, h02,
        h01, p1 * q1 + q1 * p1 + f1 * y1 + y1 * f1 + e, h12,
        h02, h12, p2 * q2 + q2 * p2 + f2 * y2 + y2 * f2 + e,
    )


_COEF, _XS = _tables()
