"""Small dense blocks for the compiled kernels: put and get 3 x 3 blocks of
2-D arrays, a dense LU solve with partial pivoting, the block substitution of
the element condensation. The helpers with constant offsets compile for one
int64 signature (:func:`skfem_reissner._jit.typed`)."""

from __future__ import annotations

from .._jit import _JIT, njit, numba, typed
from ..math.kernels import _madd, _mm, _msub, _mtv, _mv, _tr, _vsub

# The block helpers below take row and column offsets that their callers
# write as constants. Called from compiled code, numba would compile one
# version per combination of constants (it types them as literals): 20 of
# ``_put`` and 18 of ``_get``, 15 s of a first run's compilation. Each is
# compiled for its one signature instead, after which numba converts the
# constants to int64. Lazily: when the first kernel of any module starts to
# compile (see skfem_reissner._jit._CompileNotice), not at import, so that a run whose kernels all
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


def _typed(name: str, **options):
    """:func:`typed` with the signature of block helper ``name``."""
    return typed(_SIGNATURES[name], **options)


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
