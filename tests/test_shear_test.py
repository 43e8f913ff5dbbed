"""Adhesive laws and the shear test (VERIFICATION.md: the tanh adhesive law)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest, build_shear_test, run_shear_test
from skfem_reissner.interface.laws import Linear, TanhAdhesive, TanhDamage, Unilateral
from skfem_reissner.testing import check_law_tangent


def test_tanh_peak_matches_verification():
    law = TanhAdhesive(1.0, d0=1.0, w=0.1)
    dp, fmax = law.peak()
    assert dp == pytest.approx(0.860706, abs=1e-6)
    assert fmax == pytest.approx(0.810706, abs=1e-6)
    d = np.linspace(0.0, 3.0, 300001)
    t, dt = law.traction(np.c_[d, 0 * d, 0 * d])
    assert d[np.argmax(t[:, 0])] == pytest.approx(dp, abs=2e-5)
    # past the peak the stiffness along the gap is negative
    past = (d > dp + 1e-3) & (d < law.d0 + 20 * law.w)
    assert np.all(dt[past, 0, 0] < 0) and np.all(dt[d < dp - 1e-3, 0, 0] > 0)


@pytest.mark.parametrize("law", [
    TanhAdhesive([1.0, 2.0, 3.0], 1.0, 0.1),
    Unilateral(TanhAdhesive(2.0, 1.0, 0.1), k=50.0, component=2),
    Linear([1.0, 0.5, 2.0]),
])
@pytest.mark.parametrize("distance", [1e-12, 1e-6, 0.3, 0.86, 1.0, 1.2, 2.0])
def test_law_tangents_match_finite_differences(law, distance):
    rng = np.random.default_rng(3)
    g = rng.normal(size=(6, 3))
    g = distance * g / np.linalg.norm(g, axis=1)[:, None]
    if isinstance(law, Unilateral):
        if distance < 1e-3:
            pytest.skip("the contact switch is inside the difference step")
        g[:, 2] = np.where(np.abs(g[:, 2]) < 0.2 * distance, 0.5 * distance, g[:, 2])
    # central differences with h ~ 1e-7 |gap|: ~1e-8 relative truncation
    assert check_law_tangent(law, g, h=1e-6 if distance < 1e-3 else 1e-7) < 1e-6


def test_damage_law_branches():
    law = TanhDamage(1.0, 1.0, 0.1)
    h0 = law.initial_history(3)
    g = np.array([[1.1, 0, 0], [0.5, 0, 0], [0, 0.9, 0]])
    # loading from a fresh state: the elastic law
    assert np.allclose(law.traction(g, h0)[0], TanhAdhesive(1.0, 1.0, 0.1).traction(g)[0])
    h = law.updated_history(g, h0)
    assert np.allclose(h, [1.1, 0.5, 0.9])
    # unloading along the secant: linear in the gap, tangent is the secant
    gu = 0.5 * g
    t, dt = law.traction(gu, h)
    s = TanhAdhesive(1.0, 1.0, 0.1).bond_factor(g)
    assert np.allclose(t, s[:, None] * gu)
    assert np.allclose(dt, s[:, None, None] * np.eye(3))
    assert check_law_tangent(law, gu, h) < 1e-8
    assert check_law_tangent(law, 1.3 * g, h) < 1e-6  # reloading past the history


def _params(**kw):
    base = {"nelems": 24}
    base.update(kw)
    return ShearTest(**base)


def test_shear_test_rises_peaks_breaks_and_returns():
    p = _params()
    out = run_shear_test(p)
    r = out.result
    assert r.converged, r.message
    peak, _ = out.peak
    i = int(np.argmax(out.force))
    assert 0 < i < len(out.force) - 1
    assert np.all(np.diff(out.force[: i + 1]) > 0)  # rises to the peak
    # the bond breaks: snap-back followed (the imposed displacement turns back)
    assert r.limit_points and np.any(np.diff(out.imposed) < 0)
    assert abs(out.force[-1]) < 1e-8 * peak and abs(out.force_grip[-1]) < 1e-8 * peak
    # both beams back in their initial shape (the upper one moved by the grip)
    assert np.abs(r.displacements(out.lower)).max() < 1e-8 * p.length
    moved = np.array([[out.imposed[-1]], [0.0], [0.0]])
    assert np.abs(r.displacements(out.upper) - moved).max() < 1e-8 * p.length
    # the clamp and the grip carry the same axial force throughout
    assert np.abs(out.force - out.force_grip).max() < 1e-6 * peak


_PEAK = {}


def _peak_displacement():
    if "u" not in _PEAK:
        _PEAK["u"] = run_shear_test(_params()).peak[1]
    return _PEAK["u"]


def _cycle(irreversible, up=0.95, low=0.3):
    # up: a fraction of the peak's imposed displacement, before the break
    p = _params(irreversible=irreversible)
    model, lower, _upper = build_shear_test(p)
    peak_lam = _peak_displacement() / p.pull
    r = sr.solve(model, steps=10,
                 load_factors=[low * peak_lam, up * peak_lam, 0.0, low * peak_lam])
    assert r.converged, r.message
    lam = r.load_factors
    force = np.array([-r.reaction(lower, "start", s)[0] for s in range(len(lam))])
    first = int(np.flatnonzero(np.isclose(lam, low * peak_lam))[0])
    last = len(lam) - 1
    return r, force, first, last


def test_load_unload_cycle_is_elastic_before_the_break():
    r, force, first, last = _cycle(False)
    assert force[last] == pytest.approx(force[first], rel=1e-9)
    zero = int(np.flatnonzero(r.load_factors == 0.0)[-1])
    assert abs(force[zero]) < 1e-9 * force.max()
    assert np.abs(r.displacements(r.model.beams[0], zero)).max() < 1e-9


def test_irreversible_law_debonds_and_reloads_softer():
    r, force, first, last = _cycle(True)
    history = r.interface(0)["history"]
    d0 = r.model.interfaces[0].law.d0
    arclength = r.interface(0)["arclength"]
    # a debonded length (stiffness below half, d_max > d0) is left behind,
    # most damaged at the overlap ends (shear lag)
    debonded = arclength[history > d0]
    assert debonded.size > 0
    assert max(history[0], history[-1]) > history[history.size // 2]
    assert force[last] < force[first] * (1 - 1e-3)  # softer on reloading
    # the elastic law on the same cycle retraces its curve (see the test above)


def test_peak_force_converges_under_refinement():
    # below ~20 elements per beam the overlap (1/4 of the beam) is too coarse
    # for the shear lag; from 24 on the peak converges
    meshes = [24, 48, 96]
    peaks = [run_shear_test(_params(nelems=n)).peak[0] for n in meshes]
    diffs = np.abs(np.diff(peaks))
    assert diffs[1] < 0.5 * diffs[0]
    rate = np.log2(diffs[0] / diffs[1])
    assert rate > 1.0
    # the peaks are located between path points (no sampling error): the
    # mesh error of 48 elements is ~1.5e-3 (docs/precision.md: 1.1e-3 at 50)
    assert diffs[1] < 2e-3 * peaks[-1]


def _work_and_energy(out):
    """External work (cubic spline in the step index) and stored energy."""
    r = out.result
    U, F = out.imposed, out.force_grip
    t = np.arange(U.size, dtype=float)
    Us, Fs = CubicSpline(t, U), CubicSpline(t, F)
    x, w = np.polynomial.legendre.leggauss(6)
    work = np.zeros(U.size)
    for i in range(1, U.size):
        tq = (i - 1) + 0.5 * (x + 1.0)
        work[i] = work[i - 1] + 0.5 * np.sum(w * Fs(tq) * Us(tq, 1))
    energy = np.array([r.strain_energy(s) for s in range(U.size)])
    return work, energy


def test_work_equals_stored_energy_along_the_path():
    # the elastic discrete system has a potential: the work of the grip
    # equals the stored energy (beams + bond; the broken bond keeps its
    # fracture energy) at every converged step, relative to the largest
    # stored energy (at the first steps both are ~0). The check is limited by the
    # quadrature of the work along the path: 1e-6 on the smooth rise (to 90 %
    # of the peak), and
    # through the snap-back it falls with the arc length at 4th order
    # (measured: 1.5e-4 with 128 steps, 1.3e-6 with 428, 1.1e-7 with 1691).
    coarse = run_shear_test(_params())
    work, energy = _work_and_energy(coarse)
    ipeak = int(np.argmax(coarse.force))
    rise = np.flatnonzero(coarse.force[:ipeak] < 0.9 * coarse.force[ipeak])
    assert np.abs(work[rise] - energy[rise]).max() < 1e-6 * energy.max()
    err_coarse = np.abs(work - energy).max() / energy.max()
    fine = run_shear_test(_params(initial_increment=0.005, max_arc_length=1.0))
    work, energy = _work_and_energy(fine)
    err_fine = np.abs(work - energy).max() / energy.max()
    steps = len(fine.imposed) / len(coarse.imposed)
    assert err_fine < 1e-5
    assert np.log(err_coarse / err_fine) / np.log(steps) > 3.0


def test_the_shear_test_takes_graded_meshes_and_refuses_misplaced_ones():
    from skfem_reissner import _checks

    p = ShearTest(nelems=8)
    x0 = p.length - p.overlap

    def mesh(x, z):
        return sr.polyline_mesh(np.stack([x, np.zeros_like(x), np.full_like(x, z)], axis=1))

    lower_x = np.r_[np.linspace(0.0, x0, 5), np.linspace(x0, p.length, 9)[1:]]
    upper_x = np.r_[np.linspace(x0, p.length, 9), np.linspace(p.length, x0 + p.length, 5)[1:]]
    model, lower, upper = build_shear_test(p, meshes=(mesh(lower_x, 0.0),
                                                      mesh(upper_x, p.thickness)))
    assert (lower.nelems, upper.nelems) == (12, 12)
    assert model.interfaces[0].beam_a is lower
    with pytest.raises(_checks.InputError, match="the upper beam's mesh runs from"):
        build_shear_test(p, meshes=(mesh(lower_x, 0.0), mesh(upper_x, 0.0)))
    with pytest.raises(_checks.InputError, match="must be a pair"):
        build_shear_test(p, meshes=mesh(lower_x, 0.0))
