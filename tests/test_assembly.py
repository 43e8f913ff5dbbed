"""Assembly: banded and general sparse storage solve the same system."""

import numpy as np
import pytest

from skfem_reissner import _jit
from skfem_reissner.linalg import band as band_kernels
from skfem_reissner.linalg import band_sweep as sweep_kernels
from skfem_reissner.linalg.assembly import Assembler


def test_banded_and_sparse_solutions_match_dense():
    rng = np.random.default_rng(0)
    nel, m = 30, 12
    dofs = np.array([np.r_[6 * e : 6 * e + 12] for e in range(nel)])
    nd = 6 * (nel + 1)
    extra = np.array([np.r_[0:6, nd - 6 : nd]])  # a long-range coupling (as between layers)
    free = np.ones(nd, dtype=bool)
    free[:6] = False
    A = rng.normal(size=(nel, m, m))
    K = A @ A.transpose(0, 2, 1) + m * np.eye(m)
    E = 0.1 * rng.normal(size=(1, 12, 12))
    rhs = rng.normal(size=nd)
    dense = np.zeros((nd, nd))
    for e in range(nel):
        dense[np.ix_(dofs[e], dofs[e])] += K[e]
    dense[np.ix_(extra[0], extra[0])] += E[0]
    f = np.flatnonzero(free)
    ref = np.zeros(nd)
    ref[f] = np.linalg.solve(dense[np.ix_(f, f)], rhs[f])
    for max_bandwidth, banded in ((64, True), (0, False)):
        asm = Assembler([dofs, extra], nd, free, max_bandwidth=max_bandwidth)
        assert asm.banded is banded
        x = np.zeros(nd)
        x[asm.free_dofs] = asm.solve([K, E], rhs[asm.free_dofs])
        assert np.allclose(x, ref, rtol=1e-10, atol=1e-12)


def _dense(groups, mats, nd):
    dense = np.zeros((nd, nd))
    for dofs, m in zip(groups, mats):
        for e in range(dofs.shape[0]):
            dense[np.ix_(dofs[e], dofs[e])] += m[e]
    return dense


def test_band_sweep_of_interleaved_groups_matches_dense():
    """Two coupled chains (the pattern of bonded layers): elements of each
    chain and 24-dof pairs across them, with constrained dofs, summed into
    band storage in one sweep; stale buffer contents must not leak."""
    rng = np.random.default_rng(1)
    nel = 25
    nn = nel + 1
    nd = 12 * nn
    chain_a = np.array([np.r_[6 * e : 6 * e + 12] for e in range(nel)])
    chain_b = chain_a + 6 * nn
    elems = np.concatenate([chain_a, chain_b])
    pairs = np.concatenate([chain_a, chain_b], axis=1)
    free = np.ones(nd, dtype=bool)
    free[:6] = False
    free[6 * nn : 6 * nn + 3] = False
    K = rng.normal(size=(2 * nel, 12, 12))
    P = rng.normal(size=(nel, 24, 24))
    asm = Assembler([elems, pairs], nd, free)
    assert asm.banded and asm.half_bandwidth == 23  # facing nodes interleaved
    f = asm.free_dofs
    ref = _dense([elems, pairs], [K, P], nd)[np.ix_(f, f)]
    ab = asm.band([K, P])
    k = asm.half_bandwidth
    got = np.zeros_like(ref)
    for j in range(f.size):
        for i in range(max(0, j - k), min(f.size, j + k + 1)):
            got[i, j] = ab[2 * k + i - j, j]
    # the same sums up to the order of the additions
    assert np.allclose(got, ref, rtol=0, atol=1e-14 * np.abs(ref).max())
    assert np.array_equal(got != 0, ref != 0)
    assert not np.any(ab[:k])  # the LU's fill-in rows start zero
    # solve() reuses its buffer: a second solve with other matrices is exact too
    rhs = rng.normal(size=f.size)
    for scale in (1.0, 2.0):
        KK = K + 30 * scale * np.eye(12)
        PP = scale * P
        A = _dense([elems, pairs], [KK, PP], nd)[np.ix_(f, f)]
        x = asm.solve([KK, PP], rhs)
        assert np.allclose(A @ x, rhs, rtol=0, atol=1e-10 * np.abs(rhs).max())


def test_band_input_is_checked():
    dofs = np.array([[0, 1], [1, 2]])
    asm = Assembler(dofs, 3, np.array([False, True, True]))
    with pytest.raises(ValueError, match="groups"):
        asm.band([np.ones((2, 2, 2)), np.ones((2, 2, 2))])
    with pytest.raises(ValueError, match="shape"):
        asm.band(np.ones((3, 2, 2)))


