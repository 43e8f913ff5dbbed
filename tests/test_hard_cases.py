"""Hard cases with independent references: the solver is right or says why.

* Anisotropy and stiffness ratios: Mattiasson's elastica (tip dead load,
  alpha = P L^2 / EI = 3 and 10; IJNME 17:145-153, Table 1) solved with
  the strong direction, the shear or the axial stiffness up to 1e12 times
  the bending stiffness (units of L^2). The planar answer cannot depend on
  them, the reactions must balance the load to 1e-8, and beyond what double
  precision resolves the run must fail with a message that says so.
* Units: the same problem in other units (stiffness and load scaled
  together) takes the same iterations and gives the same displacements.
* Prescribed rotations beyond pi: the rotation vector is a path, so the end
  of a clamped beam turned by 3 pi or 10 pi about any axis gives the
  constant curvature theta / L in every element for any number of steps,
  and the tip of the exact constant-curvature curve (integrated here with
  scipy from the matrix exponential).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

import skfem_reissner as sr

# Mattiasson (1981), Table 1: alpha -> (w/L, u/L)
MATTIASSON = {3: (0.60325, 0.25442), 10: (0.81061, 0.55500)}


def _cantilever(section, nelems=64, load=(0.0, 0.0, 3.0), steps=1, length=1.0):
    beam = sr.Beam(sr.line_mesh((0, 0, 0), (length, 0, 0), nelems), section)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", list(load))
    return beam, sr.solve(model, steps=steps)


def _equilibrium(beam, result, load):
    """Relative imbalance of the clamp reaction against the tip load (force, moment)."""
    load = np.asarray(load, dtype=float)
    tip = result.positions(beam)[:, -1]
    root = result.positions(beam)[:, 0]
    reaction = result.reaction(beam, "start")
    scale = np.linalg.norm(load)
    ef = np.linalg.norm(reaction[:3] + load) / scale
    em = np.linalg.norm(reaction[3:] + np.cross(tip - root, load)) / (scale * np.linalg.norm(
        tip - root))
    return ef, em


def _check_mattiasson(beam, result, alpha, length=1.0, rel=1e-4):
    # 64 elements: the constant-curvature element errs by O(h^2) ~ 4e-5, and
    # the table has five digits; 1e-4 holds both with a margin
    w_ref, u_ref = MATTIASSON[alpha]
    tip = result.positions(beam)[:, -1]
    assert tip[2] / length == pytest.approx(w_ref, rel=rel)
    assert 1.0 - tip[0] / length == pytest.approx(u_ref, rel=rel)


@pytest.fixture(scope="module")
def isotropic_tip():
    beam, result = _cantilever(sr.Section(1e8, 1e8, 1e8, 1.0, 1.0, 1.0))
    assert result.converged
    return result.positions(beam)[:, -1]


@pytest.mark.parametrize("ratio", [1.0, 1e3, 1e6, 1e9, 1e12])
def test_strong_direction_does_not_change_the_weak_answer(ratio, isotropic_tip):
    # EI3 / EI2 up to 1e12: the load bends the weak way (about G2)
    beam, result = _cantilever(sr.Section(1e8, 1e8, 1e8, 1.0, 1.0, ratio))
    assert result.converged, result.message
    assert min(result.iterations[1:]) >= 1  # a changed load is never accepted untouched
    ef, em = _equilibrium(beam, result, (0, 0, 3.0))
    assert ef < 1e-8 and em < 1e-8
    _check_mattiasson(beam, result, 3)
    # the planar answer is that of the isotropic section (round-off of the
    # solve, whose condition grows with the ratio, sets the tolerance)
    np.testing.assert_allclose(result.positions(beam)[:, -1], isotropic_tip, rtol=0, atol=1e-9)


def test_thin_strip_in_one_step_balances_its_reaction():
    # the strip of the measured failure: EI3 / EI2 = 1e10, alpha = 10 in one
    # requested step; the clamp reaction was 5.0 of 10 before the fix
    h = 1e-5
    sec = sr.Section.rectangle(width=1.0, height=h, E=12 / h**3, nu=0.3)
    beam, result = _cantilever(sec, nelems=128, load=(0, 0, -10.0), steps=1)
    assert result.converged, result.message
    assert min(result.iterations[1:]) >= 1
    ef, em = _equilibrium(beam, result, (0, 0, -10.0))
    assert ef < 1e-8 and em < 1e-8
    tip = result.positions(beam)[:, -1]
    w_ref, u_ref = MATTIASSON[10]
    # 128 elements: O(h^2) error ~ 1e-5 of the five-digit table
    assert -tip[2] == pytest.approx(w_ref, rel=5e-5)
    assert 1.0 - tip[0] == pytest.approx(u_ref, rel=5e-5)


@pytest.mark.parametrize("which", ["axial", "shear", "both"])
@pytest.mark.parametrize("ratio", [1e6, 1e8, 1e10, 1e12])
def test_stiff_axial_and_shear_components(which, ratio):
    # EA / EI and GA / EI (units of L^2, L = 1) up to 1e12: the inextensible,
    # shear-rigid elastica; at 1e6 the extension and shear change w by ~1e-6
    EA = ratio if which in ("axial", "both") else 1e6
    GA = ratio if which in ("shear", "both") else 1e6
    beam, result = _cantilever(sr.Section(EA, GA, GA, 1.0, 1.0, 1.0))
    assert result.converged, result.message
    ef, em = _equilibrium(beam, result, (0, 0, 3.0))
    assert ef < 1e-8 and em < 1e-8
    _check_mattiasson(beam, result, 3)


def test_beyond_double_precision_fails_and_says_why():
    # EA L^2 / EI = 1e16 / 64^2 per element: the solve cannot resolve it
    _, result = _cantilever(sr.Section(1e16, 1e16, 1e16, 1.0, 1.0, 1.0))
    assert not result.converged
    assert "double precision" in result.message and "element length" in result.message, \
        result.message
    assert "residual at beam node" in result.message or "residual at beam element" in \
        result.message


@pytest.mark.parametrize("unit", [1e-9, 1e9])
def test_units_do_not_change_the_iterations(unit):
    # stiffness and load in other units: the same displacements, the same steps
    def run(s):
        return _cantilever(sr.Section(1e6 * s, 1e6 * s, 1e6 * s, 0.7 * s, 1.0 * s, 5.0 * s),
                           nelems=16, load=(0, 2.0 * s, 3.0 * s), steps=2)

    b1, r1 = run(1.0)
    b2, r2 = run(unit)
    assert r1.converged and r2.converged
    assert r1.iterations == r2.iterations
    np.testing.assert_allclose(r2.positions(b2), r1.positions(b1), rtol=0, atol=1e-12)


# --- prescribed rotations beyond pi ----------------------------------------------

def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _constant_curvature_tip(kappa, length=1.0):
    """Tip of the curve r' = exp(s [kappa]) E1 from the origin (independent quadrature)."""
    return quad_vec(lambda s: expm(s * _skew(kappa)) @ np.array([1.0, 0.0, 0.0]), 0.0, length,
                    epsabs=1e-14, epsrel=1e-14)[0]


