"""The compiled element kernel against the numpy reference (equations + condense)."""

import subprocess
import sys

import numpy as np
import pytest
from numpy_beam import (
    condense,
    element_equations,
    interior_point_kinematics,
    interior_point_load,
)

import skfem_reissner as sr
from skfem_reissner import _jit
from skfem_reissner.beam import element as element_kernels
from skfem_reissner.beam.geometry import ElementGeometry, closure_rank_loss
from skfem_reissner.linalg import band as band_kernels
from skfem_reissner.linalg import blocks as block_kernels
from skfem_reissner.math import rotations as rot

needs_numba = pytest.mark.skipif(
    not _jit.available, reason="numba is not installed (optional extra 'fast')"
)

BEND_SECTION = {"EA": 1e7, "GA2": 5e6, "GA3": 5e6, "GJ": 5e6 / 6, "EI2": 1e7 / 12,
                "EI3": 1e7 / 12}
NAMES = ["r_a", "q_a", "r_b", "q_b", "strain", "curvature", "force", "moment"]


def _spd(rng, n):
    A = rng.normal(size=(n, 3, 3))
    return A @ A.transpose(0, 2, 1) + 3.0 * np.eye(3)


def _quat(rng, n, scale):
    return rot.from_rotation_vector(scale * rng.normal(size=(3, n))).T


def _random_state(rng, n, curvature_scale):
    """Random curved, twisted, non-equilibrium states, kept well-conditioned.

    Elements wound close to a multiple of 2 pi (where ``T`` is singular and
    both solvers lose digits in proportion to its condition number) and
    nearly half-turn closure mismatches are redrawn.
    """
    L = rng.uniform(0.5, 2.0, n)
    K0 = rng.normal(size=(n, 3))
    kappa = curvature_scale * rng.normal(size=(n, 3))
    for _ in range(100):
        t = np.linalg.norm(L[:, None] * (K0 + kappa), axis=1)
        bad = (t > 4.0) & (np.abs(t - 2 * np.pi * np.round(t / (2 * np.pi))) < 1.0)
        if not bad.any():
            break
        K0[bad] = rng.normal(size=(bad.sum(), 3))
        kappa[bad] = curvature_scale * rng.normal(size=(bad.sum(), 3))
    geometry = ElementGeometry(L, K0, 0.05 * rng.normal(size=(n, 3)))
    state = {
        "r_a": rng.normal(size=(n, 3)), "q_a": _quat(rng, n, 2.0),
        "r_b": rng.normal(size=(n, 3)), "q_b": _quat(rng, n, 2.0),
        "strain": 0.1 * rng.normal(size=(n, 3)), "curvature": kappa,
        "force": rng.normal(size=(n, 3)), "moment": rng.normal(size=(n, 3)),
    }
    # closure mismatch away from a half turn (P = w I - [v] singular at w = 0)
    for _ in range(100):
        p = rot.multiply(state["q_a"].T,
                         rot.from_rotation_vector((L[:, None] * (K0 + kappa)).T))
        w = np.abs(rot.multiply(state["q_b"].T, rot.conjugate(p))[0])
        bad = w < 0.3
        if not bad.any():
            break
        state["q_b"][bad] = _quat(rng, int(bad.sum()), 0.5)
        state["q_b"][bad] = rot.multiply(p[:, bad], state["q_b"][bad].T).T
    return geometry, state


def _reference(geometry, C_N, C_M, state, locked=None, compliance=None):
    g, J = element_equations(geometry, C_N, C_M, **state)
    return (g, *condense(g, J, locked, compliance))


def _fast(geometry, C_N, C_M, state, locked=None, compliance=None, **kw):
    return element_kernels.element_system(geometry, C_N, C_M, *(state[k] for k in NAMES),
                                       locked, compliance, **kw)


