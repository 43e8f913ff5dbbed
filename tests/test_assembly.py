"""Assembly: banded and general sparse storage solve the same system."""

import numpy as np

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
