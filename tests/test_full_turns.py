"""One element wound k full turns about any axis, in one load step (issue 14).

At ``|phi| = 2 pi k`` the closure map ``T(phi)`` loses rank and the element
is *locked* (:func:`skfem_reissner.beam.geometry.closure_rank_loss`). For a
section isotropic in the plane normal to the axis, the weak constitutive
law alone leaves the pure-moment solution a double root (the curvature axis
is free to first order); the locked element's rows normal to ``phi`` come
from the end-moment form of the law, which makes the root simple for every
axis. The reference tips here are computed independently of the element
(matrix exponential of the augmented generator, and the closed-form helix
at full turns).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy_beam import condense, element_equations
from scipy.linalg import expm

import skfem_reissner as sr
from skfem_reissner.beam import element as element_kernels
from skfem_reissner.beam.geometry import (
    LOCK_BAND,
    LOCK_FULL,
    ElementGeometry,
    closure_rank_loss,
    lock_weight,
)
from skfem_reissner.math import rotations as rot

L = 10.0
EI = 100.0
ISOTROPIC = {"EA": 1e4, "GA2": 1e4, "GA3": 1e4, "GJ": EI, "EI2": EI, "EI3": EI}
# the compiled element kernel (the numpy one is the oracle of the element
# tests below and in test_fast_kernels.py)
KERNELS = ["auto"]
# iterations of the one load step (seen: 2 to 5, also at 0.999 and 1.001 turns)
MAX_ITERATIONS = 6


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


_RNG = np.random.default_rng(14)
AXES = {
    "G2": [0.0, 1.0, 0.0],
    "G3": [0.0, 0.0, 1.0],
    "G1": [1.0, 0.0, 0.0],  # pure twist
    "issue": [0.0, 0.6, 0.8],
    "G3-tilted-1e-9": [0.0, 1e-9, 1.0],  # breaks the planar symmetry of G3
    **{f"random{i}": _unit(_RNG.normal(size=3)) for i in range(4)},  # axial components
}
# initial frames R0 (columns G1, G2, G3 in the global basis): the beam lies along G1
FRAMES = {
    "x": np.eye(3),
    "rotated": rot.exp_matrix(np.array([0.7, -1.9, 2.4])),
}


def _tip(R0, kappa, length):
    """Tip position and rotation of a constant-curvature rod from the origin.

    ``r(L) = int_0^L R0 exp(s [kappa]) E1 ds`` and ``R(L) = R0 exp(L [kappa])``
    from the exponential of the augmented generator ``[[K, E1], [0, 0]]``.
    """
    A = np.zeros((4, 4))
    A[:3, :3] = np.cross(np.eye(3), kappa)  # [kappa]x: row i is e_i x kappa
    A[:3, 3] = [1.0, 0.0, 0.0]
    E = expm(length * A)
    return R0 @ E[:3, 3], R0 @ E[:3, :3]


def test_reference_tip_is_the_closed_form_helix():
    # at k full turns the tip is L (n . t0) n (n the axis, t0 the initial tangent)
    for k in (1, 2):
        for axis in AXES.values():
            n = _unit(axis)
            r, R = _tip(np.eye(3), 2 * np.pi * k * n / L, L)
            assert np.abs(r - L * n[0] * n).max() < 1e-13 * L
            assert np.abs(R - np.eye(3)).max() < 1e-13


def _model(R0, m, section=ISOTROPIC):
    beam = sr.Beam(sr.line_mesh((0, 0, 0), tuple(L * R0[:, 0]), 1), sr.Section(**section),
                   frames=np.repeat(rot.from_matrix(R0)[:, None], 2, axis=1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", m)
    return beam, model


def _solve_and_check(R0, axis_material, turns, kernel, section=ISOTROPIC):
    """Solve with the moment that winds the element ``turns`` times; tip errors."""
    C_M = np.diag([section["GJ"], section["EI2"], section["EI3"]])
    kappa = 2 * np.pi * turns * _unit(axis_material) / L  # material basis
    m = R0 @ (C_M @ kappa)  # dead end moment (global basis)
    beam, model = _model(R0, m, section)
    result = sr.solve(model, kernel=kernel)
    assert result.converged, result.message
    assert len(result.load_factors) == 2  # one load step
    its = result.iterations[1]
    assert its <= MAX_ITERATIONS
    r_exact, R_exact = _tip(R0, kappa, L)
    tip = result.positions(beam)[:, -1]
    R_tip = rot.to_matrix(result.quaternions(beam)[:, -1])
    return np.abs(tip - r_exact).max() / L, np.abs(R_tip - R_exact).max(), its, result


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("frame", list(FRAMES))
@pytest.mark.parametrize("axis", list(AXES))
@pytest.mark.parametrize("turns", [1, 2])
def test_full_turns_in_one_element_one_step(turns, axis, frame, kernel):
    err, rot_err, _, result = _solve_and_check(FRAMES[frame], AXES[axis], turns, kernel)
    assert err < 1e-10
    assert rot_err < 1e-10
    # the element ends locked, with the curvature of the closed form
    kappa = result.element_results(result.model.beams[0])["curvature_material"][:, 0]
    assert np.abs(kappa - 2 * np.pi * turns * _unit(AXES[axis]) / L).max() < 1e-12 / L


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("fraction", [0.999, 1.001, 1.999, 2.001])
@pytest.mark.parametrize("axis", ["issue", "random0", "random1"])
def test_near_full_turns_in_one_step(fraction, axis, kernel):
    # not locked (the smallest singular value of T is ~1e-3): the weak law
    # alone, ill-conditioned by that factor but a simple root
    err, rot_err, _, _ = _solve_and_check(FRAMES["rotated"], AXES[axis], fraction, kernel)
    assert err < 1e-10
    assert rot_err < 1e-10


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("turns", [1, 2])
def test_full_turns_with_torsion_stiffness_different_from_bending(turns, kernel):
    # GJ != EI2 = EI3: a constant-curvature solution needs an axis in the
    # G2-G3 plane (an eigenvector of C_M); one direction of the axis is then free
    section = dict(ISOTROPIC, GJ=70.0)
    for angle in (0.3, 2.0):
        axis = [0.0, np.cos(angle), np.sin(angle)]
        err, rot_err, _, _ = _solve_and_check(FRAMES["rotated"], axis, turns, kernel, section)
        assert err < 1e-10
        assert rot_err < 1e-10


def _exact_locked_system(axis, turns, section=ISOTROPIC):
    """Element equations at the exact pure-moment solution (clamped end a)."""
    n = _unit(axis)
    C_N = np.diag([section["EA"], section["GA2"], section["GA3"]])
    C_M = np.diag([section["GJ"], section["EI2"], section["EI3"]])
    phi = 2 * np.pi * turns * n
    geometry = ElementGeometry(np.array([L]), np.zeros((1, 3)), np.zeros((1, 3)))
    r_b, _ = _tip(np.eye(3), phi / L, L)
    state = {
        "r_a": np.zeros((1, 3)), "q_a": np.array([[1.0, 0, 0, 0]]),
        "r_b": r_b[None], "q_b": rot.from_rotation_vector(phi[:, None]).T,
        "strain": np.zeros((1, 3)), "curvature": phi[None] / L,
        "force": np.zeros((1, 3)), "moment": (C_M @ phi / L)[None],
    }
    return geometry, C_N, C_M, state


@pytest.mark.parametrize("turns", [1, 2])
def test_the_solution_is_a_simple_root_for_every_axis(turns):
    # the Jacobian of the free unknowns (node b and the element) at the
    # exact solution: with the weak law alone it has two zero singular
    # values for an isotropic section, whatever the axis
    for axis in AXES.values():
        geometry, C_N, C_M, state = _exact_locked_system(axis, turns)
        assert closure_rank_loss(geometry, state["curvature"])[0]
        free = np.arange(6, 24)
        sv = {}
        for locked in (False, True):
            g, J = element_equations(geometry, C_N, C_M, **state, locked=np.array([locked]))
            g[0, 9:12] -= state["moment"][0]  # the end moment
            assert np.abs(g[0, free]).max() < 1e-10 * EI
            sv[locked] = np.linalg.svd(J[0][np.ix_(free, free)], compute_uv=False)
        assert sv[False][-1] < 1e-13 * sv[False][0]
        assert sv[True][-1] > 1e-8 * sv[True][0]  # ~3e-7: the bending compliance


def test_lock_weight_is_smooth():
    t = 2 * np.pi * np.linspace(0.95, 1.05, 20001)
    chi, dchi = lock_weight(t)
    sigma = np.abs(np.sinc(t / (2 * np.pi)))
    assert np.all(chi[sigma <= LOCK_FULL] == 1.0) and np.all(chi[sigma >= LOCK_BAND] == 0.0)
    assert np.all((chi >= 0) & (chi <= 1))
    np.testing.assert_allclose(np.gradient(chi, t), dchi, atol=1e-3 * np.abs(dchi).max())


def _turned_elements(rng, turns, k0_scale):
    """Random elements wound by ``turns`` full turns about random axes, with
    random initial curvature (``k0_scale``), chord offsets and full sections."""
    n = turns.size
    length = rng.uniform(0.5, 2.0, n)
    K0 = k0_scale * rng.normal(size=(n, 3))
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    kappa = 2 * np.pi * turns[:, None] * axes / length[:, None] - K0
    geometry = ElementGeometry(length, K0, 0.05 * rng.normal(size=(n, 3)))
    A = rng.normal(size=(2, n, 3, 3))
    C_N, C_M = A @ A.transpose(0, 1, 3, 2) + 3 * np.eye(3)
    return length, K0, kappa, geometry, C_N, C_M


def test_locked_rows_have_the_consistent_tangent():
    # random (non-equilibrium) locked states, any section, central differences;
    # exactly k turns, and in the blend of the end-moment and the weak rows
    rng = np.random.default_rng(2)
    turns = np.array([1, 2, 1, 2, 1.004, 0.996, 1.99])
    n = turns.size
    _, _, kappa, geometry, C_N, C_M = _turned_elements(rng, turns, 1.0)
    state = {
        "r_a": rng.normal(size=(n, 3)), "q_a": rot.from_rotation_vector(rng.normal(size=(3, n))).T,
        "r_b": rng.normal(size=(n, 3)), "q_b": rot.from_rotation_vector(rng.normal(size=(3, n))).T,
        "strain": 0.1 * rng.normal(size=(n, 3)), "curvature": kappa,
        "force": rng.normal(size=(n, 3)), "moment": rng.normal(size=(n, 3)),
    }
    locked = closure_rank_loss(geometry, kappa)
    assert locked.all()
    chi, _ = lock_weight(2 * np.pi * turns)
    assert np.all(chi[:4] == 1.0) and np.all((chi[4:] > 0.05) & (chi[4:] < 0.95))
    g, J = element_equations(geometry, C_N, C_M, **state)
    g_weak, _ = element_equations(geometry, C_N, C_M, **state, locked=np.zeros(n, bool))
    assert np.abs(g[:, 15:18] - g_weak[:, 15:18]).max() > 1e-3  # the rows did change

    def shifted(j, h):
        s = {k: v.copy() for k, v in state.items()}
        if j in range(3, 6) or j in range(9, 12):  # spins of q_a, q_b
            key = "q_a" if j < 6 else "q_b"
            d = np.zeros((3, n))
            d[j % 3] = h
            s[key] = rot.multiply(rot.from_rotation_vector(d), s[key].T).T
        else:
            key, col = {0: ("r_a", 0), 6: ("r_b", 6), 12: ("strain", 12), 15: ("curvature", 15),
                        18: ("force", 18), 21: ("moment", 21)}[j - j % 3]
            s[key][:, j - col] += h
        return element_equations(geometry, C_N, C_M, **s, tangent=False, locked=locked)[0]

    h = 1e-6
    Jfd = np.stack([(shifted(j, h) - shifted(j, -h)) / (2 * h) for j in range(24)], axis=2)
    assert np.abs(J - Jfd).max() < 1e-7 * np.abs(J).max()


def test_kernels_agree_on_locked_elements_in_the_blend():
    # locked elements with 0 < chi < 1 and chi = 1 next to ordinary ones;
    # the closure is far from singular in the blend, so both agree closely
    rng = np.random.default_rng(7)
    turns = np.array([0.996, 1.004, 1.993, 2.008, 0.9999, 0.3, 1.6])
    n = turns.size
    length, K0, kappa, geometry, C_N, C_M = _turned_elements(rng, turns, 0.3)
    q_a = rot.from_rotation_vector(rng.normal(size=(3, n)))
    # end b close to the closure (a closure mismatch far from a half turn)
    q_b = rot.multiply(rot.from_rotation_vector(0.2 * rng.normal(size=(3, n))),
                       rot.multiply(q_a, rot.from_rotation_vector((length[:, None]
                                                                    * (K0 + kappa)).T)))
    state = {
        "r_a": rng.normal(size=(n, 3)), "q_a": q_a.T, "r_b": rng.normal(size=(n, 3)),
        "q_b": q_b.T, "strain": 0.1 * rng.normal(size=(n, 3)), "curvature": kappa,
        "force": rng.normal(size=(n, 3)), "moment": rng.normal(size=(n, 3)),
    }
    locked = closure_rank_loss(geometry, kappa)
    assert locked.tolist() == [True] * 5 + [False] * 2
    compliance = 1e-8 * length[:, None] / np.stack(
        [np.linalg.norm(C_N, axis=(1, 2)), np.linalg.norm(C_M, axis=(1, 2))], axis=1)
    g, J = element_equations(geometry, C_N, C_M, **state)
    ref = (g, *condense(g, J, locked, compliance))
    new = element_kernels.element_system(geometry, C_N, C_M, *(state[k] for k in (
        "r_a", "q_a", "r_b", "q_b", "strain", "curvature", "force", "moment")),
        locked, compliance)
    for name, a, b in zip("gKfX", ref, new):
        rel = (np.abs(a - b).reshape(n, -1).max(axis=1)
               / np.abs(a).reshape(n, -1).max(axis=1))
        assert rel[:4].max() < 1e-9, name  # the blend, sigma ~ 5e-3 (seen: 8e-11)
        assert rel[4] < 1e-6, name  # chi = 1, sigma = 1e-4: ill-conditioned (seen: 2e-8)
        assert rel[5:].max() < 1e-13, name  # ordinary elements