def _two_bonded_chains(nel: int, nfixed: int) -> Assembler:
    """Two chains of ``nel`` 12-dof elements with one 24-dof pair group
    coupling facing elements (the dof pattern of two bonded layers); the
    first ``nfixed`` dofs are constrained."""
    nn = nel + 1
    nd = 12 * nn
    chain_a = np.array([np.r_[6 * e : 6 * e + 12] for e in range(nel)])
    chain_b = chain_a + 6 * nn
    groups = [np.concatenate([chain_a, chain_b]), np.concatenate([chain_a, chain_b], axis=1)]
    free = np.ones(nd, dtype=bool)
    free[:nfixed] = False
    return Assembler(groups, nd, free)


@pytest.mark.parametrize("nchunks", [2, 3, 7])
def test_band_sweep_split_in_column_ranges_is_exact(nchunks):
    """The threaded sweep (each chunk its own column range) gives the same
    band, bit for bit, as one sweep: every entry gets the same additions in
    the same order."""
    from skfem_reissner._parallel import run_chunks

    rng = np.random.default_rng(2)
    nel = 40
    asm = _two_bonded_chains(nel, 3)
    mats = (rng.normal(size=(2 * nel, 12, 12)), rng.normal(size=(nel, 24, 24)))
    k, ldab = asm.half_bandwidth, asm._ldab
    one = band_kernels.band_assemble(asm._schedule, asm._locs, mats, k, ldab,
                                     np.full(asm._nslots + 1, np.nan), parallel=False)
    split = np.full(asm._nslots + 1, np.nan)
    dummy = np.zeros((1, 1, 1))
    run_chunks(band_kernels._band_chunk, asm.nfree, nchunks, *asm._schedule, asm._locs, mats,
               np.zeros(2, dtype=np.int64), (dummy, dummy), (dummy, dummy), 24, k, ldab, split)
    assert np.array_equal(one[:-1], split[:-1])


@pytest.mark.parametrize("parallel", [False, True])
def test_band_sweep_forms_factored_blocks(parallel):
    """A group given by factors (blocks left^T right, as the interface pairs
    are) sums into the band what its formed blocks sum, to round-off (the
    products are added in another order), and the other consumers of the
    blocks see the same matrices."""
    from skfem_reissner.linalg.assembly import FactoredBlocks, block_matvec

    rng = np.random.default_rng(4)
    nel = 30
    asm = _two_bonded_chains(nel, 6)
    K = rng.normal(size=(2 * nel, 12, 12))
    fb = FactoredBlocks(rng.normal(size=(nel, 6, 24)), rng.normal(size=(nel, 6, 24)))
    dense = np.einsum("nri,nrj->nij", fb.left, fb.right)
    assert np.allclose(np.asarray(fb), dense, rtol=0, atol=1e-14)
    assert np.allclose(fb[3], dense[3], rtol=0, atol=1e-14)
    assert np.allclose(fb.diagonal(axis1=1, axis2=2), np.diagonal(dense, axis1=1, axis2=2))
    x = rng.normal(size=(nel, 24))
    assert np.allclose(block_matvec(fb, x), block_matvec(dense, x), rtol=0, atol=1e-13)
    k, ldab = asm.half_bandwidth, asm._ldab
    want = band_kernels.band_assemble(asm._schedule, asm._locs, (K, dense), k, ldab,
                                      np.full(asm._nslots + 1, np.nan), parallel=parallel)
    got = asm._band_into([K, fb], np.full(asm._nslots + 1, np.nan))
    assert np.allclose(got, want[:-1].reshape(asm.nfree, ldab).T, rtol=0,
                       atol=1e-13 * np.abs(want[:-1]).max())
    assert asm.solve([K, fb], np.ones(asm.nfree)).shape == (asm.nfree,)
    # factors of a number of rows that is not a multiple of three (padded for
    # the kernels, which form three rows at a time): the same solution as the
    # formed blocks
    fb4 = FactoredBlocks(rng.normal(size=(nel, 4, 24)), rng.normal(size=(nel, 4, 24)))
    K4 = K + 40.0 * np.eye(12)
    b = rng.normal(size=asm.nfree)
    want = asm.solve([K4, np.asarray(fb4)], b)
    assert np.allclose(asm.solve([K4, fb4], b), want, rtol=0, atol=1e-12 * np.abs(want).max())


