"""Element kernel: consistent tangent, interior kinematics, constant-strain exactness."""

import numpy as np
import pytest
from numpy_beam import (
    element_equations,
    fd_element_tangent,
    interior_point_kinematics,
    interior_point_load,
)

from skfem_reissner.beam.geometry import ElementGeometry, closure_rank_loss, element_geometry
from skfem_reissner.math import rotations as rot
from skfem_reissner.testing import check_element_tangent


def _spd(rng, n):
    A = rng.normal(size=(n, 3, 3))
    return A @ A.transpose(0, 2, 1) + 3.0 * np.eye(3)


def _random_state(rng, n, curvature_scale, global_strain=None):
    def quat(scale):
        return rot.from_rotation_vector(scale * rng.normal(size=(3, n))).T

    geometry = ElementGeometry(
        rng.uniform(0.5, 2.0, n), rng.normal(size=(n, 3)), 0.05 * rng.normal(size=(n, 3)),
        global_strain,
    )
    state = {
        "r_a": rng.normal(size=(n, 3)), "q_a": quat(2.0), "r_b": rng.normal(size=(n, 3)),
        "q_b": quat(2.0), "strain": 0.1 * rng.normal(size=(n, 3)),
        "curvature": curvature_scale * rng.normal(size=(n, 3)),
        "force": rng.normal(size=(n, 3)), "moment": rng.normal(size=(n, 3)),
    }
    return geometry, state


@pytest.mark.parametrize("mixed_bases", [False, True])
@pytest.mark.parametrize("curvature_scale", [0.0, 1.0, 5.0])
def test_element_tangent_matches_finite_differences(curvature_scale, mixed_bases):
    # random curved and twisted, non-equilibrium states, element winding up to
    # several radians; central differences with h = 1e-6 are accurate to
    # ~1e-9 relative here, so 1e-6 leaves a wide margin. mixed_bases: half
    # the elements keep their translational strain in the global basis
    rng = np.random.default_rng(1)
    mask = np.arange(8) % 2 == 0 if mixed_bases else None
    geometry, state = _random_state(rng, 8, curvature_scale, mask)
    C_N, C_M = _spd(rng, 8), _spd(rng, 8)
    # the numpy oracle's 24 x 24 tangent
    assert fd_element_tangent(geometry, C_N, C_M, state) < 1e-6
    # the compiled kernel's condensed K and X against the condensation of the
    # finite-difference tangent of its residual (the same accuracy, times
    # the condition of J_yy, ~1e2 on these states)
    assert check_element_tangent(geometry, C_N, C_M, state) < 1e-6


@pytest.mark.parametrize("mixed_bases", [False, True])
def test_interior_point_kinematics_and_load_tangent(mixed_bases):
    rng = np.random.default_rng(2)
    n, m = 5, 9
    mask = np.array([True, False, True, True, False]) if mixed_bases else None
    geometry, state = _random_state(rng, n, 2.0, mask)
    el = rng.integers(0, n, m)
    xi = rng.uniform(0.0, 1.0, m)
    off = rng.normal(size=(m, 3))
    f = rng.normal(size=(m, 3))
    mu = rng.normal(size=(m, 3))
    names = ["r_a", "q_a", "r_b", "q_b", "strain", "curvature", "force", "moment"]

    def evaluate(s, tangent):
        kin = interior_point_kinematics(
            geometry, el, xi, off, s["r_a"][el], s["q_a"][el], s["strain"][el],
            s["curvature"][el],
        )
        return kin, interior_point_load(kin, f, mu, tangent)

    kin, (_, J) = evaluate(state, True)
    h = 1e-6
    Jfd = np.zeros_like(J)
    Jpfd = np.zeros_like(kin["Jp"])
    for k in range(24):
        out = []
        for sgn in (1, -1):
            s = {key: v.copy() for key, v in state.items()}
            blk, c = divmod(k, 3)
            if names[blk].startswith("q"):
                d = np.zeros((n, 3))
                d[:, c] = sgn * h
                s[names[blk]] = rot.multiply(rot.from_rotation_vector(d.T), s[names[blk]].T).T
            else:
                s[names[blk]][:, c] += sgn * h
            out.append(evaluate(s, False))
        Jfd[:, :, k] = (out[0][1][0] - out[1][1][0]) / (2 * h)
        Jpfd[:, :, k] = (out[0][0]["p"] - out[1][0]["p"]) / (2 * h)
    assert np.abs(J - Jfd).max() < 1e-6 * np.abs(Jfd).max()
    assert np.abs(kin["Jp"] - Jpfd).max() < 1e-6 * np.abs(Jpfd).max()


