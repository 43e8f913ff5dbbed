"""The banded solve with the assembly in the elimination sweep: the element
blocks are added to a ring of band rows just before the rows are eliminated,
so that no band matrix is stored."""

from __future__ import annotations

from functools import partial

import numpy as np

from .._jit import njit
from .._parallel import run_tasks
from .band import _add_column, _form_block, _scan_runs, _split_factors

__all__ = ["band_sweep_plan", "band_sweep_solve"]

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