def _rel(a, b):
    """Largest per-element difference relative to the element's largest entry."""
    n = a.shape[0]
    d = np.abs(a - b).reshape(n, -1).max(axis=1)
    s = np.abs(a).reshape(n, -1).max(axis=1)
    # an element without loads has a zero rate: there both must be exactly zero
    return float((d / np.where(s > 0.0, s, 1.0)).max(initial=0.0))


def _assert_agree(ref, new, tol=1e-12):
    for name, a, b in zip("gKfX", ref, new):
        assert a.shape == b.shape, name
        assert _rel(a, b) < tol, (name, _rel(a, b))


@needs_numba
@pytest.mark.parametrize("curvature_scale", [0.0, 1e-3, 1.0, 4.0])
def test_matches_numpy_on_random_states(curvature_scale):
    rng = np.random.default_rng(7)
    n = 1000
    geometry, state = _random_state(rng, n, curvature_scale)
    C_N, C_M = _spd(rng, n), _spd(rng, n)
    if curvature_scale == 4.0:
        # elements wound by several radians, up to more than two full turns
        t = np.linalg.norm(geometry.length[:, None]
                           * (geometry.curvature + state["curvature"]), axis=1)
        assert t.max() > 4 * np.pi
    _assert_agree(_reference(geometry, C_N, C_M, state), _fast(geometry, C_N, C_M, state))


@needs_numba
def test_matches_numpy_with_shared_section_and_stiff_beam():
    # the solver's case: one (3, 3) section, realistic stiffness contrast
    rng = np.random.default_rng(3)
    n = 50
    geometry, state = _random_state(rng, n, 0.5)
    sec = sr.Section(**BEND_SECTION)
    _assert_agree(_reference(geometry, sec.C_N, sec.C_M, state),
                  _fast(geometry, sec.C_N, sec.C_M, state))


@needs_numba
def test_matches_numpy_at_the_series_switches():
    # |phi|^2 on both sides of every switch point of rotations.py, down to 0
    from skfem_reissner.math.rotations import _SERIES

    switches = sorted({xs for _, xs in _SERIES.values()})
    x = [0.0, 1e-300, 1e-20, 1e-8]
    for xs in switches:
        x += [xs * (1 - 1e-12), xs, xs * (1 + 1e-12), xs * (1 - 1e-6), xs * (1 + 1e-6)]
    x = np.array(x)
    rng = np.random.default_rng(11)
    n = x.size
    geometry, state = _random_state(rng, n, 0.0)
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    phi = np.sqrt(x)[:, None] * axis
    # all of phi in the initial curvature, or split with the curvature change
    K0 = 0.5 * phi / geometry.length[:, None]
    geometry = ElementGeometry(geometry.length, K0, geometry.chord_offset)
    state["curvature"] = phi / geometry.length[:, None] - K0
    # a closure mismatch of about 0.5 rad
    p = rot.multiply(state["q_a"].T, rot.from_rotation_vector(phi.T))
    state["q_b"] = rot.multiply(rot.from_rotation_vector(0.3 * rng.normal(size=(3, n))), p).T
    C_N, C_M = _spd(rng, n), _spd(rng, n)
    _assert_agree(_reference(geometry, C_N, C_M, state), _fast(geometry, C_N, C_M, state))


