"""Compiled (numba) element kernel: equations and static condensation fused.

:func:`element_system` computes, element by element in one compiled loop,
exactly what ``element_equations`` (the numpy oracle in ``tests/numpy_beam.py``) (with the
tangent) followed by ``condense`` computes:
the element residual ``g`` (24) and, after condensation of the element
unknowns, the nodal matrix ``K`` (12 x 12), right-hand side ``f`` (12) and
the recovery matrix ``X`` (12 x 13). No 24 x 24 tangent is formed.

The rotation helpers (quaternion product, rotation matrix, exponential,
tangent map ``T``, its derivatives ``D`` and ``H`` and its inverse) are
scalar versions of those in :mod:`skfem_reissner.rotations`; they use the
same Taylor coefficients and switch points (taken from that module), so the
two agree to round-off on both sides of every switch.

Condensation
------------
With ``u = [Gamma, kappa]`` and ``v = [N, M]`` the element block of the
tangent is a saddle-point matrix::

    J_yy = [[A, C^T],      C = [[-L R_a T, -L^2 R_a D],
            [C, -S ]],          [0,        -P Q_k    ]]

(``S`` is zero, or the small compliance of a locked element). ``C`` is
block upper triangular with blocks ``-L R_a T`` and ``-L P R_e R_a T``,
whose inverses are known in closed form (``T^{-1}`` is the inverse tangent
map, ``P^{-1}`` and ``R^{-1}`` are explicit). For ``S = 0`` the system is
solved by block substitution, ``X_u = C^{-1} R_v``, ``X_v = C^{-T} (R_u -
A X_u)``, using only 3 x 3 products.

Locked elements
---------------
An element whose closure map loses rank (``locked``, from
:func:`~skfem_reissner.beam_kernels.closure_rank_loss`: ``|phi|`` near a
multiple of 2 pi, where ``T`` is singular in the plane normal to ``phi``)
takes another branch, and only it does extra work; the block path of the
other elements is unchanged:

* its ``kappa`` rows normal to ``phi`` are replaced by the blend ``w + chi P
  (s - w)`` of the weak rows ``w`` with the end-moment form ``s = L (C_M
  kappa - R_a^T Mbar)`` of the constitutive law (:func:`_locked_rows`, the
  twin of ``beam_kernels._locked_rows``). Without it, a section isotropic
  in that plane leaves the pure-moment solution a double root for every
  axis (the tilt of the curvature axis is free to first order), found only
  to ``sqrt(eps)``; these rows make it a simple root. They break the
  symmetry ``[[A, C^T], [C, -S]]`` that the block substitution uses;
* its closure rows are regularised with the compliance ``S`` (they keep
  their rank loss: the element locks the end rotations normal to ``phi``),
  and the 12 x 12 ``J_yy`` is solved with a dense LU with partial pivoting,
  all 13 right-hand sides at once.

For the block path ``det J_yy = det(C)^2``, so it fails exactly where a
dense solve would: at ``T`` singular (the locked elements, handled as above)
or at a closure mismatch of a half turn (``w_e = 0``, ``P`` singular), far
outside Newton's range. Near those states both solves lose digits in
proportion to the condition number and agree only to that accuracy.

numba is a core dependency: without it the package does not import (an
:class:`ImportError` says so); ``available`` stays, always True.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from ._parallel import run_chunks, run_tasks
from .rotations import _SERIES

__all__ = ["add_at", "available", "band_assemble", "band_lu_solve", "band_sweep_plan",
           "band_sweep_solve", "element_system"]

try:
    import numba
    from numba import njit
except ImportError as err:  # pragma: no cover - depends on the environment
    raise ImportError(
        "skfem_reissner needs numba, a core dependency (its kernels are compiled): "
        "pip install numba") from err

#: Kept for callers of earlier versions: numba is a core dependency, so the
#: compiled kernels are always there.
available = True

class _CompileNotice(numba.core.event.Listener):
    """At the first compilation of a kernel of the package (numba's
    ``numba:compile`` event, which a cache hit does not raise): the notice of
    :func:`skfem_reissner.progress.announce_compilation`, unless that said it
    already; and at the first of each module, its helpers of :func:`typed`."""

    def on_start(self, event) -> None:
        disp = event.data.get("dispatcher")
        func = getattr(disp, "py_func", None)
        if not getattr(func, "__module__", "").startswith(__name__.rpartition(".")[0]):
            return
        if any(disp is d for pending in _typed_pending.values() for d, _ in pending):
            # a helper typed from a caller outside the package (which raises
            # no event first): it compiles for that caller's types, as numba
            # would; compiling the helpers now would recurse into it
            return
        from .progress import _compiling

        _compiling()
        if func.__module__ not in _typed_started:
            _compile_typed(func.__module__)

    def on_end(self, event) -> None:
        pass


numba.core.event.register("numba:compile", _CompileNotice())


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


_JIT = {"cache": True, "fastmath": False, "nogil": True}
_ZERO33 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

# The block helpers below take row and column offsets that their callers
# write as constants. Called from compiled code, numba would compile one
# version per combination of constants (it types them as literals): 20 of
# ``_put`` and 18 of ``_get``, 15 s of a first run's compilation. Each is
# compiled for its one signature instead, after which numba converts the
# constants to int64. Lazily: when the first kernel of their module starts to
# compile (see _CompileNotice), not at import, so that a run whose kernels all
# come from numba's cache does not load the helpers as well, and a model
# without interfaces does not compile the interface passes' copies.
_f8 = numba.float64
_MAT = _f8[:, ::1]
_T3 = numba.types.UniTuple(_f8, 3)
_T9 = numba.types.UniTuple(_f8, 9)
_i8 = numba.int64
_SIGNATURES = {
    "_put": (_MAT, _i8, _i8, _T9),
    "_put_col": (_MAT, _i8, _i8, _T3),
    "_get_col": (_MAT, _i8, _i8),
    "_get": (_MAT, _i8, _i8),
    "_put_x": (_MAT, _i8, _T9, _T9, _T9, _T9),
    "_lock_block": (_MAT, _i8, _T9, _T9),
    "_lu_solve": (_MAT, _MAT, _MAT, _i8, _i8),
}
# per module of the package: (dispatcher, signature) to compile before the
# first kernel of that module (or of a module that uses it) compiles
_typed_pending: dict[str, list] = {}
_typed_started: set[str] = set()


def _compile_typed(module: str) -> None:
    """Compile the pending helpers of :func:`typed` of ``module`` and of this
    one (whose helpers every module uses), in the order of definition: a
    helper's callees are fixed to their signatures before it compiles."""
    for name in dict.fromkeys((__name__, module)):
        _typed_started.add(name)  # first: these compilations raise the event too
        pending = _typed_pending.get(name, [])
        while pending:
            disp, sig = pending.pop(0)
            disp.compile(sig)
            disp.disable_compile()


def typed(signature: tuple, **options):
    """``njit`` for one ``signature`` only, compiled when the first kernel of
    the function's module compiles (later calls convert their arguments to
    it). The function's ``__module__`` names the module."""
    def decorate(func):
        disp = njit(**options)(func)
        _typed_pending.setdefault(func.__module__, []).append((disp, signature))
        if func.__module__ in _typed_started:
            _compile_typed(func.__module__)
        return disp
    return decorate


def _typed(name: str, **options):
    """:func:`typed` with the signature of block helper ``name``."""
    return typed(_SIGNATURES[name], **options)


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


# ---------------------------------------------------------------------------
# the element
# ---------------------------------------------------------------------------


@_typed("_lu_solve", **_JIT)
def _lu_solve(A, B, out, n, m):
    """Solve ``A X = B`` (n x n, n x m) by LU with partial pivoting.

    ``A`` and ``B`` are overwritten; the solution is written into ``out``.
    """
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            for j in range(m):
                B[k, j], B[p, j] = B[p, j], B[k, j]
        piv = A[k, k]
        for i in range(k + 1, n):
            lik = A[i, k] / piv
            A[i, k] = lik
            for j in range(k + 1, n):
                A[i, j] -= lik * A[k, j]
            for j in range(m):
                B[i, j] -= lik * B[k, j]
    for j in range(m):
        for i in range(n - 1, -1, -1):
            s = B[i, j]
            for k in range(i + 1, n):
                s -= A[i, k] * out[k, j]
            out[i, j] = s / A[i, i]


@_typed("_put", **_JIT)
def _put(A, r0, c0, B):
    """``A[r0:r0+3, c0:c0+3] = B`` (B a 3x3 tuple)."""
    for i in range(3):
        for j in range(3):
            A[r0 + i, c0 + j] = B[3 * i + j]


@_typed("_put_col", **_JIT)
def _put_col(A, r0, j, v):
    A[r0, j] = v[0]
    A[r0 + 1, j] = v[1]
    A[r0 + 2, j] = v[2]


@_typed("_get_col", **_JIT)
def _get_col(A, r0, j):
    return (A[r0, j], A[r0 + 1, j], A[r0 + 2, j])


@_typed("_get", **_JIT)
def _get(A, r0, c0):
    """The 3x3 block ``A[r0:r0+3, c0:c0+3]`` as a tuple."""
    return (A[r0, c0], A[r0, c0 + 1], A[r0, c0 + 2],
            A[r0 + 1, c0], A[r0 + 1, c0 + 1], A[r0 + 1, c0 + 2],
            A[r0 + 2, c0], A[r0 + 2, c0 + 1], A[r0 + 2, c0 + 2])


@_typed("_put_x", **_JIT)
def _put_x(X, c0, XG, Xk, XN, XM):
    """Column block ``c0`` of ``X`` from its four 3x3 row blocks."""
    _put(X, 0, c0, XG)
    _put(X, 3, c0, Xk)
    _put(X, 6, c0, XN)
    _put(X, 9, c0, XM)


@njit(inline="always", **_JIT)
def _solve_block(RG, Rk, RN, RM, E1, E2, C12, AGG, AGK, AKG, AKK):
    """Three columns of ``J_yy^{-1} R`` by block substitution (see module doc)."""
    Xk = _mm(E2, RM)
    XG = _mm(E1, _msub(RN, _mm(C12, Xk)))
    WG = _msub(_msub(RG, _mm(AGG, XG)), _mm(AGK, Xk))
    Wk = _msub(_msub(Rk, _mm(AKG, XG)), _mm(AKK, Xk))
    XN = _mm(_tr(E1), WG)
    XM = _mm(_tr(E2), _msub(Wk, _mm(_tr(C12), XN)))
    return XG, Xk, XN, XM


@njit(inline="always", **_JIT)
def _solve_col(RG, Rk, RN, RM, E1, E2, C12, AGG, AGK, AKG, AKK):
    """One column of ``J_yy^{-1} R`` by block substitution (see module doc)."""
    Xk = _mv(E2, RM)
    XG = _mv(E1, _vsub(RN, _mv(C12, Xk)))
    WG = _vsub(_vsub(RG, _mv(AGG, XG)), _mv(AGK, Xk))
    Wk = _vsub(_vsub(Rk, _mv(AKG, XG)), _mv(AKK, Xk))
    XN = _mtv(E1, WG)
    XM = _mtv(E2, _vsub(Wk, _mtv(C12, XN)))
    return XG, Xk, XN, XM


@_typed("_lock_block", **_JIT)
def _lock_block(A, c0, S, P):
    """Rows 3:6 of column block ``c0`` of ``A``: ``W + P (S - W)`` (``W`` the block)."""
    W = _get(A, 3, c0)
    _put(A, 3, c0, _madd(W, _mm(P, _msub(S, W))))


@njit(**_JIT)
def _lock_weight(t, hs, band):
    """``chi`` and ``dchi/dt`` of beam_kernels.lock_weight (``hs = sin(t/2) / t``)."""
    h = 2.0 * hs
    dh = np.cos(0.5 * t) / t - h / t
    xi = (abs(h) - band[0]) / (band[1] - band[0])
    if xi <= 0.0:
        return 1.0, 0.0
    if xi >= 1.0:
        return 0.0, 0.0
    sg = 1.0 if h > 0.0 else -1.0
    return 1.0 - xi * xi * (3.0 - 2.0 * xi), -6.0 * xi * (1.0 - xi) / (band[1] - band[0]) * sg * dh


@njit(**_JIT)
def _locked_rows(L, phi, x, hs, band, CM, CMk, Ra, d, N, M, w, Jyy, Rs):
    """The kappa rows of a locked element (beam_kernels._locked_rows).

    ``w`` are the weak rows (residual); ``Jyy`` and ``Rs`` hold ``J_yy`` and
    ``J_yx`` with the weak rows 3:6, replaced here by ``w + chi P (s - w)``,
    ``s = L (C_M kappa - R_a^T Mbar)``, ``Mbar = M + d x N / 2``, ``P = I -
    n n^T``, ``n = phi / |phi|``, ``chi`` from :func:`_lock_weight`. Returns
    the new residual rows.
    """
    t = np.sqrt(x)
    n = (phi[0] / t, phi[1] / t, phi[2] / t)
    chi, dchi = _lock_weight(t, hs, band)
    P0 = _spin(1.0, 0.0, -1.0, n)
    P = _msc(chi, P0)
    dN = _cross(d, N)
    Mbar = (M[0] + 0.5 * dN[0], M[1] + 0.5 * dN[1], M[2] + 0.5 * dN[2])
    RaTM = _mtv(Ra, Mbar)
    s = (L * (CMk[0] - RaTM[0]), L * (CMk[1] - RaTM[1]), L * (CMk[2] - RaTM[2]))
    ev = _vsub(s, w)
    RaT = _tr(Ra)
    SNh = _msc(0.5 * L, _mm(RaT, _skew(N)))
    # columns of J_yy: Gamma, kappa, N, M
    _lock_block(Jyy, 0, _ZERO33, P)
    _lock_block(Jyy, 3, _msc(L, CM), P)
    _lock_block(Jyy, 6, _msc(-0.5 * L, _mm(RaT, _skew(d))), P)
    _lock_block(Jyy, 9, _msc(-L, RaT), P)
    # columns of J_yx: r_a, theta_a, r_b, theta_b
    _lock_block(Rs, 0, _msc(-1.0, SNh), P)
    _lock_block(Rs, 3, _msc(-L, _mm(RaT, _skew(Mbar))), P)
    _lock_block(Rs, 6, SNh, P)
    _lock_block(Rs, 9, _ZERO33, P)
    # derivative of P at fixed e: -(L/t) (c I + n e^T) P
    c = _dot(n, ev)
    ne = (n[0] * ev[0], n[0] * ev[1], n[0] * ev[2], n[1] * ev[0], n[1] * ev[1], n[1] * ev[2],
          n[2] * ev[0], n[2] * ev[1], n[2] * ev[2])
    dP = _mm(_msc(-L / t, _madd((c, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, c), ne)), P)
    # and of chi: (P e) (dchi/dt L n)^T
    Pe = _mv(P0, ev)
    k = dchi * L
    dX = (Pe[0] * k * n[0], Pe[0] * k * n[1], Pe[0] * k * n[2],
          Pe[1] * k * n[0], Pe[1] * k * n[1], Pe[1] * k * n[2],
          Pe[2] * k * n[0], Pe[2] * k * n[1], Pe[2] * k * n[2])
    _put(Jyy, 3, 3, _madd(_get(Jyy, 3, 3), _madd(dP, dX)))
    return (w[0] + chi * Pe[0], w[1] + chi * Pe[1], w[2] + chi * Pe[2])