def _bonded_system(nel, nfixed, diagonal, seed):
    """Random element matrices on the dof pattern of two bonded chains, the
    pairs as dense blocks and as both kinds of factors, and the dense free
    matrix. ``diagonal`` weakens (0) or strengthens the diagonals: weak ones
    make partial pivoting swap rows on many columns."""
    from skfem_reissner.linalg.assembly import FactoredBlocks

    rng = np.random.default_rng(seed)
    asm = _two_bonded_chains(nel, nfixed)
    K = rng.normal(size=(2 * nel, 12, 12)) + diagonal * np.eye(12)
    left = rng.normal(size=(nel, 6, 24))
    middle = rng.normal(size=(nel, 2, 3, 3))
    by_middle = FactoredBlocks(left, middle=middle)
    right = by_middle.right.copy()
    by_right = FactoredBlocks(left, right)
    dense = np.einsum("nri,nrj->nij", left, right)
    nd = asm.ndofs
    A = np.zeros((nd, nd))
    chain_a = np.array([np.r_[6 * e : 6 * e + 12] for e in range(nel)])
    chain_b = chain_a + 6 * (nel + 1)
    beams = np.concatenate([chain_a, chain_b])
    pairs = np.concatenate([chain_a, chain_b], axis=1)
    for dofs, mats in ((beams, K), (pairs, dense)):
        for e in range(dofs.shape[0]):
            A[np.ix_(dofs[e], dofs[e])] += mats[e]
    f = asm.free_dofs
    return asm, K, (dense, by_right, by_middle), A[np.ix_(f, f)]


@pytest.mark.parametrize("two_ended", [False, True])
@pytest.mark.parametrize(("diagonal", "tau"), [(30.0, 0.1), (0.0, 0.1), (0.0, 1.0)])
def test_band_sweep_solve_matches_dense(two_ended, diagonal, tau):
    """The solve that sums the elements in its elimination sweep, from one end
    or from both (with the Schur complement of the separator), against a
    dense solve: the pair group as dense blocks, as left^T right and as
    left^T middle left; one and two right-hand sides. Strong diagonals take
    the two-column steps throughout; weak ones make the threshold pivoting
    swap rows (and an end stop before the separator), with tau = 1 on most
    columns. The backward error is at round-off (1e-14 of |A| |x|, the
    growth of partial pivoting on these 600-unknown matrices staying small)."""

    asm, K, pairs, A = _bonded_system(25, 6, diagonal, seed=int(diagonal) + int(10 * tau))
    rng = np.random.default_rng(1)
    b = rng.normal(size=(asm.nfree, 2))
    plan = asm._two_ended_plan() if two_ended else None
    assert (plan is not None) is two_ended
    k = asm.half_bandwidth
    for blocks in pairs:
        mats, factors = asm._groups([K, blocks])
        for rhs in (b, b[:, 0]):
            work = {}
            x, info = sweep_kernels.band_sweep_solve(asm._schedule, asm._locs, mats, k,
                                                    asm.nfree, rhs, factors=factors,
                                                    reverse=plan, tau=tau, work=work)
            assert info == 0 and x.shape == rhs.shape
            backward = np.abs(A @ x - rhs).max() / (np.abs(A).max() * np.abs(x).max())
            assert backward < 1e-14
            if two_ended:
                lo, hi = work["dense_separator"]
                assert hi - lo >= plan[3]
                if diagonal == 0.0 and tau == 1.0:
                    assert hi - lo > plan[3]  # an end stopped before the separator


def test_sweep_envelope_bounds_the_structure_tightly():
    """The envelope the sweep eliminates over (``env[j]``: last row of column
    ``j``, running maximum) is that of the assembled matrix: every nonzero of
    column ``j`` lies at or above ``env[j]``, and the bound is reached, so the
    corners of the band it skips are exactly the structural zeros."""

    asm, _, _, A = _bonded_system(8, 6, 5.0, seed=3)
    n = asm.nfree
    env = sweep_kernels._envelope(asm._schedule, n, {}, "env")
    rows, cols = np.nonzero(A)
    last = np.full(n, -1)
    np.maximum.at(last, cols, rows)
    want = np.maximum.accumulate(last)
    assert np.array_equal(env, want)
    assert np.all(env - np.arange(n) <= asm.half_bandwidth)
    # the bonded pattern (nodes of 6 unknowns coupled to the next ones of
    # both chains): the envelope is well inside the band for most columns
    assert np.mean(env - np.arange(n)) < 0.8 * asm.half_bandwidth