@needs_numba
@pytest.mark.parametrize("turns", [1, 2])
def test_matches_numpy_on_a_locked_element(turns):
    # an element wound by exactly 2 pi k locks (T singular): the regularised
    # dense path, next to ordinary elements in the same batch
    rng = np.random.default_rng(5)
    n = 6
    geometry, state = _random_state(rng, n, 0.3)
    axis = np.array([0.3, -0.4, np.sqrt(1 - 0.25)])
    K0 = geometry.curvature.copy()
    K0[0] = 2 * np.pi * turns * axis / geometry.length[0]
    state["curvature"][0] = 0.0
    K0[1] = 0.0
    state["curvature"][1] = 2 * np.pi * turns * axis / geometry.length[1]
    geometry = ElementGeometry(geometry.length, K0, geometry.chord_offset)
    locked = closure_rank_loss(geometry, state["curvature"])
    assert locked[:2].all() and not locked[2:].any()
    sec = sr.Section(**BEND_SECTION)
    C_N = np.broadcast_to(sec.C_N, (n, 3, 3))
    C_M = np.broadcast_to(sec.C_M, (n, 3, 3))
    compliance = 1e-8 * geometry.length[:, None] / np.stack(
        [np.linalg.norm(C_N, axis=(1, 2)), np.linalg.norm(C_M, axis=(1, 2))], axis=1)
    ref = _reference(geometry, C_N, C_M, state, locked, compliance)
    new = _fast(geometry, C_N, C_M, state, locked, compliance)
    # ordinary elements of the batch: to round-off
    _assert_agree([a[2:] for a in ref], [b[2:] for b in new])
    # the regularised J_yy of a locked element has a condition number of
    # ~1e21: the reference itself moves by ~1e-8 relative when J is perturbed
    # by 1e-16 relative, so the two kernels can only agree to that level
    g, J = element_equations(geometry, C_N, C_M, **state)
    pert = condense(g, J * (1 + 1e-16 * rng.normal(size=J.shape)), locked, compliance)
    sensitivity = max(_rel(a[:2], b[:2]) for a, b in zip(ref[1:], pert))
    assert sensitivity > 1e-11
    assert _rel(ref[0][:2], new[0][:2]) < 1e-14
    for a, b in zip(ref[1:], new[1:]):
        assert _rel(a[:2], b[:2]) < max(1e3 * sensitivity, 1e-6)
    # without the regularisation the locked element has no finite condensation
    with np.errstate(all="ignore"):
        unreg = _fast(geometry, C_N, C_M, state)
    assert not np.allclose(unreg[3][0], new[3][0])


@needs_numba
def test_dense_lu_with_partial_pivoting_matches_lapack():
    # the solver of locked elements, on its own (a zero leading pivot forces a swap)
    rng = np.random.default_rng(13)
    for _ in range(20):
        A = rng.normal(size=(12, 12))
        A[0, 0] = 0.0
        B = rng.normal(size=(12, 13))
        X = np.empty((12, 13))
        block_kernels._lu_solve(A.copy(), B.copy(), X, 12, 13)
        ref = np.linalg.solve(A, B)
        assert np.abs(X - ref).max() < 1e-14 * np.linalg.cond(A) * np.abs(ref).max()


@needs_numba
def test_parallel_and_serial_loops_agree_exactly():
    rng = np.random.default_rng(9)
    n = 257
    geometry, state = _random_state(rng, n, 1.0)
    C_N, C_M = _spd(rng, n), _spd(rng, n)
    a = _fast(geometry, C_N, C_M, state, parallel=False)
    b = _fast(geometry, C_N, C_M, state, parallel=True)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


@needs_numba
def test_empty_batch():
    geometry = ElementGeometry(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    z3, z4 = np.zeros((0, 3)), np.zeros((0, 4))
    g, K, f, X = element_kernels.element_system(geometry, np.eye(3), np.eye(3), z3, z4, z3, z4,
                                             z3, z3, z3, z3)
    assert g.shape == (0, 24) and K.shape == (0, 12, 12)
    assert f.shape == (0, 12) and X.shape == (0, 12, 13)


def _bend_model(nelems=16):
    beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=nelems),
                   sr.Section(**BEND_SECTION))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    return beam, model


def test_numpy_kernel_setting_warns_and_runs_the_compiled_kernel():
    # the numpy element kernel has left the solver: kernel="numpy" is still
    # accepted, says so, and gives exactly the compiled run
    beam, model = _bend_model(4)
    with pytest.warns(FutureWarning, match="compiled kernel runs"):
        old = sr.solve(model, steps=2, kernel="numpy")
    new = sr.solve(model, steps=2)
    assert old.iterations == new.iterations
    assert np.array_equal(old.positions(beam), new.positions(beam))