@njit(**_JIT)
def _point_load(x, Om, a, Ra, f, mu, material, coef, xs):
    """Dead force ``f`` and moment ``mu`` at the centroid, ``x`` from end a.

    The compiled ``interior_point_load`` (the numpy oracle in ``tests/numpy_beam.py``)
    (zero section offset) of one point of an element with the curvature
    ``Om = kappa + K0``, ``a = E1 + c (+ Gamma)`` and the rotation ``R_a``
    at end a; ``material`` says whether the translational strain is in the
    material basis (else global). Returns the residual rows ``theta_a``,
    ``Gamma``, ``kappa`` (the ``r_a`` rows are ``-f``) and the tangent
    blocks ``(theta_a, theta_a)``, ``(theta_a, Gamma)``, ``(theta_a,
    kappa)``, ``(Gamma, theta_a)``, ``(Gamma, kappa)``, ``(kappa,
    theta_a)``, ``(kappa, Gamma)``, ``(kappa, kappa)``; the others are zero.
    """
    phix = (x * Om[0], x * Om[1], x * Om[2])
    th2 = _dot(phix, phix)
    sinc, _hs, alpha, beta, a1, b1, a2, b2, _gm = _coefficients(th2, coef, xs)
    Tx = _spin(sinc, alpha, beta, phix)
    Dx = _tangent_derivative(phix, a, alpha, beta, a1, b1)
    RTx = _mm(Ra, Tx)
    RD = _mm(Ra, Dx)
    return _point_load_terms(x, a, Ra, RTx, RD, phix, th2, alpha, beta, a1, b1, a2, b2, f, mu,
                             material)


@njit(inline="always", **_JIT)
def _point_load_terms(x, a, Ra, RTx, RD, phix, th2, alpha, beta, a1, b1, a2, b2, f, mu,
                      material):  # pragma: no cover - compiled
    """:func:`_point_load` from the point's kinematics: ``R_a T_x`` (``RTx``),
    ``R_a D_x`` (``RD``), ``phix = x Omega`` with ``th2 = |phix|^2`` and its
    coefficients (the interfaces, which have them, call this directly)."""
    wx = _mv(RTx, a)
    arm = (x * wx[0], x * wx[1], x * wx[2])  # p - r_a, the part turning with theta_a
    x2 = x * x
    yf = _mtv(Ra, f)
    mphi = _vneg(phix)
    Sf = _skew(f)
    Tyf = _mtv(RTx, f)
    Dyf = _mtv(RD, f)
    am = _cross(arm, f)
    gta = (-am[0] - mu[0], -am[1] - mu[1], -am[2] - mu[2])
    H = _tangent_second_derivative(phix, a, yf, th2, beta, a1, b1, a2, b2)
    Qtata = _msc(-1.0, _mm(Sf, _skew(arm)))
    Qtak = _msc(x2, _mm(Sf, RD))
    Qkta = _msc(-x2, _mm(_tr(RD), Sf))
    Qkk = _msc(-x * x2, H)
    if mu[0] != 0.0 or mu[1] != 0.0 or mu[2] != 0.0:
        Tmu = _mtv(RTx, mu)
        gk = (-x2 * Dyf[0] - x * Tmu[0], -x2 * Dyf[1] - x * Tmu[1], -x2 * Dyf[2] - x * Tmu[2])
        Qkta = _msub(Qkta, _msc(x, _mm(_tr(RTx), _skew(mu))))
        Qkk = _madd(Qkk, _msc(x2, _tangent_derivative(mphi, _mtv(Ra, mu), alpha, beta, a1,
                                                      b1)))
    else:
        gk = (-x2 * Dyf[0], -x2 * Dyf[1], -x2 * Dyf[2])
    if material:
        gG = (-x * Tyf[0], -x * Tyf[1], -x * Tyf[2])
        Dmf = _tangent_derivative(mphi, yf, alpha, beta, a1, b1)
        QtaG = _msc(x, _mm(Sf, RTx))
        QGta = _msc(-x, _mm(_tr(RTx), Sf))
        QGk = _msc(x2, Dmf)
        QkG = _msc(x2, _tr(Dmf))
    else:  # r = r_a + x gamma + ...: the Gamma rows are -x f, at fixed f constant
        gG = (-x * f[0], -x * f[1], -x * f[2])
        QtaG = QGta = QGk = QkG = _ZERO33
    return gta, gG, gk, Qtata, QtaG, Qtak, QGta, QGk, Qkta, QkG, Qkk


@njit(**_JIT)
def _element_loads(L, Om, a, Ra, material, p0, p1, dl_x, dl_f, dl_m, coef, xs):
    """Sums of :func:`_point_load` over the points ``p0:p1`` of an element
    (load factor 1): the ``r_a`` rows, the residual rows ``theta_a, Gamma,
    kappa`` and the eight tangent blocks, in the order of ``_point_load``."""
    lr = lta = lG = lk = (0.0, 0.0, 0.0)
    Ltata = LtaG = Ltak = LGta = LGk = Lkta = LkG = Lkk = _ZERO33
    for k in range(p0, p1):
        fk = (dl_f[k, 0], dl_f[k, 1], dl_f[k, 2])
        mk = (dl_m[k, 0], dl_m[k, 1], dl_m[k, 2])
        gta, gG, gk, Qtata, QtaG, Qtak, QGta, QGk, Qkta, QkG, Qkk = _point_load(
            dl_x[k] * L, Om, a, Ra, fk, mk, material, coef, xs)
        lr = _vsub(lr, fk)
        lta = _vadd(lta, gta)
        lG = _vadd(lG, gG)
        lk = _vadd(lk, gk)
        Ltata = _madd(Ltata, Qtata)
        LtaG = _madd(LtaG, QtaG)
        Ltak = _madd(Ltak, Qtak)
        LGta = _madd(LGta, QGta)
        LGk = _madd(LGk, QGk)
        Lkta = _madd(Lkta, Qkta)
        LkG = _madd(LkG, QkG)
        Lkk = _madd(Lkk, Qkk)
    return lr, lta, lG, lk, Ltata, LtaG, Ltak, LGta, LGk, Lkta, LkG, Lkk


@njit(**_JIT)
def _global_terms(L, phi, x, Ra, CN, G, coef, xs):
    """The energy terms of an element with the global-basis strain.

    Energy ``L/2 gamma . K_m gamma``, ``K_m = R_m C_N R_m^T`` at the
    mid-element rotation ``R_m = R_a exp(phi/2)``; the mid-section spins with
    ``theta_a + Smk kappa``, ``Smk = L/2 R_a T(phi/2)`` (the numpy oracle's
    ``_global_strain_terms``). Returns ``N_m = K_m gamma``, ``v = N_m x
    gamma``, ``Smk^T v`` (residual), the blocks ``A_GG, A_Gk, A_kG`` of
    ``J_yy``, ``J_(Gamma, theta_a)``, ``J_(theta_a, Gamma)`` and the terms
    added to ``J_(theta_a, theta_a)``, ``J_(theta_a, kappa)``,
    ``J_(kappa, theta_a)``, ``A_kk``.
    """
    L2 = L * L
    half = (0.5 * phi[0], 0.5 * phi[1], 0.5 * phi[2])
    xh = 0.25 * x
    sh, _hh, alh, beh, a1h, b1h, _a2h, _b2h, _gh = _coefficients(xh, coef, xs)
    Rm = _mm(Ra, _spin(1.0 - alh * xh, sh, alh, half))
    Km = _mm(_mm(Rm, CN), _tr(Rm))
    Nm = _mv(Km, G)
    v = _cross(Nm, G)
    Th = _spin(sh, alh, beh, half)
    Smk = _msc(0.5 * L, _mm(Ra, Th))
    Smkv = _mtv(Smk, v)
    Sg = _skew(G)
    SNm = _skew(Nm)
    A = _msub(_mm(Km, Sg), SNm)  # dN_m / dtheta_m
    B1 = _madd(_msc(-1.0, _mm(Sg, Km)), SNm)  # dv / dgamma
    GA = _msc(-1.0, _mm(Sg, A))
    SmkT = _tr(Smk)
    GAS = _mm(GA, Smk)
    dSv_ta = _msc(0.5 * L, _mm(_tr(Th), _mm(_tr(Ra), _skew(v))))
    dSv_k = _msc(-0.25 * L2, _tangent_derivative((-half[0], -half[1], -half[2]),
                                                 _mtv(Ra, v), alh, beh, a1h, b1h))
    return (Nm, v, Smkv, _msc(L, Km), _msc(L, _mm(A, Smk)), _msc(L, _mm(SmkT, B1)),
            _msc(L, A), _msc(L, B1), _msc(L, GA), _msc(L, GAS),
            _msc(L, _madd(dSv_ta, _mm(SmkT, GA))), _msc(L, _madd(dSv_k, _mm(SmkT, GAS))))


@njit(inline="always", **_JIT)
def _closure_inverses(L, phi, x, gam, qa, Ra, Re, we, ve):  # pragma: no cover - compiled
    """``E1 = C11^-1`` and ``E2 = C22^-1`` of a material-basis element in
    closed form: ``C11 = -L Ra T`` and ``C22 = -L P Re Ra T``, so
    ``C11^-1 = -T^-1 Ra^-1 / L`` and ``C22^-1 = C11^-1 Re^-1 P^-1`` with
    ``P^-1 = (we^2 I + we [ve] + ve ve^T) / (we |eq|^2)`` (the element kernel
    and the end-force correction of the interfaces)."""
    Tinv = _spin(1.0 - gam * x, -0.5, gam, phi)
    na = qa[0] * qa[0] + qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3]
    ne = we * we + ve[0] * ve[0] + ve[1] * ve[1] + ve[2] * ve[2]
    Rai = _msc(1.0 / (na * na), _tr(Ra))
    Rei = _msc(1.0 / (ne * ne), _tr(Re))
    Pi = _msc(1.0 / (we * ne), _spin(we * we, we, 1.0, ve))
    E1 = _msc(-1.0 / L, _mm(Tinv, Rai))
    return E1, _mm(E1, _mm(Rei, Pi))


@njit(inline="always", **_JIT)
def _force_blocks(L, phi, a, x, alpha, beta, a1, b1, a2, b2, Ra, RaT, RaD, Re, Qk, P, ve, N, M,
                  w, ybar, u, z, mbar):  # pragma: no cover - compiled
    """The blocks of the tangent of a material-basis element that its end
    force ``N`` and moment ``M`` (global basis) carry: ``G(N, M)``.

    The element kernel adds them to its constitutive and linear blocks; the
    interfaces subtract them, at the end-force correction ``mu``, from the
    tangent of their point forces. Returned: ``Z`` (theta_b theta_b),
    ``K_tata, K_tatb, K_tbta``, ``J_tak, J_tbk, J_taG``, ``A_GK``,
    ``R_G,ta``, ``A_KK - L C_M``, ``R_k,ta``, ``R_k,tb`` (the names of
    :func:`_element`).
    """
    L2 = L * L
    SN = _skew(N)
    Sw = _skew(w)
    Mv = (M[0] * ve[0], M[0] * ve[1], M[0] * ve[2], M[1] * ve[0], M[1] * ve[1], M[1] * ve[2],
          M[2] * ve[0], M[2] * ve[1], M[2] * ve[2])
    Z = _msc(-0.5, _madd(Mv, _mm(_skew(M), P)))
    Y = _mm(_tr(Re), _madd(_skew(u), Z))
    mphi = _vneg(phi)
    Dmy = _tangent_derivative(mphi, ybar, alpha, beta, a1, b1)
    Dmm = _tangent_derivative(mphi, mbar, alpha, beta, a1, b1)
    H = _tangent_second_derivative(phi, a, ybar, x, beta, a1, b1, a2, b2)
    TtRaT = _tr(RaT)
    TtRaTY = _mm(TtRaT, Y)
    AKKf = _madd(_msc(-L2 * L, H), _madd(_msc(L2, Dmm), _msc(L, _mm(TtRaTY, Qk))))
    Rk_ta = _madd(_madd(_msc(-L2, _mm(_tr(RaD), SN)), _msc(-L, _mm(TtRaT, _skew(z)))),
                  _msc(L, _mm(TtRaTY, Re)))
    Rk_tb = _msc(-L, TtRaTY)
    Jtak = _madd(_msc(L2, _mm(SN, RaD)), _mm(Y, Qk))
    Jtbk = _msc(-1.0, _mm(Z, Qk))
    JtaG = _msc(L, _mm(SN, RaT))
    Ktata = _madd(_msc(-L, _mm(SN, Sw)), _mm(Y, Re))
    Ktatb = _msc(-1.0, Y)
    Ktbta = _msc(-1.0, _mm(Z, Re))
    AGK = _msc(L2, Dmy)
    RG_ta = _msc(-L, _mm(TtRaT, SN))
    return Z, Ktata, Ktatb, Ktbta, Jtak, Jtbk, JtaG, AGK, RG_ta, AKKf, Rk_ta, Rk_tb