def test_band_sweep_solve_reports_a_singular_matrix():
    """A zero column: the one-ended sweep reports its pivot, the two-ended one
    falls back to it (and reports the same dof); the checks of the input."""

    asm, K, pairs, _ = _bonded_system(25, 6, 30.0, seed=3)
    dense = pairs[0].copy()
    K = K.copy()
    col = asm.nfree // 3
    loc_k, loc_p = asm._locs
    K[loc_k == col] = 0.0  # row and column of free dof col: zero in every element
    K.transpose(0, 2, 1)[loc_k == col] = 0.0
    dense[loc_p == col] = 0.0
    dense.transpose(0, 2, 1)[loc_p == col] = 0.0
    k = asm.half_bandwidth
    for plan in (None, asm._two_ended_plan()):
        _, info = sweep_kernels.band_sweep_solve(asm._schedule, asm._locs, (K, dense), k,
                                                asm.nfree, np.ones(asm.nfree), reverse=plan)
        assert info > 0
    with pytest.raises(ValueError, match="tau"):
        sweep_kernels.band_sweep_solve(asm._schedule, asm._locs, (K, dense), k, asm.nfree,
                                      np.ones(asm.nfree), tau=2.0)
    with pytest.raises(ValueError, match="rhs"):
        sweep_kernels.band_sweep_solve(asm._schedule, asm._locs, (K, dense), k, asm.nfree,
                                      np.ones(asm.nfree + 1))
    sched, locs, s, _ = asm._two_ended_plan()
    with pytest.raises(ValueError, match="separator"):
        sweep_kernels.band_sweep_solve(asm._schedule, asm._locs, (K, dense), k, asm.nfree,
                                      np.ones(asm.nfree), reverse=(sched, locs, s, k - 1))


def test_factored_blocks_with_a_middle():
    """Blocks left^T D left (D one 3 x 3 matrix per three rows): formed,
    indexed, diagonal, products and copies agree with the explicit blocks."""
    from skfem_reissner.linalg.assembly import FactoredBlocks, block_matvec

    rng = np.random.default_rng(7)
    left = rng.normal(size=(5, 6, 24))
    middle = rng.normal(size=(5, 2, 3, 3))
    fb = FactoredBlocks(left, middle=middle)
    Dfull = np.zeros((5, 6, 6))
    Dfull[:, :3, :3], Dfull[:, 3:, 3:] = middle[:, 0], middle[:, 1]
    want = np.einsum("nri,nrs,nsj->nij", left, Dfull, left)
    assert fb.shape == (5, 24, 24) and len(fb) == 5
    assert np.allclose(np.asarray(fb), want, rtol=0, atol=1e-13)
    for e in (0, 3, -1):
        assert np.allclose(fb[e], want[e], rtol=0, atol=1e-13)
    assert np.allclose(fb.diagonal(), np.diagonal(want, axis1=1, axis2=2), atol=1e-13)
    x = rng.normal(size=(5, 24))
    assert np.allclose(block_matvec(fb, x), np.einsum("nij,nj->ni", want, x), atol=1e-12)
    c = fb.copy()
    c.middle[...] = 0.0
    assert np.abs(np.asarray(fb)).max() > 0 and np.abs(np.asarray(c)).max() == 0
    with pytest.raises(ValueError, match="exactly one"):
        FactoredBlocks(left, left, middle=middle)
    with pytest.raises(ValueError, match="middle"):
        FactoredBlocks(left, middle=middle[:, :1])


def test_assembler_solves_from_both_ends_on_two_threads(monkeypatch):
    """Assembler.solve takes the two-ended sweep on large systems when numba
    has two threads, and gives the solution of the one-ended one."""

    if _jit.numba.get_num_threads() < 2:
        pytest.skip("needs numba with two threads")
    asm, K, pairs, A = _bonded_system(25, 6, 30.0, seed=5)
    b = np.random.default_rng(2).normal(size=asm.nfree)
    monkeypatch.setattr(Assembler, "TWO_ENDED_MIN", 10 ** 9)
    assert asm._two_ended() is None
    one = asm.solve([K, pairs[2]], b)
    monkeypatch.setattr(Assembler, "TWO_ENDED_MIN", 0)
    assert asm._two_ended() is not None
    both = asm.solve([K, pairs[2]], b)
    assert asm._work["dense_separator"][1] > asm._work["dense_separator"][0]
    ref = np.linalg.solve(A, b)
    for x in (one, both):
        assert np.allclose(x, ref, rtol=0, atol=1e-10 * np.abs(ref).max())