@needs_numba
def test_rollup_with_locked_elements_converges_to_the_closed_form():
    # one full turn on 1 element: the element is locked at the solution and
    # the tip is back at its start, the end frame too (to the solver tolerance)
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [2.0, 0, 0], 1), sr.Section(1e4, 1e4, 1e4, 1, 3, 3))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, 2 * np.pi * 3.0 / 2.0])
    result = sr.solve(model, steps=1)
    assert result.converged
    assert np.abs(result.positions(beam)[:, -1]).max() < 1e-10
    q = result.quaternions(beam)[:, -1]
    assert min(np.abs(q - [1, 0, 0, 0]).max(), np.abs(q + [1, 0, 0, 0]).max()) < 1e-10


def test_kernel_setting_is_checked():
    _, model = _bend_model(2)
    with pytest.raises(ValueError, match="kernel"):
        sr.solve(model, kernel="fortran")


def _loaded_reference(geometry, C_N, C_M, state, loads, lam, locked, compliance):
    """numpy: element equations plus the point loads, condensed with the rate."""
    ptr, xi, pf, pm = loads
    el = np.repeat(np.arange(ptr.size - 1), np.diff(ptr))
    g, J = element_equations(geometry, C_N, C_M, **state, locked=locked)
    kin = interior_point_kinematics(geometry, el, xi, np.zeros((el.size, 3)), state["r_a"][el],
                                    state["q_a"][el], state["strain"][el],
                                    state["curvature"][el])
    gl, Jl = interior_point_load(kin, pf, pm)
    g_rate = np.zeros_like(g)
    np.add.at(g_rate, el, gl)
    np.add.at(g, el, lam * gl)
    np.add.at(J, el, lam * Jl)
    return (g, *condense(g, J, locked, compliance, rate=g_rate))


def _random_loads(rng, n):
    """0 to 3 points per element (the solver's 3 Gauss points and others)."""
    counts = rng.integers(0, 4, n)
    ptr = np.r_[0, np.cumsum(counts)].astype(np.int64)
    m = int(ptr[-1])
    pm = rng.normal(size=(m, 3))
    pm[::3] = 0.0  # force-only points take a shorter branch
    return ptr, rng.uniform(0.0, 1.0, m), rng.normal(size=(m, 3)), pm


@needs_numba
@pytest.mark.parametrize("curvature_scale", [0.0, 1.0, 4.0])
@pytest.mark.parametrize("basis", ["material", "global", "mixed"])
def test_distributed_loads_and_strain_bases_match_numpy(curvature_scale, basis):
    # straight (scale 0, K0 aside), curved and twisted elements, several
    # turns at scale 4; forces and moments at points inside the elements,
    # with the load-factor rate condensed in the same solve
    rng = np.random.default_rng(11)
    n = 300
    geometry, state = _random_state(rng, n, curvature_scale)
    glob = {"material": np.zeros(n, bool), "global": np.ones(n, bool),
            "mixed": rng.uniform(size=n) < 0.5}[basis]
    geometry = ElementGeometry(geometry.length, geometry.curvature, geometry.chord_offset,
                               glob)
    C_N, C_M = _spd(rng, n), _spd(rng, n)
    loads = _random_loads(rng, n)
    locked = np.zeros(n, dtype=bool)
    ref = _loaded_reference(geometry, C_N, C_M, state, loads, 0.7, locked, None)
    new = _fast(geometry, C_N, C_M, state, loads=loads, load_factor=0.7, rate=True)
    # the same formulas in another order: round-off, amplified by the
    # condition of J_yy (the states are drawn well-conditioned), as for the
    # unloaded kernel
    for name, a, b in zip(["g", "K", "f", "X", "f_rate", "Z"], ref, new):
        assert a.shape == b.shape, name
        assert _rel(a, b) < 1e-12, (name, _rel(a, b))