AXES = [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.6, 0.8]), np.array([0.48, 0.6, 0.64]),
        np.array([1.0, 0.0, 0.0])]
# axes whose components all carry round-off at 10 pi (see the test)
SINGULAR_AT_TEN_PI = {1, 2}


@pytest.mark.parametrize("turn", [3.0, 10.0])
@pytest.mark.parametrize("axis", range(len(AXES)))
@pytest.mark.parametrize("steps", [1, 2, 4, 7])
def test_prescribed_rotation_is_a_path(turn, axis, steps):
    theta = turn * np.pi * AXES[axis]
    beam = sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 8), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.prescribe(beam, "end", rotation=list(theta))
    result = sr.solve(model, steps=steps)
    if turn == 10.0 and axis in SINGULAR_AT_TEN_PI:
        # five full turns bring the end frame back to the initial one: every
        # constant curvature of length 10 pi / L is then an equilibrium (a
        # sphere of them), the tangent is singular at load factor 1 and
        # round-off moves the iteration along that family. The solve must
        # stop and say so, having followed the unique path up to there.
        assert not result.converged
        assert "singular" in result.message and "not unique" in result.message
        assert result.load_factors[-1] > 0.9999
        lam = result.load_factors[-1]
        kappa = result.element_results(beam)["curvature_material"]
        np.testing.assert_allclose(kappa, np.repeat(lam * theta[:, None], 8, axis=1),
                                   rtol=0, atol=1e-6)
        return
    assert result.converged, result.message
    # pure bending (and twist about x): constant curvature theta / L, the same
    # for any number of steps (the wrong branch gives theta - 2 pi k)
    kappa = result.element_results(beam)["curvature_material"]
    np.testing.assert_allclose(kappa, np.repeat(theta[:, None], 8, axis=1), rtol=0, atol=1e-10)
    tip = result.positions(beam)[:, -1]
    np.testing.assert_allclose(tip, _constant_curvature_tip(theta), rtol=0, atol=1e-10)