@njit(**_JIT)
def _element(e, L_all, K0, cho, CN_all, CM_all, r_a, q_a, r_b, q_b, G_all, kap_all, N_all,
             M_all, locked, compliance, g_out, K_out, f_out, X_out, coef, xs, band, Rs, Jyy,
             glob, dl_ptr, dl_x, dl_f, dl_m, lam, rate, fr_out, Z_out, Xw):
    L = L_all[e]
    L2 = L * L
    CN = (CN_all[e, 0, 0], CN_all[e, 0, 1], CN_all[e, 0, 2], CN_all[e, 1, 0], CN_all[e, 1, 1],
          CN_all[e, 1, 2], CN_all[e, 2, 0], CN_all[e, 2, 1], CN_all[e, 2, 2])
    CM = (CM_all[e, 0, 0], CM_all[e, 0, 1], CM_all[e, 0, 2], CM_all[e, 1, 0], CM_all[e, 1, 1],
          CM_all[e, 1, 2], CM_all[e, 2, 0], CM_all[e, 2, 1], CM_all[e, 2, 2])
    G = (G_all[e, 0], G_all[e, 1], G_all[e, 2])
    kap = (kap_all[e, 0], kap_all[e, 1], kap_all[e, 2])
    N = (N_all[e, 0], N_all[e, 1], N_all[e, 2])
    M = (M_all[e, 0], M_all[e, 1], M_all[e, 2])
    qa = (q_a[e, 0], q_a[e, 1], q_a[e, 2], q_a[e, 3])
    qb = (q_b[e, 0], q_b[e, 1], q_b[e, 2], q_b[e, 3])

    Om = (kap[0] + K0[e, 0], kap[1] + K0[e, 1], kap[2] + K0[e, 2])
    phi = (L * Om[0], L * Om[1], L * Om[2])
    material = not glob[e]
    if material:
        a = ((1.0 + cho[e, 0]) + G[0], (0.0 + cho[e, 1]) + G[1], (0.0 + cho[e, 2]) + G[2])
    else:  # global-basis strain: r' = gamma + R (E1 + c)
        a = (1.0 + cho[e, 0], 0.0 + cho[e, 1], 0.0 + cho[e, 2])
    x = _dot(phi, phi)
    sinc, hs, alpha, beta, a1, b1, a2, b2, gam = _coefficients(x, coef, xs)

    Ra = _to_matrix(qa)
    T = _spin(sinc, alpha, beta, phi)
    RaT = _mm(Ra, T)
    w = _mv(Ra, _mv(T, a))
    eq = _closure_mismatch(qa, qb, phi, x, hs)
    we = eq[0]
    ve = (eq[1], eq[2], eq[3])
    ybar = _mtv(Ra, N)
    u = _vadd((we * M[0], we * M[1], we * M[2]), _cross(ve, M))
    Re = _to_matrix(eq)
    z = _mtv(Re, u)
    mbar = _mtv(Ra, z)
    D = _tangent_derivative(phi, a, alpha, beta, a1, b1)

    # ---- residual
    g = g_out[e]
    Nw = _cross(N, w)
    TtY = _mtv(T, ybar)
    CMk = _mv(CM, kap)
    DtY = _mtv(D, ybar)
    TtM = _mtv(T, mbar)
    for i in range(3):
        g[i] = -N[i]
        g[3 + i] = L * Nw[i] - z[i]
        g[6 + i] = N[i]
        g[9 + i] = u[i]
        g[15 + i] = L * (CMk[i] - L * DtY[i] - TtM[i])
        g[18 + i] = r_b[e, i] - r_a[e, i] - L * w[i]
        g[21 + i] = 2.0 * ve[i]
    # the global-basis strain's blocks (set for those elements only)
    GAGG = GAGK = GAKG = GRG_ta = GJtaG = dKtata = dJtak = dRk_ta = dAKK = _ZERO33
    if material:
        CNG = _mv(CN, G)
        for i in range(3):
            g[12 + i] = L * (CNG[i] - TtY[i])
    else:
        Nm, v, Smkv, GAGG, GAGK, GAKG, GRG_ta, GJtaG, dKtata, dJtak, dRk_ta, dAKK = \
            _global_terms(L, phi, x, Ra, CN, G, coef, xs)
        for i in range(3):
            g[12 + i] = L * (Nm[i] - N[i])
            g[3 + i] += L * v[i]
            g[15 + i] += L * Smkv[i]
            g[18 + i] -= L * G[i]

    # ---- tangent blocks
    P = (we, ve[2], -ve[1], -ve[2], we, ve[0], ve[1], -ve[0], we)  # we I - [ve]
    PT = _tr(P)
    Sw = _skew(w)
    RaD = _mm(Ra, D)
    Qk = _msc(L, _mm(Re, RaT))
    # the blocks its end forces carry (shared with the interfaces' end-force pass)
    Z, Ktata, Ktatb, Ktbta, Jtak, Jtbk, JtaG, AGK, RG_ta, AKKf, Rk_ta, Rk_tb = _force_blocks(
        L, phi, a, x, alpha, beta, a1, b1, a2, b2, Ra, RaT, RaD, Re, Qk, P, ve, N, M, w, ybar,
        u, z, mbar)
    # element block [[A, C^T], [C, -S]]
    AKK = _madd(_msc(L, CM), AKKf)
    C12 = _msc(-L2, RaD)
    # right-hand side blocks (J_yx) of the theta_a and theta_b columns
    RN_ta = _msc(L, Sw)
    RM_ta = _msc(-1.0, _mm(P, Re))
    # nodal rows: J_xy (theta rows) and J_xx
    JtaN = _msc(-L, Sw)
    JtaM = _msc(-1.0, _mm(_tr(Re), PT))
    JtbM = PT
    if material:
        AGG = _msc(L, CN)
        AKG = _tr(AGK)
        C11 = _msc(-L, RaT)
    else:
        AGG, AGK, AKG, RG_ta, JtaG = GAGG, GAGK, GAKG, GRG_ta, GJtaG
        C11 = (-L, 0.0, 0.0, 0.0, -L, 0.0, 0.0, 0.0, -L)
        Ktata = _madd(Ktata, dKtata)
        Jtak = _madd(Jtak, dJtak)
        Rk_ta = _madd(Rk_ta, dRk_ta)
        AKK = _madd(AKK, dAKK)

    # ---- distributed loads: dead forces and moments at the points of the
    # element (quadrature weights included), linear in the load factor. Their
    # sums at load factor 1 are the rate (derivative by the load factor).
    p0, p1 = dl_ptr[e], dl_ptr[e + 1]
    loaded = p1 > p0 and (lam != 0.0 or rate)
    lr = lta = lG = lk = (0.0, 0.0, 0.0)
    Ltata = LtaG = Ltak = LGta = LGk = Lkta = LkG = Lkk = _ZERO33
    if loaded:
        lr, lta, lG, lk, Ltata, LtaG, Ltak, LGta, LGk, Lkta, LkG, Lkk = _element_loads(
            L, Om, a, Ra, material, p0, p1, dl_x, dl_f, dl_m, coef, xs)
        for i in range(3):
            g[i] += lam * lr[i]
            g[3 + i] += lam * lta[i]
            g[12 + i] += lam * lG[i]
        # nodal rows (both branches); the element rows of a locked element
        # after its end-moment rows (as beam_kernels adds the loads to the
        # element equations)
        Ktata = _madd(Ktata, _msc(lam, Ltata))
        JtaG = _madd(JtaG, _msc(lam, LtaG))
        Jtak = _madd(Jtak, _msc(lam, Ltak))
        if not locked[e]:
            for i in range(3):
                g[15 + i] += lam * lk[i]
            RG_ta = _madd(RG_ta, _msc(lam, LGta))
            Rk_ta = _madd(Rk_ta, _msc(lam, Lkta))
            AGK = _madd(AGK, _msc(lam, LGk))
            AKG = _madd(AKG, _msc(lam, LkG))
            AKK = _madd(AKK, _msc(lam, Lkk))
    gG = (g[12], g[13], g[14])
    gk = (g[15], g[16], g[17])
    gN = (g[18], g[19], g[20])
    gM = (g[21], g[22], g[23])

    X = X_out[e]
    Zr = Z_out[e]
    if locked[e]:
        # dense LU of the regularised J_yy; all 13 (14 with the rate)
        # right-hand sides
        for i in range(12):
            for j in range(12):
                Jyy[i, j] = 0.0
            for j in range(14):
                Rs[i, j] = 0.0
        C22 = _msc(-1.0, _mm(P, Qk))
        _put(Jyy, 0, 0, AGG)
        _put(Jyy, 0, 3, AGK)
        _put(Jyy, 3, 0, AKG)
        _put(Jyy, 3, 3, AKK)
        _put(Jyy, 6, 0, C11)
        _put(Jyy, 6, 3, C12)
        _put(Jyy, 9, 3, C22)
        _put(Jyy, 0, 6, _tr(C11))
        _put(Jyy, 3, 6, _tr(C12))
        _put(Jyy, 3, 9, _tr(C22))
        for i in range(3):
            Jyy[6 + i, 6 + i] -= compliance[e, 0]
            Jyy[9 + i, 9 + i] -= compliance[e, 1]
            Rs[6 + i, i] = -1.0
            Rs[6 + i, 6 + i] = 1.0
        _put(Rs, 0, 3, RG_ta)
        _put(Rs, 3, 3, Rk_ta)
        _put(Rs, 6, 3, RN_ta)
        _put(Rs, 9, 3, RM_ta)
        _put(Rs, 3, 9, Rk_tb)
        _put(Rs, 9, 9, P)
        _put_col(Rs, 0, 12, gG)
        _put_col(Rs, 6, 12, gN)
        _put_col(Rs, 9, 12, gM)
        gk = _locked_rows(L, phi, x, hs, band, CM, CMk, Ra, _vsub((r_b[e, 0], r_b[e, 1], r_b[e, 2]),
                                                      (r_a[e, 0], r_a[e, 1], r_a[e, 2])),
                          N, M, gk, Jyy, Rs)
        if loaded:
            gk = (gk[0] + lam * lk[0], gk[1] + lam * lk[1], gk[2] + lam * lk[2])
            _put(Jyy, 0, 3, _madd(_get(Jyy, 0, 3), _msc(lam, LGk)))
            _put(Jyy, 3, 0, _madd(_get(Jyy, 3, 0), _msc(lam, LkG)))
            _put(Jyy, 3, 3, _madd(_get(Jyy, 3, 3), _msc(lam, Lkk)))
            _put(Rs, 0, 3, _madd(_get(Rs, 0, 3), _msc(lam, LGta)))
            _put(Rs, 3, 3, _madd(_get(Rs, 3, 3), _msc(lam, Lkta)))
        for i in range(3):
            g[15 + i] = gk[i]
        _put_col(Rs, 3, 12, gk)
        ncol = 13
        if rate:
            ncol = 14
            _put_col(Rs, 0, 13, lG)
            _put_col(Rs, 3, 13, lk)
        _lu_solve(Jyy, Rs, Xw, 12, ncol)
        for i in range(12):
            for j in range(13):
                X[i, j] = Xw[i, j]
            if rate:
                Zr[i] = Xw[i, 13]
    else:
        E1, E2 = _closure_inverses(L, phi, x, gam, qa, Ra, Re, we, ve)
        if not material:  # C11 = -L I
            E1 = (-1.0 / L, 0.0, 0.0, 0.0, -1.0 / L, 0.0, 0.0, 0.0, -1.0 / L)
        # columns r_b (R_N = I, the other blocks zero); columns r_a are minus these
        XN = _msc(-1.0, _mm(_tr(E1), _mm(AGG, E1)))
        XM = _mm(_tr(E2), _msub(_msc(-1.0, _mm(AKG, E1)), _mm(_tr(C12), XN)))
        _put_x(X, 6, E1, _ZERO33, XN, XM)
        _put_x(X, 0, _msc(-1.0, E1), _ZERO33, _msc(-1.0, XN), _msc(-1.0, XM))
        # columns theta_a
        XG, Xk, XN, XM = _solve_block(RG_ta, Rk_ta, RN_ta, RM_ta, E1, E2, C12, AGG, AGK, AKG,
                                      AKK)
        _put_x(X, 3, XG, Xk, XN, XM)
        # columns theta_b (R_G = R_N = 0)
        Xk = _mm(E2, P)
        XG = _msc(-1.0, _mm(E1, _mm(C12, Xk)))
        WG = _msc(-1.0, _madd(_mm(AGG, XG), _mm(AGK, Xk)))
        Wk = _msub(_msub(Rk_tb, _mm(AKG, XG)), _mm(AKK, Xk))
        XN = _mm(_tr(E1), WG)
        XM = _mm(_tr(E2), _msub(Wk, _mm(_tr(C12), XN)))
        _put_x(X, 9, XG, Xk, XN, XM)
        # residual column
        XG, Xk, XN, XM = _solve_col(gG, gk, gN, gM, E1, E2, C12, AGG, AGK, AKG, AKK)
        _put_col(X, 0, 12, XG)
        _put_col(X, 3, 12, Xk)
        _put_col(X, 6, 12, XN)
        _put_col(X, 9, 12, XM)
        if rate:  # the rate column: R_N = R_M = 0
            XG, Xk, XN, XM = _solve_col(lG, lk, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), E1, E2, C12,
                                        AGG, AGK, AKG, AKK)
            for i in range(3):
                Zr[i] = XG[i]
                Zr[3 + i] = Xk[i]
                Zr[6 + i] = XN[i]
                Zr[9 + i] = XM[i]

    # ---- condensed nodal matrix K = J_xx - J_xy X and f = g_x - J_xy X_g
    # J_xy has the rows [0, 0, -I, 0] (r_a), [0, 0, I, 0] (r_b),
    # [JtaG, Jtak, JtaN, JtaM] (theta_a) and [0, Jtbk, 0, JtbM] (theta_b);
    # J_xx is zero but for the theta-theta blocks.
    K = K_out[e]
    f = f_out[e]
    for c0 in (3, 6, 9):
        XG, Xk, XN, XM = _get(X, 0, c0), _get(X, 3, c0), _get(X, 6, c0), _get(X, 9, c0)
        if c0 == 3:
            bta, btb = Ktata, Ktbta
        elif c0 == 9:
            bta, btb = Ktatb, Z
        else:
            bta, btb = _ZERO33, _ZERO33
        kta = _msub(bta, _madd(_madd(_mm(JtaG, XG), _mm(Jtak, Xk)),
                               _madd(_mm(JtaN, XN), _mm(JtaM, XM))))
        ktb = _msub(btb, _madd(_mm(Jtbk, Xk), _mm(JtbM, XM)))
        _put(K, 0, c0, XN)
        _put(K, 3, c0, kta)
        _put(K, 6, c0, _msc(-1.0, XN))
        _put(K, 9, c0, ktb)
        if c0 == 6:  # columns r_a: J_xx is zero there and X_ra = -X_rb
            _put(K, 0, 0, _msc(-1.0, XN))
            _put(K, 3, 0, _msc(-1.0, kta))
            _put(K, 6, 0, XN)
            _put(K, 9, 0, _msc(-1.0, ktb))
    XG, Xk = _get_col(X, 0, 12), _get_col(X, 3, 12)
    XN, XM = _get_col(X, 6, 12), _get_col(X, 9, 12)
    kta = _vsub((g[3], g[4], g[5]), _vadd(_vadd(_mv(JtaG, XG), _mv(Jtak, Xk)),
                                          _vadd(_mv(JtaN, XN), _mv(JtaM, XM))))
    ktb = _vsub((g[9], g[10], g[11]), _vadd(_mv(Jtbk, Xk), _mv(JtbM, XM)))
    for i in range(3):
        f[i] = g[i] + XN[i]
        f[3 + i] = kta[i]
        f[6 + i] = g[6 + i] - XN[i]
        f[9 + i] = ktb[i]
    if rate:  # f_rate = rate_x - J_xy Z (rate_x: the r_a and theta_a rows)
        fr = fr_out[e]
        XG, Xk = (Zr[0], Zr[1], Zr[2]), (Zr[3], Zr[4], Zr[5])
        XN, XM = (Zr[6], Zr[7], Zr[8]), (Zr[9], Zr[10], Zr[11])
        kta = _vsub(lta, _vadd(_vadd(_mv(JtaG, XG), _mv(Jtak, Xk)),
                               _vadd(_mv(JtaN, XN), _mv(JtaM, XM))))
        ktb = _vneg(_vadd(_mv(Jtbk, Xk), _mv(JtbM, XM)))
        for i in range(3):
            fr[i] = lr[i] + XN[i]
            fr[3 + i] = kta[i]
            fr[6 + i] = -XN[i]
            fr[9 + i] = ktb[i]