@needs_numba
def test_loads_on_a_locked_element_match_numpy():
    # the dense branch: a full turn (exactly 2 pi on element 0), loads added
    # after the end-moment rows as in the numpy equations
    rng = np.random.default_rng(5)
    n = 6
    geometry, state = _random_state(rng, n, 0.3)
    axis = np.array([0.3, -0.4, np.sqrt(1 - 0.25)])
    K0 = geometry.curvature.copy()
    K0[0] = 2 * np.pi * axis / geometry.length[0]
    state["curvature"][0] = 0.0
    glob = np.array([True, False, True, False, True, False])
    geometry = ElementGeometry(geometry.length, K0, geometry.chord_offset, glob)
    locked = closure_rank_loss(geometry, state["curvature"])
    assert locked[0] and not locked[1:].any()
    sec = sr.Section(**BEND_SECTION)
    C_N = np.broadcast_to(sec.C_N, (n, 3, 3))
    C_M = np.broadcast_to(sec.C_M, (n, 3, 3))
    compliance = 1e-8 * geometry.length[:, None] / np.stack(
        [np.linalg.norm(C_N, axis=(1, 2)), np.linalg.norm(C_M, axis=(1, 2))], axis=1)
    loads = (np.arange(0, 3 * n + 1, 3, dtype=np.int64), np.tile([0.1, 0.5, 0.9], n),
             rng.normal(size=(3 * n, 3)), rng.normal(size=(3 * n, 3)))
    ref = _loaded_reference(geometry, C_N, C_M, state, loads, 1.3, locked, compliance)
    new = _fast(geometry, C_N, C_M, state, locked, compliance, loads=loads, load_factor=1.3,
                rate=True)
    # residual: round-off; the condensation of the locked element: to the
    # sensitivity of its regularised J_yy (condition ~1e21, see
    # test_matches_numpy_on_a_locked_element), 1e-6 as there
    assert _rel(ref[0], new[0]) < 1e-14
    for a, b in zip(ref[1:], new[1:]):
        assert _rel(a[1:], b[1:]) < 1e-12
        assert _rel(a[:1], b[:1]) < 1e-6


def _loaded_bend(basis="material", nelems=8):
    beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=nelems),
                   sr.Section(**BEND_SECTION), strain_basis=basis)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 300.0], follower=True)
    model.distributed_force(beam, [0.0, 0.0, 4.0])
    model.distributed_moment(beam, [0.0, 50.0, 0.0])
    return beam, model


@needs_numba
@pytest.mark.parametrize("basis", ["material", "global"])
def test_newton_stays_quadratic_with_distributed_loads(basis):
    # distributed force and moment (dead) with a follower tip force, both
    # strain bases, on the compiled path
    _, model = _loaded_bend(basis)
    result = sr.solve(model, steps=3, force_tol=1e-14, moment_tol=1e-14)
    assert result.converged
    # quadratic: e_{k+1} <= C e_k^2 above the round-off floor (as in
    # test_solver.test_newton_converges_quadratically_on_the_bend; linear
    # convergence, e.g. a load tangent left out, makes e_{k+1} / e_k^2 grow
    # like 1 / e_k)
    for hist in result.residual_history[1:]:
        hist = np.array(hist) * 1e-14
        tail = hist[(hist > 1e-13) & (hist < 1e-1)]
        assert tail.size >= 2
        assert np.max(tail[1:] / tail[:-1] ** 2) < 100.0


@needs_numba
def test_compiled_condensed_tangent_with_distributed_loads_matches_finite_differences():
    from skfem_reissner.testing import check_reduced_tangent

    beam, model = _loaded_bend("global", nelems=3)
    model.distributed_force(beam, [1.0, -2.0, 0.5])
    result = sr.solve(model, steps=2)
    # the reduced residual's derivative (element unknowns solved again at
    # each perturbed state), central differences with h = 1e-6: the
    # truncation error is ~h^2 relative, round-off ~eps / h
    assert check_reduced_tangent(model, result.states[-1], 1.0) < 1e-6
    s = result.states[-1]
    s = type(s)(s.positions + 0.5, s.quaternions, s.strains + 0.01, s.curvatures - 0.01,
                s.forces, s.moments)
    assert check_reduced_tangent(model, s, 0.5) < 1e-6