# --- stiff foundations far from the origin ---------------------------------------

def _stiff_foundation(origin, k=4e4, P=1.0, n=400):
    from skfem_reissner.interface.laws import Linear

    lam = (k / 4.0) ** 0.25  # EI = 1: lambda = 10, the load's zone is 0.1 long
    L = 20.0 / lam
    x0 = np.asarray(origin, dtype=float)
    beam = sr.Beam(sr.line_mesh(x0 + [-L / 2, 0, 0], x0 + [L / 2, 0, 0], n),
                   sr.Section(1e8, 1e8, 1e8, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.foundation(beam, Linear(k))
    mid = n // 2
    model.fix(beam, mid, ["theta^1"])  # a centroid foundation holds no torsion
    model.force(beam, mid, [0.0, -P, 0.0])
    result = sr.solve(model)
    return beam, result, lam


@pytest.mark.parametrize("far", [1e4, 1e6])
def test_stiff_foundation_far_from_the_origin(far):
    # the foundation's forces k (x - x0) are differences of coordinates of
    # size `far`: their round-off, eps k far, is far above force_tol times the
    # load. The solve must still converge (on the round-off floor) to the
    # answer at the origin, to the precision the coordinates are stored to.
    b0, r0, lam = _stiff_foundation([0.0, 0.0, 0.0])
    b1, r1, _ = _stiff_foundation([far, -far / 3, far / 7])
    assert r0.converged and r1.converged, (r0.message, r1.message)
    assert max(r1.iterations) <= max(r0.iterations) + 2
    w0 = r0.displacements(b0)[1]
    w1 = r1.displacements(b1)[1]
    scale = np.abs(w0).max()
    # Hetenyi's w(0) = P lambda / (2 k) = 10 / 8e4 = 1.25e-4 (slopes ~1e-3:
    # geometric non-linearity ~1e-6); the mesh (lambda h = 0.05) errs by ~2e-4
    assert scale == pytest.approx(lam / (2 * 4e4), rel=1e-3)
    # coordinates of size `far` hold a displacement to eps * far
    assert np.abs(w1 - w0).max() < 100 * np.finfo(float).eps * far


# --- snap-through of a deep arch: the limit load located ---------------------------

def _deep_arch(nelems=40):
    """Clamped-hinged circular arch of 215 degrees, R = 100, point load at the
    crown towards the centre, held in its plane (DaDeppo and Schmidt; Simo
    and Vu-Quoc 1986 give the limit load 897 for EI = 1e6, i.e.
    P R^2 / EI = 8.97). Here EI = 1, EA = GA = 1e8 (nearly inextensible);
    load factor 1 is P = 1000 EI / R^2."""
    R, angle = 100.0, np.deg2rad(215.0)
    beam = sr.Beam(sr.arc_mesh(radius=R, angle=angle, nelems=nelems),
                   sr.Section(1e8, 1e8, 1e8, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.pin(beam, "end")
    for node in range(1, nelems + 1):
        model.fix(beam, node, ["r^3", "theta^1", "theta^2"])
    towards_centre = np.array([-np.sin(angle / 2), np.cos(angle / 2), 0.0])
    model.force(beam, nelems // 2, list(1000.0 / R**2 * towards_centre))
    return model


def test_deep_arch_limit_load_located_to_the_discrete_limit():
    result = sr.solve_path(_deep_arch())
    assert result.converged, result.message
    top = result.located_limits[0]
    assert top.located and top.kind == "maximum"
    lam = top.load_factor
    # the literature value at a converged mesh (897 for EI = 1e6: 8.97 EI / R^2);
    # 40 elements are 0.5 % stiff
    assert 1000.0 * lam == pytest.approx(8.97, rel=1e-2)
    # the discrete limit itself, bracketed independently by load control:
    # Newton reaches 1 - 1e-6 of the located load and cannot pass 1 + 1e-6
    below = sr.solve(_deep_arch(), steps=20, load_factors=[lam * (1 - 1e-6)], max_steps=400)
    above = sr.solve(_deep_arch(), steps=20, load_factors=[lam * (1 + 1e-6)], max_steps=400)
    assert below.converged, below.message
    assert not above.converged