@njit(**_JIT)
def _element_loop(L, K0, cho, CN, CM, r_a, q_a, r_b, q_b, G, kap, N, M, locked, compliance,
                  g, K, f, X, coef, xs, band, glob, dl_ptr, dl_x, dl_f, dl_m, lam, rate, fr, Z,
                  start, stop):
    Rs = np.empty((12, 14))
    Jyy = np.empty((12, 12))
    Xw = np.empty((12, 14))
    for e in range(start, stop):
        _element(e, L, K0, cho, CN, CM, r_a, q_a, r_b, q_b, G, kap, N, M, locked, compliance,
                 g, K, f, X, coef, xs, band, Rs, Jyy, glob, dl_ptr, dl_x, dl_f, dl_m, lam, rate,
                 fr, Z, Xw)


_COEF, _XS = _tables()


def _band():
    """``[LOCK_FULL, LOCK_BAND]`` of beam_kernels (an argument, like the tables)."""
    from .beam_kernels import LOCK_BAND, LOCK_FULL

    return np.array([LOCK_FULL, LOCK_BAND])


def _as(a, shape):
    """``a`` broadcast to ``shape`` as a writable C-ordered float64 array (copied when
    needed): the flags of the arrays that solver._Compiled passes, so that the
    kernels compile one version for both callers (numba types read-only arrays
    apart)."""
    out = np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape))
    return out if out.flags.writeable else out.copy()


def element_system(geometry, C_N, C_M, r_a, q_a, r_b, q_b, strain, curvature, force, moment,
                   locked=None, compliance=None, *, loads=None, load_factor=0.0, rate=False,
                   parallel=None, out=None):
    """Element residual and condensed system in one compiled pass.

    Same as ``g, J = element_equations(geometry, C_N, C_M, r_a, q_a, r_b, q_b,
    strain, curvature, force, moment)`` (plus the distributed loads)
    followed by ``K, f, X = condense(g, J, locked, compliance)``, without
    forming ``J``.

    Parameters
    ----------
    geometry : ElementGeometry
        ``length`` (n,), ``curvature`` (n, 3), ``chord_offset`` (n, 3) and
        ``global_strain`` (the elements whose translational strain is in the
        global basis).
    C_N, C_M : ndarray, shape (3, 3) or (n, 3, 3)
    r_a, r_b : ndarray, shape (n, 3)
    q_a, q_b : ndarray, shape (n, 4)
    strain, curvature, force, moment : ndarray, shape (n, 3)
    locked : ndarray of bool, shape (n,), optional
        Elements whose closure map is singular (regularised with
        ``compliance``); none if omitted.
    compliance : ndarray, shape (n, 2), optional
        Required when ``locked`` has a True entry.
    loads : tuple of 4 arrays, optional
        Dead point loads at the centroid inside the elements, at load factor
        1 (a distributed load times its quadrature weights): ``(ptr, xi,
        point_force, point_moment)`` with the points of element ``e`` at
        ``ptr[e]:ptr[e + 1]`` (int64, (n + 1,)), their position along the
        element ``xi`` (m,) from 0 (end a) to 1 (end b), force and moment
        (m, 3), global basis.
    load_factor : float
        Multiplies ``loads``.
    rate : bool
        Also return the derivative with respect to the load factor,
        condensed in the same solve (what ``condense(..., rate=)`` returns).
    parallel : bool, optional
        Use the multi-threaded loop (default: when there are at least 256
        elements and numba has more than one thread).
    out : tuple of arrays, optional
        ``(g, K, f, X)`` (and ``f_rate, Z`` with ``rate``) buffers of the
        right shapes to write into (reused across Newton iterations); the
        arrays returned are these.

    Returns
    -------
    g : ndarray, shape (n, 24)
    K : ndarray, shape (n, 12, 12)
    f : ndarray, shape (n, 12)
    X : ndarray, shape (n, 12, 13)
    f_rate, Z : ndarray, shape (n, 12)
        With ``rate``: ``rate_x - J_xy J_yy^{-1} rate_y`` and ``J_yy^{-1}
        rate_y`` (``rate`` the derivative of ``g`` by the load factor).

    Examples
    --------
    One straight element at rest: no residual, and the condensed stiffness
    of a clamped end against a tip force is ``L / EA`` axially.

    >>> import numpy as np
    >>> from skfem_reissner.beam_kernels import ElementGeometry
    >>> geom = ElementGeometry(np.ones(1), np.zeros((1, 3)), np.zeros((1, 3)))
    >>> z, q = np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]])
    >>> g, K, f, X = element_system(geom, 2.0 * np.eye(3), np.eye(3), z, q,
    ...                             np.array([[1.0, 0, 0]]), q, z, z, z, z)
    >>> float(abs(g).max()), round(float(1.0 / K[0, 6, 6]), 12)
    (0.0, 0.5)
    """
    L = np.ascontiguousarray(geometry.length, dtype=float)
    n = L.shape[0]
    v3 = (n, 3)
    args = [
        L,
        _as(geometry.curvature, v3),
        _as(geometry.chord_offset, v3),
        _as(C_N, (n, 3, 3)),
        _as(C_M, (n, 3, 3)),
        _as(r_a, v3),
        _as(q_a, (n, 4)),
        _as(r_b, v3),
        _as(q_b, (n, 4)),
        _as(strain, v3),
        _as(curvature, v3),
        _as(force, v3),
        _as(moment, v3),
    ]
    if locked is None:
        locked = np.zeros(n, dtype=np.bool_)
    locked = np.ascontiguousarray(locked, dtype=np.bool_)
    if compliance is None:
        if locked.any():
            raise ValueError("compliance is required for locked elements")
        compliance = np.zeros((n, 2))
    compliance = _as(compliance, (n, 2))
    glob = np.ascontiguousarray(geometry.strain_is_global(), dtype=np.bool_)
    if loads is None:
        loads = (np.zeros(n + 1, dtype=np.int64), np.zeros(0), np.zeros((0, 3)),
                 np.zeros((0, 3)))
    ptr, xi, pf, pm = loads
    m = xi.shape[0]
    ptr = np.ascontiguousarray(ptr, dtype=np.int64)
    if ptr.shape != (n + 1,) or ptr[0] != 0 or ptr[-1] != m:
        raise ValueError(f"loads: ptr must have {n + 1} entries from 0 to {m}")
    loads = (ptr, np.ascontiguousarray(xi, dtype=float), _as(pf, (m, 3)), _as(pm, (m, 3)))
    size = 6 if rate else 4
    if out is not None and len(out) == size and out[0].shape == (n, 24):
        bufs = out  # reused buffers: no fresh pages on every call
    else:
        bufs = (np.empty((n, 24)), np.empty((n, 12, 12)), np.empty((n, 12)),
                np.empty((n, 12, 13)))
        if rate:
            bufs += (np.empty((n, 12)), np.empty((n, 12)))
    g, K, f, X = bufs[:4]
    fr, Z = bufs[4:] if rate else (np.empty((1, 12)), np.empty((1, 12)))
    lam = float(load_factor)
    nthreads = numba.get_num_threads()
    if parallel is None:
        parallel = n >= 256 and nthreads > 1
    tail = (g, K, f, X, _COEF, _XS, _band(), glob, *loads, lam, bool(rate), fr, Z)
    try:
        run_chunks(_element_loop, n, nthreads if parallel else 1, *args, locked,
                   compliance, *tail)
    except ZeroDivisionError as err:
        # a zero pivot (the dense solve of a locked element) or a half-turn
        # closure mismatch: reported like numpy.linalg.solve of the reference
        raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
    return bufs


# ---------------------------------------------------------------------------
# the rest of a Newton iteration: gathers, sums, norms and the update, each
# one compiled pass over preallocated arrays (solver._Compiled calls them)
# ---------------------------------------------------------------------------


@njit(**_JIT)
def _gather_ends(r, q, strain, curvature, force, moment, ea, eb, L, K0, tol,
                 r_a, q_a, r_b, q_b, G, kap, N, M, locked):  # pragma: no cover - compiled
    """The element kernel's inputs from a state (component-first arrays):
    the end nodes' positions and quaternions and the element unknowns,
    element-first, and the elements whose closure map loses rank (what
    ``beam_kernels.closure_rank_loss`` computes: ``|sinc(|phi| / 2 pi)| < tol``)."""
    for e in range(ea.shape[0]):
        a, b = ea[e], eb[e]
        for i in range(3):
            r_a[e, i] = r[i, a]
            r_b[e, i] = r[i, b]
            G[e, i] = strain[i, e]
            kap[e, i] = curvature[i, e]
            N[e, i] = force[i, e]
            M[e, i] = moment[i, e]
        for i in range(4):
            q_a[e, i] = q[i, a]
            q_b[e, i] = q[i, b]
        t2 = 0.0
        for i in range(3):
            p = L[e] * (curvature[i, e] + K0[e, i])
            t2 += p * p
        y = np.pi * (np.sqrt(t2) / (2.0 * np.pi))
        if y == 0.0:
            y = np.pi * 1e-20  # numpy.sinc's substitute at 0
        locked[e] = abs(np.sin(y) / y) < tol


@njit(**_JIT)
def _scatter_rows(out, dofs, a, b, subtract):  # pragma: no cover - compiled
    """``out[dofs[e, j]] += a[e, j]`` (``- b[e, j]`` with ``subtract``) over the
    first ``dofs.shape[1]`` columns of ``a`` and ``b``, in place."""
    for e in range(dofs.shape[0]):
        for j in range(dofs.shape[1]):
            if subtract:
                out[dofs[e, j]] += a[e, j] - b[e, j]
            else:
                out[dofs[e, j]] += a[e, j]


@njit(**_JIT)
def _max_abs_at(v, best, at, i):  # pragma: no cover - compiled
    """Running largest ``|v|`` and its index; the first NaN sticks."""
    a = abs(v)
    if a > best or (np.isnan(a) and not np.isnan(best)):
        return a, i
    return best, at