def test_package_without_numba_says_it_needs_numba():
    # numba is a core dependency: without it the import fails, naming it
    code = (
        "import sys; sys.modules['numba'] = None\n"
        "try:\n"
        "    import skfem_reissner\n"
        "except ImportError as err:\n"
        "    assert 'needs numba' in str(err), err\n"
        "else:\n"
        "    raise AssertionError('no error')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def _random_band(rng, n, k, diagonal):
    ab = np.zeros((3 * k + 1, n), order="F")
    ab[k:] = rng.standard_normal((2 * k + 1, n))
    ab[2 * k] += diagonal
    for j in range(n):  # entries outside the matrix stay zero
        ab[: max(0, 2 * k - j), j] = 0.0
        ab[2 * k + n - j :, j] = 0.0
    return ab


@needs_numba
@pytest.mark.parametrize(("n", "k", "diagonal"), [(300, 11, 0.0), (300, 23, 0.5), (7, 3, 0.0),
                                                  (1, 0, 2.0), (50, 1, 0.0)])
def test_band_lu_matches_lapack_dgbsv(n, k, diagonal):
    """Partial pivoting on weak diagonals (row interchanges on most columns),
    one and several right-hand sides: the same solution as LAPACK to
    round-off (both are the same algorithm; the condition of these random
    matrices is 1e2 to 1e4)."""
    from scipy.linalg import lapack

    rng = np.random.default_rng(n + k)
    ab = _random_band(rng, n, k, diagonal)
    b = rng.standard_normal((n, 3))
    _, ipiv, ref, info = lapack.dgbsv(k, k, ab.copy(order="F"), b)
    assert info == 0
    if n > 10:
        assert np.count_nonzero(ipiv - 1 != np.arange(n)) > n // 4  # pivoting happened
    for rhs, want in ((b, ref), (b[:, 0], ref[:, 0])):
        x, info = band_kernels.band_lu_solve(ab.copy(order="F"), k, rhs, tau=1.0)
        assert info == 0 and x.shape == rhs.shape
        assert np.allclose(x, want, rtol=0, atol=1e-11 * np.abs(want).max())
    # threshold pivoting (the default): fewer interchanges, residual at round-off
    A = np.zeros((n, n))
    for j in range(n):
        for i in range(max(0, j - k), min(n, j + k + 1)):
            A[i, j] = ab[2 * k + i - j, j]
    x, info = band_kernels.band_lu_solve(ab.copy(order="F"), k, b)
    assert info == 0
    backward = np.abs(A @ x - b).max() / (np.abs(A).max() * np.abs(x).max() * n)
    assert backward < 1e-15


@needs_numba
def test_band_lu_reports_a_zero_pivot_and_checks_input():
    ab = np.zeros((4, 3), order="F")
    ab[2] = [1.0, 0.0, 1.0]  # diagonal with a zero, nothing to pivot with
    _, info = band_kernels.band_lu_solve(ab, 1, np.ones(3))
    assert info == 2
    with pytest.raises(ValueError, match="Fortran"):
        band_kernels.band_lu_solve(np.zeros((4, 3)), 1, np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        band_kernels.band_lu_solve(np.zeros((4, 3), order="F"), 1, np.ones(4))
    with pytest.raises(ValueError, match="tau"):
        band_kernels.band_lu_solve(np.zeros((4, 3), order="F"), 1, np.ones(3), tau=0.0)


@needs_numba
def test_band_lu_threshold_pivoting_on_bonded_layers():
    """The tangent of two bonded layers (penalty-like couplings): LAPACK's
    partial pivoting swaps on many rows, threshold pivoting on fewer, and
    both solve to a backward error at round-off."""
    import skfem_reissner as sr
    from skfem_reissner.interface.laws import Linear
    from skfem_reissner.solvers.iteration import _linearize
    from skfem_reissner.solvers.system import DiscreteSystem

    n, h = 40, 0.02
    sec = sr.Section(1e4, 1e9, 1e9, 1.0, 1.0, 1.0)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [1, 0, h / 2], n), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [1, 0, -h / 2], n), sec)
    model = sr.Model([top, bot])
    model.clamp(top, "start")
    model.clamp(bot, "start")
    model.interface(top, bot, Linear([1e5, 1e9, 1e9]), offset_a=[0, 0, -h / 2],
                    offset_b=[0, 0, h / 2])
    comp = DiscreteSystem(model)
    lin = _linearize(comp, comp.initial, 1.0)
    asm = comp.assembler
    ab = asm.band([m for _, m in lin.groups]).copy(order="F")
    k, nf = asm.half_bandwidth, asm.nfree
    A = np.zeros((nf, nf))
    for j in range(nf):
        for i in range(max(0, j - k), min(nf, j + k + 1)):
            A[i, j] = ab[2 * k + i - j, j]
    b = A @ np.random.default_rng(3).standard_normal(nf)
    ipiv = np.empty(nf, dtype=np.int64)
    swaps = {}
    for tau in (1.0, 0.1):
        xt = b[None, :].copy()
        info, ku = band_kernels._band_lu_solve(k, ab.copy(order="F").reshape(-1, order="F"),
                                               nf, 3 * k + 1, xt, ipiv, tau)
        swaps[tau] = np.count_nonzero(ipiv != np.arange(nf))
        assert info == 0 and k <= ku <= 2 * k
        x = xt[0]
        assert np.abs(A @ x - b).max() / (np.abs(A).max() * np.abs(x).max()) < 1e-14
    assert swaps[1.0] > nf // 3 and swaps[0.1] < 0.8 * swaps[1.0]