def test_interior_points_at_the_ends_match_the_nodes():
    # xi = 0 is node a; xi = 1 reproduces node b when the closure holds
    rng = np.random.default_rng(3)
    L = np.array([1.3])
    K0 = np.array([[0.4, -1.1, 2.0]])
    geometry = ElementGeometry(L, K0, np.zeros((1, 3)))
    qa = rot.from_rotation_vector(rng.normal(size=3))[None]
    ra = rng.normal(size=(1, 3))
    phi = L[0] * K0[0]
    qb = rot.multiply(qa[0], rot.from_rotation_vector(phi))[None]
    rb = ra + L[0] * rot.rotate(qa[0], rot.tangent_map_apply(phi, np.array([1.0, 0, 0])))
    s = np.array([[0.0, 0.2, -0.1]])
    kin = interior_point_kinematics(
        geometry, np.array([0, 0]), np.array([0.0, 1.0]), np.repeat(s, 2, 0),
        np.repeat(ra, 2, 0), np.repeat(qa, 2, 0), np.zeros((2, 3)), np.zeros((2, 3)),
    )
    assert np.allclose(kin["p"][0], ra[0] + rot.rotate(qa[0], s[0]), atol=1e-14)
    assert np.allclose(kin["p"][1], rb[0] + rot.rotate(qb[0], s[0]), atol=1e-13)


def test_unloaded_curved_twisted_element_has_zero_residual():
    # reference geometry from arbitrary end frames: residual vanishes at rest
    rng = np.random.default_rng(4)
    n = 6
    qa = rot.from_rotation_vector(rng.normal(size=(3, n))).T
    qb = rot.from_rotation_vector(rng.normal(size=(3, n))).T
    ra = rng.normal(size=(n, 3))
    rb = ra + rng.normal(size=(n, 3))
    geometry = element_geometry(ra, rb, qa, qb)
    z = np.zeros((n, 3))
    g, _ = element_equations(geometry, np.eye(3), np.eye(3), ra, qa, rb, qb, z, z, z, z,
                             tangent=False)
    assert np.abs(g).max() < 1e-13


def test_constant_strain_state_is_exact_for_one_element():
    # any constant strain (Gamma, kappa) and its end forces N = R C_N Gamma ...:
    # build the exact end state by the closed-form closure and check that the
    # element equations vanish with the matching multipliers
    rng = np.random.default_rng(5)
    L = 1.7
    geometry = ElementGeometry(np.array([L]), np.array([[0.2, 0.0, 0.5]]), np.zeros((1, 3)))
    Gamma = np.array([0.01, -0.02, 0.03])
    kappa = np.array([0.7, -1.9, 3.1])
    qa = rot.from_rotation_vector(rng.normal(size=3))
    ra = rng.normal(size=3)
    phi = L * (kappa + geometry.curvature[0])
    qb = rot.multiply(qa, rot.from_rotation_vector(phi))
    rb = ra + L * rot.rotate(qa, rot.tangent_map_apply(phi, np.array([1.0, 0, 0]) + Gamma))
    # the multipliers follow from the constitutive rows (linear in N, M)
    C = np.diag([3.0, 2.0, 1.5])
    D = np.diag([1.2, 0.8, 0.9])
    args = [ra[None], qa[None], rb[None], qb[None], Gamma[None], kappa[None]]
    g0, J = element_equations(geometry, C, D, *args, np.zeros((1, 3)), np.zeros((1, 3)))
    A = J[0, 12:18, 18:24]
    NM = np.linalg.solve(A, -g0[0, 12:18])
    g, _ = element_equations(geometry, C, D, *args, NM[None, :3], NM[None, 3:])
    assert np.abs(g[0, 12:]).max() < 1e-12


def test_closure_rank_loss_only_at_full_turns():
    geometry = ElementGeometry(np.ones(4), np.zeros((4, 3)), np.zeros((4, 3)))
    kappa = np.array([[0, 0, 2 * np.pi], [0, 4 * np.pi, 0], [np.pi, 0, 0], [0, 0, 1e-9]])
    assert closure_rank_loss(geometry, kappa).tolist() == [True, True, False, False]
