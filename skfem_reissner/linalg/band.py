"""Band storage: the compiled band assembly of element blocks, scatter-adds,
and the banded LU solve with partial pivoting (LAPACK ``gbsv`` layout)."""

from __future__ import annotations

import numpy as np

from .._jit import _JIT, njit, numba
from .._parallel import run_chunks

__all__ = ["add_at", "add_at_two", "band_assemble", "band_lu_solve"]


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