def test_add_at_sums_repeated_indices_like_numpy():
    """The compiled scatter (or its numpy fallback) against ``numpy.add.at``,
    with many repeated indices; exact, since both add in the same order."""
    rng = np.random.default_rng(5)
    dofs = rng.integers(0, 50, size=(200, 24))
    values = rng.standard_normal((200, 24))
    want = rng.standard_normal(50)
    got = want.copy()
    np.add.at(want, dofs, values)
    assert band_kernels.add_at(got, dofs, values) is got
    assert np.array_equal(got, want)
    with pytest.raises(IndexError):
        band_kernels.add_at(np.zeros(3), np.array([[0, 3]]), np.ones((1, 2)))
    with pytest.raises(ValueError, match="shapes"):
        band_kernels.add_at(np.zeros(3), np.array([[0, 1]]), np.ones((2, 1)))


def test_two_gauss_points_integrate_a_distributed_load_to_far_below_the_element_error(
        monkeypatch):
    # a quarter arc (radius 1) clamped at one end under a dead uniform force and
    # moment: the tip with the load's two Gauss points per element and with three
    # differ by far less than either's discretisation error (measured: 5.3e-2
    # and 5.35e-2 on 2 elements, the same to 3 digits from 4 elements on)
    from skfem_reissner.solvers import system

    def tip(n):
        beam = sr.Beam(sr.arc_mesh(1.0, np.pi / 2, n), sr.Section(1e4, 1e4, 1e4, 1.0, 1.0, 1.0))
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.distributed_force(beam, [0.0, 0.0, -2.0])
        model.distributed_moment(beam, [0.1, 0.0, 0.0])
        result = sr.solve(model, steps=4)
        assert result.converged
        return result.positions(beam)[:, -1]

    assert system.DISTRIBUTED_LOAD_POINTS == 2
    reference = tip(512)
    for n in (4, 8):
        two = tip(n)
        monkeypatch.setattr(system, "DISTRIBUTED_LOAD_POINTS", 3)
        three = tip(n)
        monkeypatch.setattr(system, "DISTRIBUTED_LOAD_POINTS", 2)
        error = np.linalg.norm(three - reference)
        assert np.linalg.norm(two - three) < 0.01 * error, (n, two, three, error)