@pytest.mark.parametrize("n", [1, 2, 3, 7])
def test_band_sweep_solve_on_the_smallest_systems(n):
    """Half-bandwidths 0 (a diagonal) and 1 (a chain of 2-dof elements) and a
    handful of unknowns, with partial pivoting on random blocks: the ring of
    columns and the two-column steps at their least sizes, against dense."""

    rng = np.random.default_rng(n)
    diag = np.arange(n)[:, None]
    chain = np.array([[i, i + 1] for i in range(n - 1)]).reshape(-1, 2)
    for loc, K in ((diag, rng.normal(size=(n, 1, 1)) + 3.0),
                   (chain, rng.normal(size=(n - 1, 2, 2)))):
        if loc.shape[0] == 0:
            continue
        sched = (np.zeros(len(loc), dtype=np.int64), np.arange(len(loc)), loc.min(axis=1),
                 loc.max(axis=1))
        A = np.zeros((n, n))
        for e in range(len(loc)):
            A[np.ix_(loc[e], loc[e])] += K[e]
        b = rng.normal(size=n)
        x, info = sweep_kernels.band_sweep_solve(sched, (loc,), (K,), loc.shape[1] - 1, n, b,
                                                tau=1.0)
        assert info == 0
        assert np.allclose(A @ x, b, rtol=0, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("bonded", ["all", "part"])
@pytest.mark.parametrize("two_ended", [False, True])
def test_sweep_sums_beam_blocks_within_the_pair_blocks(bonded, two_ended, monkeypatch):
    """Beam elements whose dofs are one half of a factored pair block are
    summed within that block (once, and left out of the schedule); elements
    outside the bonded part keep their own entry. The solve equals the dense
    one, from one end and from both, with pivoting; dense pair blocks take
    the plain schedule."""
    from skfem_reissner.linalg.assembly import FactoredBlocks

    if two_ended and _jit.numba.get_num_threads() < 2:
        pytest.skip("needs numba with two threads")
    nel = 30
    nn = nel + 1
    nd = 12 * nn
    chain_a = np.array([np.r_[6 * e : 6 * e + 12] for e in range(nel)])
    chain_b = chain_a + 6 * nn
    bond = np.arange(nel) if bonded == "all" else np.arange(5, 21)
    groups = [np.concatenate([chain_a, chain_b]),
              np.concatenate([chain_a[bond], chain_b[bond]], axis=1)]
    free = np.ones(nd, dtype=bool)
    free[:6] = False
    free[6 * nn : 6 * nn + 6] = False
    asm = Assembler(groups, nd, free)
    plan = asm._absorb
    assert plan is not None
    absorbed = plan["groups"][1]
    # each bonded element of either chain, in its own slot, and nothing else
    assert absorbed.tolist() == [[e, nel + e] for e in bond]
    assert plan["schedule"][0].size == asm._schedule[0].size - 2 * bond.size
    rng = np.random.default_rng(7)
    K = rng.normal(size=(2 * nel, 12, 12)) + 2.0 * np.eye(12)  # weak: rows swap
    pairs = FactoredBlocks(rng.normal(size=(bond.size, 6, 24)),
                           middle=rng.normal(size=(bond.size, 2, 3, 3)))
    A = np.zeros((nd, nd))
    for dofs, mats in zip(groups, (K, np.asarray(pairs))):
        for e in range(dofs.shape[0]):
            A[np.ix_(dofs[e], dofs[e])] += mats[e]
    f = asm.free_dofs
    A = A[np.ix_(f, f)]
    b = rng.normal(size=asm.nfree)
    monkeypatch.setattr(Assembler, "TWO_ENDED_MIN", 0 if two_ended else 10 ** 9)
    assert (asm._two_ended() is not None) is two_ended
    factors = asm._groups([K, pairs])[1]
    schedule, _, absorb = asm._sweep_plan(factors)
    assert absorb is not None and schedule is plan["schedule"]
    assert asm._sweep_plan(asm._groups([K, np.asarray(pairs)])[1])[2] is None
    for mats in ([K, pairs], [K, np.asarray(pairs)]):
        x = asm.solve(mats, b)
        backward = np.abs(A @ x - b).max() / (np.abs(A).max() * np.abs(x).max())
        assert backward < 1e-14
    with pytest.raises(ValueError, match="absorb"):
        sweep_kernels.band_sweep_solve(schedule, asm._locs, *asm._groups([K, pairs])[:1],
                                      asm.half_bandwidth, asm.nfree, b, factors=factors,
                                      absorb=(0, (None, absorbed[:, :1])))
