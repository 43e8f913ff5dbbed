"""Assembly: banded and general sparse storage solve the same system."""

import numpy as np
import pytest

from skfem_reissner.assembly import Assembler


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
    from skfem_reissner import fast_kernels

    if not fast_kernels.available:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(2)
    nel = 40
    asm = _two_bonded_chains(nel, 3)
    mats = (rng.normal(size=(2 * nel, 12, 12)), rng.normal(size=(nel, 24, 24)))
    k, ldab = asm.half_bandwidth, asm._ldab
    one = fast_kernels.band_assemble(asm._schedule, asm._locs, mats, k, ldab,
                                     np.full(asm._nslots + 1, np.nan), parallel=False)
    split = np.full(asm._nslots + 1, np.nan)
    dummy = np.zeros((1, 1, 1))
    fast_kernels._band_assemble(*asm._schedule, asm._locs, mats, np.zeros(2, dtype=np.int64),
                                (dummy, dummy), (dummy, dummy), 24, k, ldab, asm.nfree, split,
                                nchunks)
    assert np.array_equal(one[:-1], split[:-1])


@pytest.mark.parametrize("parallel", [False, True])
def test_band_sweep_forms_factored_blocks(parallel):
    """A group given by factors (blocks left^T right, as the interface pairs
    are) sums into the band what its formed blocks sum, to round-off (the
    products are added in another order), and the other consumers of the
    blocks see the same matrices."""
    from skfem_reissner import fast_kernels
    from skfem_reissner.assembly import FactoredBlocks, block_matvec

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
    want = fast_kernels.band_assemble(asm._schedule, asm._locs, (K, dense), k, ldab,
                                      np.full(asm._nslots + 1, np.nan), parallel=parallel)
    got = asm._band_into([K, fb], np.full(asm._nslots + 1, np.nan))
    assert np.allclose(got, want[:-1].reshape(asm.nfree, ldab).T, rtol=0,
                       atol=1e-13 * np.abs(want[:-1]).max())
    assert asm.solve([K, fb], np.ones(asm.nfree)).shape == (asm.nfree,)