@njit(**_JIT)
def _residual_norms(F, R, free, force, moment, g, L, targets, out, where):
    # pragma: no cover - compiled
    """Largest entries for the convergence test of ``solver._residual_check``.

    ``out``: external force and moment, reaction force and moment (held
    dofs), element end force and moment, free-dof force and moment
    residuals, the element force, moment, position closure (over ``L``)
    rows and the rotation closure rows, the targets' translations and
    rotations; ``where`` the index of the six residuals (node or element
    times 3 plus the component, -1 if there is none). NaN propagates.
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(where.shape[0]):
        where[i] = -1
    for k in range(6):
        out[6 + k] = -1.0
    nn = F.shape[0] // 6
    for n in range(nn):
        for c in range(6):
            d = 6 * n + c
            h = c // 3  # 0 translation, 1 rotation
            out[h], _ = _max_abs_at(F[d], out[h], 0, 0)
            out[10 + h], _ = _max_abs_at(targets[d], out[10 + h], 0, 0)
            # free dofs: the residual; held dofs: the reaction (0 in the other)
            rf = R[d] if free[d] else 0.0
            out[6 + h], where[h] = _max_abs_at(rf, out[6 + h], where[h], 3 * n + c - 3 * h)
            out[2 + h], _ = _max_abs_at(R[d] - rf, out[2 + h], 0, 0)
    ne = g.shape[0]
    for e in range(ne):
        for c in range(3):
            out[4], _ = _max_abs_at(force[c, e], out[4], 0, 0)
            out[5], _ = _max_abs_at(moment[c, e], out[5], 0, 0)
            i = 3 * e + c
            out[8], where[2] = _max_abs_at(g[e, 12 + c] / L[e], out[8], where[2], i)
            out[9], where[3] = _max_abs_at(g[e, 15 + c] / L[e], out[9], where[3], i)
            out[12], where[4] = _max_abs_at(g[e, 18 + c] / L[e], out[12], where[4], i)
            out[13], where[5] = _max_abs_at(g[e, 21 + c], out[13], where[5], i)
    for k in (6, 7, 8, 9, 12, 13):
        if out[k] < 0.0:  # noqa: PLR1730 - nothing there (a NaN stays)
            out[k] = 0.0


@njit(**_JIT)
def _update_state(r, q, strain, curvature, force, moment, dx, X, dofs, rate, dlam, coef, xs,
                  r1, q1, strain1, curvature1, force1, moment1):  # pragma: no cover - compiled
    """Recovery of the element increments and the update of ``solver.apply_increment``.

    ``dy = -(X[:, :, 12] + X[:, :, :12] dx[dofs]) - dlam rate`` (``rate``
    (n, 12) or empty), positions and element unknowns added, the
    quaternions ``exp(dtheta / 2) o q`` renormalised, into the ``*1``
    arrays. Returns the largest position and rotation increments.
    """
    nn = r.shape[1]
    dr = 0.0
    dt = 0.0
    for n in range(nn):
        for i in range(3):
            v = dx[6 * n + i]
            r1[i, n] = r[i, n] + v
            a = abs(v)
            if a > dr or np.isnan(a):
                dr = a
        t = (dx[6 * n + 3], dx[6 * n + 4], dx[6 * n + 5])
        for i in range(3):
            a = abs(t[i])
            if a > dt or np.isnan(a):
                dt = a
        x = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]
        hs = _coefficients(x, coef, xs)[1]
        p = _qmul((np.cos(0.5 * np.sqrt(x)), hs * t[0], hs * t[1], hs * t[2]),
                  (q[0, n], q[1, n], q[2, n], q[3, n]))
        s = np.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3])
        for i in range(4):
            q1[i, n] = p[i] / s
    with_rate = rate.shape[0] == dofs.shape[0] and dlam != 0.0
    for e in range(dofs.shape[0]):
        for i in range(12):
            v = X[e, i, 12]
            for j in range(12):
                v += X[e, i, j] * dx[dofs[e, j]]
            v = -v
            if with_rate:
                v -= dlam * rate[e, i]
            c = i % 3
            if i < 3:
                strain1[c, e] = strain[c, e] + v
            elif i < 6:
                curvature1[c, e] = curvature[c, e] + v
            elif i < 9:
                force1[c, e] = force[c, e] + v
            else:
                moment1[c, e] = moment[c, e] + v
    return dr, dt


@njit(**_JIT)
def _beam_residual(lam, F_dead, dofs, g, free, force, moment, L, targets, F, R, norms,
                   where):  # pragma: no cover - compiled
    """The loads, nodal residual and convergence norms of a model of beams alone
    (dead loads) after the element loop, in one call: ``F = lam F_dead``, ``R =
    sum g - F`` (``solver._Compiled.nodal_residual``) and the norms of
    ``_residual_check``, the same passes in the same order (so the same numbers
    to the bit). The element kernel is called apart: compiled into a caller,
    numba would optimise its code once more (seconds of a first run)."""
    for i in range(F.shape[0]):
        F[i] = lam * F_dead[i]
        R[i] = -F[i]
    _scatter_rows(R, dofs, g, g, False)
    _residual_norms(F, R, free, force, moment, g, L, targets, norms, where)


@njit(**_JIT)
def _beam_rhs(R, g, f, dofs, fd, rhs, xt):  # pragma: no cover - compiled
    """The right-hand side of ``solver._increment`` without prescribed increments
    (``-R + sum (g - f)``) and its free rows into ``xt[0]``."""
    for i in range(R.shape[0]):
        rhs[i] = -R[i]
    _scatter_rows(rhs, dofs, g, f, True)
    for i in range(fd.shape[0]):
        xt[0, i] = rhs[fd[i]]


@njit(**_JIT)
def _beam_update(xt, fd, dx, r, q, strain, curvature, force, moment, X, dofs, rate, coef, xs,
                 r1, q1, strain1, curvature1, force1, moment1):  # pragma: no cover - compiled
    """After the band sweep: whether its solution ``xt[0]`` (free rows) is finite
    and, if so, the update of ``solver._recover`` with ``dx`` (zero at the held
    dofs). Returns ``(finite, dr, dt)``."""
    for i in range(fd.shape[0]):
        if not np.isfinite(xt[0, i]):
            return False, 0.0, 0.0
    for i in range(dx.shape[0]):
        dx[i] = 0.0
    for i in range(fd.shape[0]):
        dx[fd[i]] = xt[0, i]
    dr, dt = _update_state(r, q, strain, curvature, force, moment, dx, X, dofs, rate, 0.0,
                           coef, xs, r1, q1, strain1, curvature1, force1, moment1)
    return True, dr, dt


@njit(inline="always", **_JIT)
def _scan_runs(le, m, rs, rd):  # pragma: no cover - compiled
    """Node blocks of ``le`` (rows ``6 b`` to ``6 b + 5``) that are runs of six
    consecutive free rows: ``rd[b]`` 1 (ascending from ``rs[b]``), -1
    (descending, lowest row ``rs[b]``) or 0 (not a run). Returns the number of
    blocks (0 when ``m`` is not a multiple of 6)."""
    nb = m // 6 if m % 6 == 0 else 0
    for b in range(nb):
        r0 = le[6 * b]
        up = r0 >= 0
        down = r0 >= 0
        for i in range(1, 6):
            v = le[6 * b + i]
            if v != r0 + i:
                up = False
            if v != r0 - i:
                down = False
        if up:
            rs[b] = r0
            rd[b] = 1
        elif down:
            rs[b] = r0 - 5
            rd[b] = -1
        else:
            rd[b] = 0
    return nb


@njit(inline="always", **_JIT)
def _add_column(out, base, blk, j, le, rs, rd, nb, m):  # pragma: no cover - compiled
    """``out[base + le[i]] += blk[j, i]`` for the free rows ``le[i] >= 0``, the
    node blocks found by :func:`_scan_runs` as contiguous runs."""
    for b in range(nb):
        s = base + rs[b]
        if rd[b] == 1:
            for i in range(6):
                out[s + i] += blk[j, 6 * b + i]
        elif rd[b] == -1:
            for i in range(6):
                out[s + i] += blk[j, 6 * b + 5 - i]
        else:
            for i in range(6 * b, 6 * b + 6):
                ri = le[i]
                if ri >= 0:
                    out[base + ri] += blk[j, i]
    for i in range(6 * nb, m):
        ri = le[i]
        if ri >= 0:
            out[base + ri] += blk[j, i]


@njit(**_JIT)
def _form_block(L, R, kind, DL, blk):  # pragma: no cover - compiled
    """``blk[j, i] = (left^T right)[i, j]`` (columns contiguous) of one element.

    ``kind`` 1: ``R`` is ``right``; 2: ``R`` holds the 3 x 3 middle of each
    point (``right = middle left``, formed into ``DL``). The usual size, two
    points of two layers (6 rows, 24 columns), has its own loops of fixed
    length, which the compiler unrolls and vectorises.
    """
    nr, m = L.shape
    if kind == 2:
        for r in range(nr):
            p = (r // 3) * 3
            d0, d1, d2 = R[r, 0], R[r, 1], R[r, 2]
            dl = DL[r]
            l0, l1, l2 = L[p], L[p + 1], L[p + 2]
            for j in range(m):
                dl[j] = d0 * l0[j] + d1 * l1[j] + d2 * l2[j]
        RR = DL
    else:
        RR = R
    if nr == 6 and m == 24:
        for j in range(24):
            for i in range(24):
                acc = 0.0
                for r in range(6):
                    acc += L[r, i] * RR[r, j]
                blk[j, i] = acc
    else:  # three rows (one point) at a time: a column is stored once per point
        for j in range(m):
            b = blk[j]
            for i in range(m):
                b[i] = 0.0
            for r in range(0, nr, 3):
                w0, w1, w2 = RR[r, j], RR[r + 1, j], RR[r + 2, j]
                l0, l1, l2 = L[r], L[r + 1], L[r + 2]
                for i in range(m):
                    b[i] += l0[i] * w0 + l1[i] * w1 + l2[i] * w2


@njit(**_JIT)
def _band_chunk(sched_g, sched_e, sched_first, sched_last, locs, mats, kinds, lefts, rights,
                mmax, k, ldab, out, c0, c1):  # pragma: no cover - compiled
    """Zero and sum the columns ``[c0, c1)`` of the band (see :func:`band_assemble`)."""
    blk = np.empty((mmax, mmax))  # the element matrix, by columns
    rmax = 3
    for a in lefts:
        rmax = max(rmax, a.shape[1])
    DL = np.empty((rmax, mmax))  # right = middle left of a block of kind 2
    rs = np.empty(mmax // 6 + 1, dtype=np.int64)
    rd = np.empty(mmax // 6 + 1, dtype=np.int64)
    t0 = np.searchsorted(sched_first, c0 - k)
    t1 = np.searchsorted(sched_first, c1)
    done = c0  # columns [c0, done) are zeroed (and may hold sums)
    for t in range(t0, t1):
        last = min(sched_last[t], c1 - 1)
        if last >= done:
            for s in range(done * ldab, (last + 1) * ldab):
                out[s] = 0.0
            done = last + 1
        g = sched_g[t]
        e = sched_e[t]
        le = locs[g][e]
        m = le.shape[0]
        nb = _scan_runs(le, m, rs, rd)
        kind = kinds[g]
        factored = kind != 0
        ef = e if factored else 0  # the other kind's array is a placeholder
        src = mats[g][e - ef]
        if factored:  # the block, formed here (in cache)
            _form_block(lefts[g][ef], rights[g][ef], kind, DL, blk)
        for j in range(m):
            cj = le[j]
            if cj < c0 or cj >= c1:
                continue
            if not factored:
                for i in range(m):
                    blk[j, i] = src[i, j]
            _add_column(out, cj * ldab + 2 * k - cj, blk, j, le, rs, rd, nb, m)
    for s in range(done * ldab, c1 * ldab):
        out[s] = 0.0


def band_assemble(schedule: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                  locs: tuple, mats: tuple, k: int, ldab: int, out: np.ndarray,
                  parallel: bool | None = None, factors: tuple | None = None) -> np.ndarray:
    """Zero LAPACK band storage and sum element matrices into it, in one sweep.

    Entry ``(i, j)`` of element ``e`` of group ``g`` goes to the free-dof
    row ``locs[g][e, i]`` and column ``locs[g][e, j]`` (skipped when either is
    negative, a constrained dof), i.e. to ``out[c * ldab + 2 k + r - c]`` of
    the flat Fortran-ordered storage ``(ldab, nfree)``, ``r, c`` the free
    indices. The elements are visited in the order of ``schedule`` =
    ``(group, element, first free column, last free column)`` sorted by first
    free column (no element may span more than ``k`` columns); the columns
    are zeroed just before the first element that reaches them, so the part
    of the band being summed stays in cache. With ``parallel`` the columns are
    split in one range per thread, each summed by its own thread.

    Parameters
    ----------
    schedule : tuple of four int64 arrays of the same length
    locs : tuple of int64 arrays, shapes (n_g, m_g)
    mats : tuple of float arrays, shapes (n_g, m_g, m_g), C-contiguous
    k : int
        Half-bandwidth.
    ldab : int
        Leading dimension of the band storage (``3 k + 1`` for ``dgbsv``).
    out : ndarray, shape (ldab * nfree + ...,)
        Overwritten (its first ``ldab * nfree`` entries).
    parallel : bool, optional
        Default: with more than one numba thread and at least 2000 columns.
    factors : tuple, optional
        Per group ``None``, ``(left, right)``, float arrays of shape
        ``(n_g, r, m_g)``: the matrices of that group are ``left[e]^T
        right[e]``, formed during the sweep (its entry of ``mats`` is then
        not read); or ``(left, None, middle)``, ``middle`` of shape ``(n_g, r
        // 3, 3, 3)``: ``right`` is ``middle`` (block diagonal) times
        ``left``, formed in the sweep too.

    Returns
    -------
    ndarray
        ``out``.

    Examples
    --------
    >>> import numpy as np
    >>> loc = np.array([[0, 1]])
    >>> sched = (np.array([0]), np.array([0]), np.array([0]), np.array([1]))
    >>> band = band_assemble(sched, (loc,), (np.array([[[2.0, -1.0], [-3.0, 4.0]]]),), 1, 4,
    ...                      np.full(8, np.nan))
    >>> band.reshape(2, 4).T.tolist()  # rows 2k + i - j: (1, 0) below, (0, 1) above
    [[0.0, 0.0], [0.0, -1.0], [2.0, 4.0], [-3.0, 0.0]]
    """
    nfree = out.size // ldab
    factors = (None,) * len(mats) if factors is None else tuple(factors)
    kinds, lefts, rights, mats = _split_factors(mats, factors)
    mmax = max([loc.shape[1] for loc in locs] + [1])
    nthreads = numba.get_num_threads()
    if parallel is None:
        parallel = nthreads > 1 and nfree >= 2000
    # chunk c owns the columns [c0, c1): it visits the elements that reach them
    # (first column >= c0 - k, as no element spans more than k columns) and
    # adds only the entries of its own columns, so the chunks never write to
    # the same place
    run_chunks(_band_chunk, nfree, nthreads if parallel else 1, *schedule, locs, mats, kinds,
               lefts, rights, mmax, k, ldab, out)
    return out


@njit(**_JIT)
def _add_at(out, dofs, values):  # pragma: no cover - compiled
    for e in range(dofs.shape[0]):
        for i in range(dofs.shape[1]):
            out[dofs[e, i]] += values[e, i]


@njit(**_JIT)
def _add_at_two(out_a, out_b, dofs, values_a, values_b):  # pragma: no cover - compiled
    for e in range(dofs.shape[0]):
        for i in range(dofs.shape[1]):
            d = dofs[e, i]
            out_a[d] += values_a[e, i]
            out_b[d] += values_b[e, i]


def add_at(out: np.ndarray, dofs: np.ndarray, values: np.ndarray,
           check: bool = True) -> np.ndarray:
    """``out[dofs] += values`` with repeated indices summed, in place.

    What ``numpy.add.at(out, dofs, values)`` does, as one compiled pass (no
    temporary of the size of ``out``, unlike ``numpy.bincount``).

    Parameters
    ----------
    out : ndarray of float64, shape (n,)
    dofs : ndarray of int, shape (m, d)
        Indices into ``out``, all in ``[0, n)``.
    values : ndarray of float, shape (m, d)
    check : bool
        Check that ``dofs`` lie in range (a pass over them); callers with
        indices known to be valid skip it (the shapes are always checked).

    Returns
    -------
    ndarray
        ``out``.

    Examples
    --------
    >>> import numpy as np
    >>> add_at(np.zeros(3), np.array([[0, 2], [0, 1]]), np.array([[1.0, 2.0], [3.0, 4.0]]))
    array([4., 4., 2.])
    """
    dofs = np.asarray(dofs)
    values = np.asarray(values, dtype=float)
    if dofs.shape != values.shape or dofs.ndim != 2:
        raise ValueError(f"dofs {dofs.shape} and values {values.shape} must be equal 2-D shapes")
    if not (out.dtype == np.float64 and out.ndim == 1):
        raise ValueError("out must be a 1-D float64 array")
    if check and dofs.size and (dofs.min() < 0 or dofs.max() >= out.shape[0]):
        raise IndexError("dofs out of range")
    _add_at(out, np.ascontiguousarray(dofs, dtype=np.int64), np.ascontiguousarray(values))
    return out


def add_at_two(out_a: np.ndarray, out_b: np.ndarray, dofs: np.ndarray, values_a: np.ndarray,
               values_b: np.ndarray) -> None:
    """``out_a[dofs] += values_a`` and ``out_b[dofs] += values_b`` in one pass
    (see :func:`add_at`; ``dofs`` are not checked).

    Examples
    --------
    >>> import numpy as np
    >>> a, b = np.zeros(2), np.zeros(2)
    >>> add_at_two(a, b, np.array([[0, 1], [1, 1]]), np.ones((2, 2)), np.full((2, 2), 2.0))
    >>> a.tolist(), b.tolist()
    ([1.0, 3.0], [2.0, 6.0])
    """
    for out in (out_a, out_b):
        if not (out.dtype == np.float64 and out.ndim == 1):
            raise ValueError("out_a and out_b must be 1-D float64 arrays")
    dofs = np.ascontiguousarray(dofs, dtype=np.int64)
    va = np.ascontiguousarray(values_a, dtype=float)
    vb = np.ascontiguousarray(values_b, dtype=float)
    if not (dofs.ndim == 2 and va.shape == dofs.shape == vb.shape):
        raise ValueError(f"dofs {dofs.shape}, values {va.shape} and {vb.shape} must be "
                         "equal 2-D shapes")
    _add_at_two(out_a, out_b, dofs, va, vb)


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _band_lu_substitute(k, ku, a, n, ldab, x, ipiv):  # pragma: no cover - compiled
    """Forward and back substitution with the factors of :func:`_band_lu_solve`.

    ``ku`` is the upper bandwidth of ``U`` (``k`` without row interchanges,
    up to ``2 k`` with them).
    """
    kv = 2 * k
    # without row interchanges (ku == k) the fill-in rows of the storage are
    # zero, so the loops may run over whole 4-wide vectors past the band: the
    # extra entries are zeros of the storage and leave x unchanged
    kpad = min(-(-k // 4) * 4, k + 1) if ku == k else k
    for j in range(n):
        km = min(k, n - 1 - j)
        if km == k and j + 1 + kpad <= n:
            km = kpad
        p = ipiv[j]
        if p != j:
            t = x[p]
            x[p] = x[j]
            x[j] = t
        xj = x[j]
        cj = j * ldab + kv + 1
        lcol = a[cj : cj + km]
        xs = x[j + 1 : j + 1 + km]
        for i in range(km):
            xs[i] -= lcol[i] * xj
    kb = kpad if ku == k else ku
    for j in range(n - 1, -1, -1):
        cj = j * ldab + kv
        xj = x[j] / a[cj]
        x[j] = xj
        i0 = j - kb if j >= kb else max(0, j - ku)
        ucol = a[cj + i0 - j : cj]
        xs = x[i0:j]
        for i in range(j - i0):
            xs[i] -= ucol[i] * xj


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _band_lu_solve(k, a, n, ldab, b, ipiv, tau):  # pragma: no cover - compiled
    """LU with partial pivoting of flat LAPACK band storage, then the solves.

    The algorithm of LAPACK's ``dgbtf2`` (row interchanges applied to the
    columns right of the pivot only, the multipliers of each column kept as
    computed) and ``dgbtrs``; ``a`` is the Fortran-ordered ``(ldab, n)``
    storage, ``kl = ku = k``, flattened; ``b`` (nrhs, n) holds one
    right-hand side per row and is overwritten by the solutions.

    Threshold partial pivoting: the diagonal stays the pivot unless it is
    smaller than ``tau`` times the largest entry below it (``tau = 1`` is
    LAPACK's partial pivoting). Every interchange widens ``U`` and the
    update; stiffness matrices rarely need one, and ``tau = 0.1`` (the
    default of sparse LU codes such as UMFPACK) bounds the growth of each
    step by ``1 + 1/tau``. Returns ``(info, ku)``: ``info`` 0, or ``j + 1``
    for an exactly zero column ``j``; ``ku`` the upper bandwidth of ``U``.
    The multipliers of each column go to an internal copy padded with zeros
    to whole vectors.
    The inner loops run over slices of distinct arrays without branches, so
    they vectorise.
    """
    kv = 2 * k
    ju = 0
    ku = 0  # upper bandwidth of U so far
    kpad = min(-(-k // 4) * 4, k + 1)  # k rounded up to whole 4-wide vectors
    lw = np.zeros(max(kpad, 1))
    for j in range(n):
        km = min(k, n - 1 - j)
        cj = j * ldab + kv
        p = 0
        big = abs(a[cj])
        for i in range(1, km + 1):
            v = abs(a[cj + i])
            if v > big:
                big = v
                p = i
        if big == 0.0:
            return j + 1, ku
        if p != 0 and abs(a[cj]) >= tau * big:
            p = 0  # threshold pivoting: keep the diagonal while it is not too small
        ipiv[j] = j + p
        ju = max(ju, min(j + k + p, n - 1))
        ku = max(ku, ju - j)
        if p != 0:
            for c in range(j, ju + 1):
                s0 = c * ldab + kv + j - c
                t = a[s0 + p]
                a[s0 + p] = a[s0]
                a[s0] = t
        inv = 1.0 / a[cj]
        for i in range(km):
            x = a[cj + 1 + i] * inv
            a[cj + 1 + i] = x
            lw[i] = x
        # rank-1 update of the columns right of the pivot (a slice of each
        # column against the multipliers copied to lw: no aliasing, so the
        # loop vectorises). Away from the last columns the update runs over
        # kpad rows: the multipliers past km are zero and the rows they meet
        # lie inside each column's storage, so they are unchanged
        kr = kpad if km == k else km
        for c in range(j + 1, ju + 1):
            s0 = c * ldab + kv + j - c + 1
            u = a[s0 - 1]
            col = a[s0 : s0 + kr]
            for i in range(kr):
                col[i] -= lw[i] * u
    for r in range(b.shape[0]):
        _band_lu_substitute(k, ku, a, n, ldab, b[r], ipiv)
    return 0, ku


def band_lu_solve(ab: np.ndarray, k: int, b: np.ndarray,
                  tau: float = 0.1) -> tuple[np.ndarray, int]:
    """Solve ``A x = b`` for a band matrix in LAPACK ``dgbsv`` storage, in place.

    The storage of ``scipy.linalg.lapack.dgbsv(k, k, ab, b)``: ``ab`` is
    ``(3 k + 1, n)``, Fortran-ordered, entry ``(i, j)`` at ``ab[2 k + i -
    j, j]``, the first ``k`` rows zero (fill-in space). LU with threshold
    partial pivoting (``tau = 1``: exactly LAPACK's pivoting, and the same
    results to round-off): a row interchange only where the diagonal is
    below ``tau`` times the largest entry under it. Interchanges double the
    bandwidth of ``U`` where they happen; bonded layers, whose penalty-like
    couplings make LAPACK swap almost every other row, factorise without any
    at ``tau = 0.1`` (backward error at round-off) in about half the time.
    Compiled, the LU and the triangular solves are also faster than LAPACK's
    unblocked band code at these half-bandwidths (LAPACK blocks the banded LU
    only beyond a half-bandwidth of 32).

    Parameters
    ----------
    ab : ndarray, shape (3 k + 1, n), Fortran-ordered
        Overwritten by the LU factors.
    k : int
        Half-bandwidth (``kl = ku = k``).
    b : ndarray, shape (n,) or (n, nrhs)
        Right-hand sides (not modified).
    tau : float
        Pivoting threshold in (0, 1].

    Returns
    -------
    x : ndarray, the shape of ``b``
    info : int
        0, or ``j + 1`` if the pivot of column ``j`` is exactly zero (``x``
        is then undefined).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[4.0, 1.0, 0.0], [2.0, 5.0, 1.0], [0.0, 3.0, 6.0]])
    >>> ab = np.zeros((4, 3), order="F")
    >>> for i in range(3):
    ...     for j in range(max(0, i - 1), min(3, i + 2)):
    ...         ab[2 + i - j, j] = A[i, j]
    >>> x, info = band_lu_solve(ab, 1, np.array([1.0, 2.0, 3.0]))
    >>> info, np.allclose(A @ x, [1.0, 2.0, 3.0])
    (0, True)
    """
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1], got {tau}")
    if not ab.flags.f_contiguous or ab.dtype != np.float64 or ab.shape[0] != 3 * k + 1:
        raise ValueError("ab must be a Fortran-ordered float64 array of 3 k + 1 rows")
    n = ab.shape[1]
    b = np.asarray(b, dtype=float)
    if b.shape[0] != n or b.ndim not in (1, 2):
        raise ValueError(f"b must have shape ({n},) or ({n}, nrhs), got {b.shape}")
    xt = np.array(b.reshape(n, -1).T, order="C")  # one right-hand side per row
    flat = ab.reshape(-1, order="F")  # a view (Fortran order)
    info, _ = _band_lu_solve(int(k), flat, n, 3 * k + 1, xt, np.empty(n, dtype=np.int64),
                             float(tau))
    return xt.T.reshape(b.shape), int(info)


# ---------------------------------------------------------------------------
# banded solve with the assembly in the elimination sweep
# ---------------------------------------------------------------------------


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _sweep_factor(sched_g, sched_e, sched_first, sched_last, locs, mats, kinds, lefts, rights,
                  mmax, k, nsteps, nlim, own_ss, b, tau, W, nw, U, uptr, uext, env,
                  g0, absorbs, absorb):  # pragma: no cover - compiled
    """Assemble, factorise and forward-substitute the first ``nsteps`` columns.

    The matrix is that of rows and columns ``[0, nlim)`` of the elements (in
    the index space of ``locs``; entries of other rows or columns are skipped,
    and with ``own_ss`` False so are those whose row and column both lie in
    ``[nsteps, nlim)``, the separator). Columns live in a ring ``W`` of ``nw``
    (a power of two, at least ``2 k + 2``) band columns of ``3 k + 1`` rows
    (LAPACK layout): an element is summed into it when the sweep comes within
    ``k + 1`` columns of its first one, a column is eliminated (threshold partial pivoting over the
    rows below ``nsteps``, the algorithm of ``_band_lu_solve``) and the
    right-hand sides ``b`` (nrhs, nlim) are forward-substituted with its
    multipliers, which are then dropped; its ``U`` part goes to ``U`` (column
    ``j`` at ``U[uptr[j]:uptr[j + 1]]``, diagonal last, ``uext[j]`` rows of
    ``U`` above it). The separator columns stay in ``W``.

    Returns 0, ``j + 1`` for an exactly zero pivot in column ``j``, or
    ``-(j + 1)`` when the pivot of column ``j`` would be a separator row: the
    sweep then stops before column ``j`` (the ring holds columns ``j`` to
    ``nlim - 1``, all elements summed; ``W`` needs ``nw >= nlim - j``).

    ``env[j]`` (non-decreasing, ``j <= env[j] <= j + k``) bounds the rows of
    column ``j`` and the columns of row ``j`` (the structure is symmetric):
    rows below ``env[j]`` of column ``j`` stay zero through the elimination
    (they meet no earlier pivot row), so column ``j`` is eliminated over rows
    ``j + 1 .. env[j]`` only, and the columns each pivot row updates end at
    its extent, tracked per row (``rx``: the extent of a row grows to that of
    each pivot row that updates it, and moves with it in an interchange).
    In a band of blocks (the unknowns of the nodes coupled to the next node)
    this skips the zero corners of the band, about a third of the work.

    A factored group ``g`` with ``absorbs[g]`` takes in matrices of the
    (dense) group ``g0``: ``absorb[g][e, s] >= 0`` is an element of ``g0``
    whose dofs are those of slot ``s`` (``m0`` columns from ``s m0``) of
    element ``e`` of ``g``; it is added to that block once formed, and the
    schedule holds no entry of its own for it (one sum into the band instead
    of two).
    """
    kv = 2 * k
    ldw = 3 * k + 1
    mask = nw - 1
    kpad = min(-(-k // 4) * 4, k + 1)  # k rounded up to whole 4-wide vectors
    lw = np.zeros(max(kpad, 1))  # multipliers of column j (zeros past k)
    lw1 = np.zeros(max(kpad, 1))  # of column j + 1
    lws = np.zeros(max(kpad, 1))  # of column j, shifted one row
    blk = np.empty((mmax, mmax))  # the element matrix, by columns
    rmax = 3
    for a in lefts:
        rmax = max(rmax, a.shape[1])
    DL = np.empty((rmax, mmax))  # right = middle left of a block of kind 2
    rs = np.empty(mmax // 6 + 1, dtype=np.int64)
    rd = np.empty(mmax // 6 + 1, dtype=np.int64)
    rx = np.empty(nw, dtype=np.int64)  # extent (last column) of the open rows
    rnext = 0  # the next row to open
    nrhs = b.shape[0]
    for i in range(nw * ldw):
        W[i] = 0.0
    for i in range(nlim):
        uext[i] = 0  # separator columns the sweep does not reach have no U rows
    nt = sched_g.shape[0]
    t = 0
    ju = -1
    uptr[0] = 0
    j = 0
    stop = False
    ret = 0
    while True:
        # sum the elements whose first column is within k of column j: then
        # rows and columns j .. j + k are complete when column j is eliminated
        # (when the sweep stops, all the others: the separator is complete)
        lim = nlim - 1 if stop else j + k + 1  # (also column j + 1's)
        while t < nt and sched_first[t] <= lim:
            g = sched_g[t]
            e = sched_e[t]
            le = locs[g][e]
            m = le.shape[0]
            last = sched_last[t]
            plain = last < nsteps or (own_ss and last < nlim)  # no entry to skip
            nb = _scan_runs(le, m, rs, rd)
            kind = kinds[g]
            factored = kind != 0
            ef = e if factored else 0  # the other kind's array is a placeholder
            src = mats[g][e - ef]
            if factored:  # the block, formed here (in cache)
                _form_block(lefts[g][ef], rights[g][ef], kind, DL, blk)
                if absorbs[g]:  # with the element blocks it takes in
                    ab = absorb[g]
                    m0 = mats[g0].shape[1]
                    for sl in range(ab.shape[1]):
                        ea = ab[e, sl]
                        if ea >= 0:
                            K0 = mats[g0][ea]
                            o = sl * m0
                            for jj in range(m0):
                                bj = blk[o + jj]
                                for i in range(m0):
                                    bj[o + i] += K0[i, jj]
            for jj in range(m):
                c = le[jj]
                if c < 0 or c >= nlim:
                    continue
                if not factored:
                    for i in range(m):
                        blk[jj, i] = src[i, jj]
                base = (c & mask) * ldw + kv - c
                if plain:
                    _add_column(W, base, blk, jj, le, rs, rd, nb, m)
                else:
                    for i in range(m):
                        ri = le[i]
                        if ri < 0 or ri >= nlim or (not own_ss and ri >= nsteps
                                                    and c >= nsteps):
                            continue
                        W[base + ri] += blk[jj, i]
            t += 1
        if stop:
            break
        if j == nsteps:
            stop = True
            continue
        while rnext <= min(j + k + 1, nlim - 1):
            rx[rnext & mask] = env[rnext]
            rnext += 1
        km = min(env[j] - j, nlim - 1 - j)  # rows below the diagonal
        kp = min(km, nsteps - 1 - j)  # of which pivot candidates
        sj = (j & mask) * ldw
        cj = sj + kv
        p = 0
        big = abs(W[cj])
        for i in range(1, kp + 1):
            v = abs(W[cj + i])
            if v > big:
                big = v
                p = i
        if kp < km:
            full = big
            for i in range(kp + 1, km + 1):
                full = max(full, abs(W[cj + i]))
            if big < tau * full or big == 0.0:
                # the pivot should come from the separator: stop here, the
                # columns j .. nlim - 1 are left to the dense separator solve
                ret = -(j + 1)
                stop = True
                continue
        if big == 0.0:
            return j + 1
        if p != 0 and abs(W[cj]) >= tau * big:
            p = 0  # threshold pivoting: keep the diagonal while it is not too small
        e0 = rx[j & mask]
        if p != 0:
            ep = rx[(j + p) & mask]
            rx[(j + p) & mask] = e0
            rx[j & mask] = ep
            jn = min(max(e0, ep), nlim - 1)  # the columns both rows reach
            e0 = ep
        else:
            jn = min(e0, nlim - 1)
        e0 = min(e0, nlim - 1)  # the extent of pivot row j
        if jn > ju:
            for c in range(max(ju + 1, j), jn + 1):
                uext[c] = c - j  # rows j .. c - 1 of column c belong to U
            ju = jn
        if p != 0:
            for c in range(j, jn + 1):
                s0 = (c & mask) * ldw + kv + j - c
                tt = W[s0 + p]
                W[s0 + p] = W[s0]
                W[s0] = tt
            for r in range(nrhs):
                tt = b[r, j + p]
                b[r, j + p] = b[r, j]
                b[r, j] = tt
        # rows updated by column j: j + 1 .. j + kr (whole 4-wide vectors where
        # the slots have room; the multipliers past km are zero)
        kr = min(-(-km // 4) * 4, kpad)
        if j + kr > nlim - 1:
            kr = km
        inv = 1.0 / W[cj]
        for i in range(km):
            lw[i] = W[cj + 1 + i] * inv
        for i in range(km, kr):
            lw[i] = 0.0
        for r in range(nrhs):
            bj = b[r, j]
            bs = b[r, j + 1 : j + 1 + km]
            for i in range(km):
                bs[i] -= lw[i] * bj
        for i in range(j + 1, j + km + 1):  # the rows pivot row j updates
            rx[i & mask] = max(rx[i & mask], e0)
        # away from the ends and the separator, columns j and j + 1 are
        # eliminated together (one pass over the columns they update, with
        # both multiplier vectors), unless column j + 1 wants a row interchange
        km1 = min(env[j + 1] - j - 1, nlim - 2 - j) if j + 1 < nlim else 0
        paired = km >= 1 and km1 >= 1 and j + 1 + km1 <= nsteps - 1
        two = paired  # column j + 1 is then updated by column j first
        if two:
            s0 = ((j + 1) & mask) * ldw + kv
            u = W[s0 - 1]
            wc = W[s0 : s0 + kr]
            for i in range(kr):
                wc[i] -= lw[i] * u  # column j + 1 by column j
            c1 = s0  # its diagonal
            big1 = abs(W[c1])
            p1 = 0
            for i in range(1, km1 + 1):
                v = abs(W[c1 + i])
                if v > big1:
                    big1 = v
                    p1 = i
            if big1 == 0.0 or (p1 != 0 and abs(W[c1]) < tau * big1):
                two = False  # column j + 1 takes the general step (after this one)
        ndone = 1
        if not two:
            # rank-1 update of the columns row j reaches
            for c in range(j + 2 if paired else j + 1, e0 + 1):
                s0 = (c & mask) * ldw + kv + j - c + 1
                u = W[s0 - 1]
                wc = W[s0 : s0 + kr]
                for i in range(kr):
                    wc[i] -= lw[i] * u
        else:
            ndone = 2
            kr1 = min(-(-km1 // 4) * 4, kpad)  # rows j + 2 .. j + 1 + kr1
            inv = 1.0 / W[c1]
            for i in range(km1):
                lw1[i] = W[c1 + 1 + i] * inv
            for i in range(km1, kr1):
                lw1[i] = 0.0
            for r in range(nrhs):
                bj = b[r, j + 1]
                bs = b[r, j + 2 : j + 2 + km1]
                for i in range(km1):
                    bs[i] -= lw1[i] * bj
            e1 = min(max(rx[(j + 1) & mask], e0), nlim - 1)  # row j + 1, updated by row j
            if e1 > ju:
                for c in range(ju + 1, e1 + 1):
                    uext[c] = c - j - 1
                ju = e1
            for i in range(j + 2, j + km1 + 2):  # the rows pivot row j + 1 updates
                rx[i & mask] = max(rx[i & mask], e1)
            l00 = lw[0]
            for i in range(kr1):  # column j's multipliers on the rows j + 2 ..
                lws[i] = lw[i + 1] if i + 1 < km else 0.0
            for c in range(j + 2, e1 + 1):
                s0 = (c & mask) * ldw + kv + j - c  # row j of column c
                u0 = W[s0]
                u1 = W[s0 + 1] - l00 * u0
                W[s0 + 1] = u1
                wc = W[s0 + 2 : s0 + 2 + kr1]
                for i in range(kr1):
                    wc[i] -= lws[i] * u0 + lw1[i] * u1
        for jc in range(j, j + ndone):
            # column jc of U is final: kept with at least kpad rows above the
            # diagonal (zeros past uext[jc]) so the back substitution runs
            # over whole vectors
            ext = min(jc, max(uext[jc], kpad))
            u0 = uptr[jc]
            sc = (jc & mask) * ldw
            uc = U[u0 : u0 + ext + 1]
            wc = W[sc + kv - ext : sc + kv + 1]
            for i in range(ext + 1):
                uc[i] = wc[i]
            uptr[jc + 1] = u0 + ext + 1
            wz = W[sc : sc + ldw]
            for i in range(ldw):
                wz[i] = 0.0
        j += ndone
    return ret


@njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")
def _sweep_back(k, nsteps, nlim, b, W, nw, U, uptr, uext):  # pragma: no cover - compiled
    """Back substitution after :func:`_sweep_factor`, the separator unknowns
    (``b[:, nsteps:nlim]``) already solved."""
    kv = 2 * k
    ldw = 3 * k + 1
    mask = nw - 1
    nrhs = b.shape[0]
    for c in range(nlim - 1, nsteps - 1, -1):  # the U rows of the separator columns
        r0 = max(0, c - uext[c])
        base = (c & mask) * ldw + kv - c
        for r in range(nrhs):
            xc = b[r, c]
            for i in range(r0, nsteps):
                b[r, i] -= W[base + i] * xc
    for j in range(nsteps - 1, -1, -1):
        u0 = uptr[j]
        ext = uptr[j + 1] - u0 - 1
        uc = U[u0 : u0 + ext]
        d = U[u0 + ext]
        for r in range(nrhs):
            xj = b[r, j] / d
            b[r, j] = xj
            xs = b[r, j - ext : j]
            for i in range(ext):
                xs[i] -= uc[i] * xj


def _absorb_arguments(absorb: tuple | None, locs: tuple, kinds: np.ndarray):
    """``(g0, absorbs, arrays)`` of the kernels for ``absorb`` of
    :func:`band_sweep_solve` (checked), or the arguments that absorb nothing."""
    none = np.full((1, 1), -1, dtype=np.int64)
    if absorb is None:
        return 0, np.zeros(len(locs), dtype=np.bool_), tuple(none for _ in locs)
    g0, arrays = absorb
    g0 = int(g0)
    if not (0 <= g0 < len(locs)) or kinds[g0] != 0 or len(arrays) != len(locs):
        raise ValueError("absorb needs a dense group g0 and one entry per group")
    m0 = locs[g0].shape[1]
    flags, out = [], []
    for g, a in enumerate(arrays):
        if a is None:
            flags.append(False)
            out.append(none)
            continue
        a = np.ascontiguousarray(a, dtype=np.int64)
        nel, m = locs[g].shape
        if kinds[g] == 0 or a.shape != (nel, m // m0) or m % m0 or a.max(initial=-1) >= \
                locs[g0].shape[0]:
            raise ValueError(f"absorb of group {g}: a factored group and an array of "
                             f"shape ({nel}, {m // max(m0, 1)}) of elements of group {g0}")
        flags.append(True)
        out.append(a)
    return g0, np.array(flags, dtype=np.bool_), tuple(out)


def _envelope(schedule: tuple, n: int, work: dict, name: str) -> np.ndarray:
    """``env[j]``: the last row reached by an element with a column at or
    before ``j`` (at least ``j``, non-decreasing): a bound on the rows of
    column ``j`` and the columns of row ``j`` of the matrix (kept in ``work``
    for the same schedule arrays)."""
    first, last = schedule[2], schedule[3]
    kept = work.get(name)
    if kept is not None and kept[0] is first and kept[1] is last and kept[2].shape == (n,):
        return kept[2]
    env = np.arange(n, dtype=np.int64)
    if first.size:
        reach = np.maximum.accumulate(np.asarray(last, dtype=np.int64))
        idx = np.searchsorted(first, np.arange(n), side="right") - 1
        has = idx >= 0
        env[has] = np.maximum(env[has], reach[idx[has]])
    env = np.minimum(env, n - 1)
    work[name] = (first, last, env)
    return env


def _factor_right(fac: tuple) -> np.ndarray:
    """``right`` of a factor tuple ``(left, right)`` or ``(left, None, middle)``."""
    if len(fac) > 2 and fac[2] is not None:
        left = np.asarray(fac[0], dtype=float)
        n, r, m = left.shape
        return np.einsum("npij,npjm->npim", fac[2],
                         left.reshape(n, r // 3, 3, m)).reshape(n, r, m)
    return fac[1]


def _split_factors(mats: tuple, factors: tuple | None):
    """Arguments of the band kernels: ``(kinds, lefts, rights, mats)``.

    Kind 1 is ``(left, right)``, kind 2 ``(left, None, middle)`` with the
    middles ``(n, r // 3, 3, 3)`` passed as ``(n, r, 3)`` in ``rights``; the
    factors of kind 1 are padded with zero rows to a multiple of three (the
    kernels form three rows at a time).
    """
    factors = (None,) * len(mats) if factors is None else tuple(factors)
    dummy = np.zeros((1, 3, 3))
    kinds, lefts, rights = [], [], []
    for f in factors:
        if f is None:
            kinds.append(0)
            lefts.append(dummy)
            rights.append(dummy)
            continue
        left = np.ascontiguousarray(f[0], dtype=float)
        if len(f) > 2 and f[2] is not None:
            middle = np.asarray(f[2], dtype=float)
            n, r, _ = left.shape
            if r % 3 or middle.shape != (n, r // 3, 3, 3):
                raise ValueError(f"middle {middle.shape} for left {left.shape}: "
                                 "expected (n, r // 3, 3, 3)")
            kinds.append(2)
            lefts.append(left)
            rights.append(np.ascontiguousarray(middle.reshape(n, r, 3)))
            continue
        right = np.ascontiguousarray(f[1], dtype=float)
        if left.shape[1] % 3:
            extra = np.zeros((left.shape[0], 3 - left.shape[1] % 3, left.shape[2]))
            left = np.concatenate([left, extra], axis=1)
            right = np.concatenate([right, extra], axis=1)
        kinds.append(1)
        lefts.append(left)
        rights.append(right)
    mats = tuple(dummy if f is not None else m for m, f in zip(mats, factors))
    return np.array(kinds, dtype=np.int64), tuple(lefts), tuple(rights), mats


def _work(work: dict, name: str, shape: tuple[int, ...], dtype=np.float64) -> np.ndarray:
    """An array of ``work`` kept between calls (allocated when the shape changes)."""
    a = work.get(name)
    if a is None or a.shape != shape or a.dtype != dtype:
        a = np.empty(shape, dtype=dtype)
        work[name] = a
    return a


def band_sweep_solve(schedule: tuple, locs: tuple, mats: tuple, k: int, nfree: int,
                     rhs: np.ndarray, factors: tuple | None = None,
                     reverse: tuple | None = None, tau: float = 0.1,
                     work: dict | None = None,
                     absorb: tuple | None = None) -> tuple[np.ndarray, int]:
    """Assemble and solve ``A x = rhs`` in one sweep along the band.

    The matrix of :func:`band_assemble` (same ``schedule``, ``locs``,
    ``mats`` and ``factors``) is never stored: each element is summed into a
    ring of ``2 k + 1`` band columns (in cache) just before the elimination
    reaches it, each column is eliminated as soon as it is complete (LU with
    the threshold partial pivoting of :func:`band_lu_solve`), the right-hand
    sides are forward-substituted with its multipliers, and only ``U`` is
    kept for the back substitution. This removes the memory traffic of
    zeroing, summing and re-reading a band storage (which dominates the band
    assembly and the LU at these half-bandwidths). Each column is eliminated
    over the rows its envelope reaches (the last row of any element with a
    column at or before it), and each pivot row updates only the columns it
    reaches: the zero corners of the band, which partial pivoting cannot
    fill, are skipped.

    With ``reverse`` the two ends are eliminated at the same time, one per
    thread: columns ``[0, s)`` from the first one down, ``[s + w, n)`` from
    the last one up (on the reversed numbering ``n - 1 - i``), then the
    ``w x w`` Schur complement of the separator ``[s, s + w)`` is solved
    and both ends are back-substituted in parallel. Pivots are then only
    taken within each end; where a separator row would be the pivot, the
    sweep is redone from one end.

    Parameters
    ----------
    schedule, locs, mats, k, factors
        As for :func:`band_assemble`; ``schedule`` sorted by first column.
    nfree : int
        Order of the matrix.
    rhs : ndarray, shape (nfree,) or (nfree, nrhs)
        Not modified.
    reverse : tuple, optional
        ``(schedule_reversed, locs_reversed, s, w)``: the same elements on
        the numbering ``n - 1 - i`` (``-1`` kept for constrained dofs), the
        schedule sorted by first reversed column, and the separator
        ``[s, s + w)``, ``k <= w < 2 k`` (best whole nodes: a pivot is then
        rarely wanted from the separator).
    tau : float
        Pivoting threshold in (0, 1].
    work : dict, optional
        Arrays kept between calls.
    absorb : tuple, optional
        ``(g0, arrays)``: the matrices of the dense group ``g0`` that factored
        groups take in, ``arrays[g]`` (``None`` for a group that takes none)
        of shape ``(nelems_g, nslots)``, ``arrays[g][e, s]`` the element of
        ``g0`` whose dofs (``locs[g0][e0]``) are ``locs[g][e, s m0 : (s + 1)
        m0]``, or -1. The schedules (``schedule`` and that of ``reverse``) must
        then leave those elements of ``g0`` out: each is summed once, within
        the block that takes it in.

    Returns
    -------
    x : ndarray, the shape of ``rhs``
    info : int
        0, or ``j + 1`` if the pivot of column ``j`` is exactly zero (``x``
        is then undefined).

    Examples
    --------
    >>> import numpy as np
    >>> loc = np.array([[0, 1], [1, 2]])
    >>> sched = (np.array([0, 0]), np.array([0, 1]), np.array([0, 1]), np.array([1, 2]))
    >>> K = np.array([[[2.0, -1.0], [-1.0, 2.0]]] * 2)
    >>> x, info = band_sweep_solve(sched, (loc,), (K,), 1, 3, np.array([1.0, 0.0, 1.0]))
    >>> info, np.round(x, 12).tolist()  # [[2, -1, 0], [-1, 4, -1], [0, -1, 2]] x = b
    (0, [0.666666666667, 0.333333333333, 0.666666666667])
    """
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1], got {tau}")
    work = {} if work is None else work
    n = int(nfree)
    rhs = np.asarray(rhs, dtype=float)
    if rhs.shape[0] != n or rhs.ndim not in (1, 2):
        raise ValueError(f"rhs must have shape ({n},) or ({n}, nrhs), got {rhs.shape}")
    if reverse is None:
        return band_sweep_plan(schedule, locs, mats, k, n, factors, tau, work, absorb)(rhs)
    kinds, lefts, rights, mats = _split_factors(mats, factors)
    mmax = max([loc.shape[1] for loc in locs] + [1])
    g0, absorbs, absorb_arrays = _absorb_arguments(absorb, locs, kinds)
    k = int(k)
    ldw = 3 * k + 1
    nw = _ring_slots(k)
    xt = np.array(rhs.reshape(n, -1).T, order="C")  # one right-hand side per row
    nrhs = xt.shape[0]
    if reverse is not None:
        sched_b, locs_b, s, w = reverse
        s, w = int(s), int(w)
        if not (0 < s and k <= w < 2 * k and s + w < n):
            raise ValueError(f"separator [{s}, {s + w}) must lie inside [0, {n}), "
                             f"at least {k} and below {2 * k} wide")
        nsteps = np.array([s, n - s - w], dtype=np.int64)
        nlim = np.array([s + w, n - s], dtype=np.int64)
        ba = np.array(xt[:, : s + w], order="C")
        bb = np.array(xt[:, ::-1][:, : n - s], order="C")
        bb[:, n - s - w :] = 0.0  # separator rows: only the bottom end's updates
        W = _work(work, "ring2", (2, nw * ldw))
        U = _work(work, "u2", (2, (2 * k + 1) * int(nsteps.max())))
        uptr = _work(work, "uptr2", (2, int(nsteps.max()) + 1), np.int64)
        uext = _work(work, "uext2", (2, int(nlim.max())), np.int64)
        env_a = _envelope(schedule, n, work, "env")
        env_b = _envelope(sched_b, n, work, "env_reverse")
        ends = ((schedule, locs, ba, env_a), (sched_b, locs_b, bb, env_b))
        # both ends at once, on two threads (the kernels release the GIL)
        info = np.array(run_tasks(*(
            partial(_sweep_factor, *sched, tuple(lc), mats, kinds, lefts, rights, mmax, k,
                    int(nsteps[e]), int(nlim[e]), e == 0, b, float(tau), W[e], nw, U[e],
                    uptr[e], uext[e], env, g0, absorbs, absorb_arrays)
            for e, (sched, lc, b, env) in enumerate(ends))), dtype=np.int64)
        if np.all(info <= 0):  # else an exactly zero pivot: the one-ended sweep reports it
            # the columns each end eliminated; the rest [lo, hi) is solved densely:
            # the separator, and the columns where an end stopped before it
            done = np.where(info == 0, nsteps, -info - 1)
            lo, hi = int(done[0]), n - int(done[1])
            work["dense_separator"] = (lo, hi)  # for inspection
            d = np.arange(lo, hi)
            r, c = np.meshgrid(d, d, indexing="ij")
            # entries held by each end: both indices in its part, within the
            # band of its storage (k below the diagonal, 2 k above, on the
            # reversed numbering for the bottom end)
            top = (r - c <= k) & (c - r <= 2 * k) & (r < s + w) & (c < s + w)
            bot = (c - r <= k) & (r - c <= 2 * k) & (r >= s) & (c >= s)
            ra, ca = n - 1 - r, n - 1 - c
            mask = nw - 1
            M = (np.where(top, W[0][np.where(top, (c & mask) * ldw + 2 * k + r - c, 0)], 0.0)
                 + np.where(bot, W[1][np.where(bot, (ca & mask) * ldw + 2 * k + ra - ca, 0)],
                            0.0))
            bs = np.zeros((nrhs, hi - lo))
            bs[:, : s + w - lo] += ba[:, lo:]
            bs[:, s - lo :] += bb[:, n - 1 - d[s - lo :]]
            try:
                xs = np.linalg.solve(M, bs.T).T
            except np.linalg.LinAlgError:  # singular: the one-ended sweep reports it
                xs = None
            if xs is not None and np.all(np.isfinite(xs)):
                ba[:, lo:] = xs[:, : s + w - lo]
                bb[:, n - 1 - d[s - lo :]] = xs[:, s - lo :]
                run_tasks(*(partial(_sweep_back, k, int(done[e]), int(nlim[e]), b, W[e], nw,
                                    U[e], uptr[e], uext[e])
                            for e, b in enumerate((ba, bb))))
                out = np.empty((nrhs, n))
                out[:, :lo] = ba[:, :lo]
                out[:, lo:hi] = xs
                out[:, hi:] = bb[:, : n - hi][:, ::-1]
                return out.T.reshape(rhs.shape), 0
    # one sweep from the first column (also the fallback of the two-ended one)
    return band_sweep_plan(schedule, locs, mats, k, n, factors, tau, work, absorb)(rhs)


def _ring_slots(k: int) -> int:
    """Columns of the sweep's ring: a power of two, at least 3 k + 1 (what a
    stopped end keeps, see _sweep_factor) and 2 k + 2 (the columns the sweep
    has open)."""
    return 1 << (max(3 * k + 1, 2 * k + 2) - 1).bit_length()


def band_sweep_plan(schedule: tuple, locs: tuple, mats: tuple, k: int, nfree: int,
                    factors: tuple | None = None, tau: float = 0.1,
                    work: dict | None = None, absorb: tuple | None = None):
    """The one-ended :func:`band_sweep_solve` with its arguments checked and laid
    out once: a function ``solve(rhs) -> (x, info)``.

    The function reads the values of ``mats`` (and of the factors) when it
    is called, so a caller that writes each iteration's element matrices
    into the same arrays plans once (:class:`~skfem_reissner.Assembler`
    does so for dense blocks). Arguments as for :func:`band_sweep_solve`;
    ``rhs`` is not checked by the function returned.

    Examples
    --------
    >>> import numpy as np
    >>> loc = np.array([[0, 1], [1, 2]])
    >>> sched = (np.array([0, 0]), np.array([0, 1]), np.array([0, 1]), np.array([1, 2]))
    >>> K = np.array([[[2.0, -1.0], [-1.0, 2.0]]] * 2)
    >>> solve = band_sweep_plan(sched, (loc,), (K,), 1, 3)
    >>> x, info = solve(np.array([1.0, 0.0, 1.0]))
    >>> K *= 2.0  # the same arrays, new values: read on the next call
    >>> y, _ = solve(np.array([1.0, 0.0, 1.0]))
    >>> info, np.round(x, 12).tolist(), bool(np.allclose(2.0 * y, x))
    (0, [0.666666666667, 0.333333333333, 0.666666666667], True)
    """
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1], got {tau}")
    work = {} if work is None else work
    n = int(nfree)
    kinds, lefts, rights, mats = _split_factors(mats, factors)
    mmax = max([loc.shape[1] for loc in locs] + [1])
    g0, absorbs, absorb_arrays = _absorb_arguments(absorb, locs, kinds)
    k = int(k)
    nw = _ring_slots(k)
    W = _work(work, "ring", (nw * (3 * k + 1),))
    U = _work(work, "u", ((2 * k + 1) * n,))
    uptr = _work(work, "uptr", (n + 1,), np.int64)
    uext = _work(work, "uext", (n,), np.int64)
    head = (*schedule, tuple(locs), mats, kinds, lefts, rights, mmax, k, n, n, True)
    tail = (float(tau), W, nw, U, uptr, uext, _envelope(schedule, n, work, "env"), g0,
            absorbs, absorb_arrays)

    def solve(rhs: np.ndarray) -> tuple[np.ndarray, int]:
        xt = np.array(rhs.reshape(n, -1).T, order="C")  # one right-hand side per row
        info = _sweep_factor(*head, xt, *tail)
        if info == 0:
            _sweep_back(k, n, n, xt, W, nw, U, uptr, uext)
        return xt.T.reshape(rhs.shape), int(info)

    # the arguments of _sweep_factor before and after the right-hand sides, for
    # callers that pass their own (solver._FusedIteration)
    solve.arguments = (head, tail)
    return solve
