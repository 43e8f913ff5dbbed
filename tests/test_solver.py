"""Verification of the beam element and the Newton solver (VERIFICATION.md)."""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.math import rotations as rot
from skfem_reissner.testing import check_model_tangent, rigid_motion_residual

# Mattiasson (1981), Table 1: alpha -> (w/L, u/L, theta)
MATTIASSON = {
    1: (0.30172, 0.05643, 0.46135),
    2: (0.49346, 0.16064, 0.78175),
    3: (0.60325, 0.25442, 0.98602),
    5: (0.71379, 0.38763, 1.21537),
    10: (0.81061, 0.55500, 1.43029),
}
# Bathe-Bolourchi 45 degree bend, converged tip positions
BEND = {300: (58.7791, 22.2448, 40.1919), 450: (52.2386, 18.5082, 48.5029),
        600: (47.1504, 15.6848, 53.4749)}
BEND_SECTION = {"EA": 1e7, "GA2": 5e6, "GA3": 5e6, "GJ": 5e6 / 6, "EI2": 1e7 / 12,
                "EI3": 1e7 / 12}


BASES = ["material", "global"]  # basis in which the translational strain is constant


def _cantilever(nelems, length=1.0, section=None, basis="material"):
    section = section or sr.Section(1e9, 1e9, 1e9, 1.0, 1.0, 1.0)
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [length, 0, 0], nelems), section,
                   strain_basis=basis)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    return beam, model


def _rate(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


@pytest.mark.parametrize("basis", BASES)
@pytest.mark.parametrize("nelems", [1, 16])
@pytest.mark.parametrize("turns", [1, 2])
def test_rollup_full_turns_in_one_step(nelems, turns, basis):
    L, EI = 2.0, 3.0
    beam, model = _cantilever(nelems, L, sr.Section(1e4, 1e4, 1e4, 1.0, EI, EI), basis)
    model.moment(beam, "end", [0.0, 0.0, 2 * np.pi * turns * EI / L])
    result = sr.solve(model, steps=1)
    assert result.converged and len(result.load_factors) == 2
    tip = result.positions(beam)[:, -1]
    assert np.abs(tip).max() < 1e-10 * L
    # tip rotation exact: the quaternion is -1 after one turn, +1 after two,
    # and the element curvatures add up to the winding angle
    q = result.quaternions(beam)[:, -1]
    assert np.allclose(q, [(-1.0) ** turns, 0, 0, 0], atol=1e-12)
    kappa = result.element_results(beam)["curvature_material"]
    assert np.sum(kappa[2] * beam.geometry.length) == pytest.approx(2 * np.pi * turns, 1e-12)


@pytest.mark.parametrize("basis", BASES)
@pytest.mark.parametrize("nelems", [1, 3, 10])
def test_half_circle_rollup_exact_on_any_mesh(nelems, basis):
    L, EI = 1.0, 2.0
    beam, model = _cantilever(nelems, L, sr.Section(1e5, 1e5, 1e5, 1.0, EI, EI), basis)
    model.moment(beam, "end", [0.0, 0.0, np.pi * EI / L])
    result = sr.solve(model, steps=1)
    rho = L / np.pi
    s = np.linspace(0, L, nelems + 1)
    exact = np.array([rho * np.sin(s / rho), rho * (1 - np.cos(s / rho)), 0 * s])
    assert np.abs(result.positions(beam) - exact).max() < 1e-12
    # curvature about the binormal: the same in the material and global basis
    er = result.element_results(beam)
    for key in ("curvature_material", "curvature_mid_global"):
        assert np.allclose(er[key], [[0.0], [0.0], [np.pi / L]], atol=1e-10), key


@pytest.mark.parametrize("basis", BASES)
@pytest.mark.parametrize("alpha", sorted(MATTIASSON))
def test_mattiasson_elastica_converges_at_second_order(alpha, basis):
    meshes = [8, 16, 32, 64]
    errs = []
    for n in meshes:
        beam, model = _cantilever(n, basis=basis)
        model.force(beam, "end", [0.0, -float(alpha), 0.0])
        result = sr.solve(model, steps=1)
        assert result.converged
        x = result.positions(beam)[:, -1]
        theta = -rot.to_rotation_vector(result.quaternions(beam)[:, -1])[2]
        errs.append(np.abs(np.array([-x[1], 1 - x[0], theta]) - MATTIASSON[alpha]).max())
    # the table has 5 decimals: the rate is fitted where the error is well
    # above that rounding (1e-5)
    assert _rate(1.0 / np.array(meshes[:3]), errs[:3]) == pytest.approx(2.0, abs=0.1)
    assert errs[-1] < 1e-4


@pytest.mark.parametrize("basis", BASES)
def test_bend_45_degrees_against_converged_and_literature(basis):
    errs = {P: [] for P in BEND}
    meshes = [8, 16, 32, 64]
    iterations = None
    for n in meshes:
        beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=n),
                       sr.Section(**BEND_SECTION), strain_basis=basis)
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.force(beam, "end", [0.0, 0.0, 600.0])
        result = sr.solve(model, steps=4)
        assert result.converged
        for lam, P in ((0.5, 300), (0.75, 450), (1.0, 600)):
            step = int(np.flatnonzero(np.isclose(result.load_factors, lam))[0])
            tip = result.positions(beam, step)[:, -1]
            errs[P].append(np.abs(tip - BEND[P]).max() / 100.0)
        if n == 8:
            tip8 = result.positions(beam)[:, -1]
            # Simo & Vu-Quoc (1986), 8 elements: (47.23, 15.79, 53.37)
            ref = np.array([47.23, 15.79, 53.37])
            assert np.linalg.norm(tip8 - ref) < 0.005 * np.linalg.norm(ref)
        iterations = result.iterations
    for P in BEND:
        assert errs[P][-1] < 1e-4
        assert _rate(1.0 / np.array(meshes), errs[P]) == pytest.approx(2.0, abs=0.15)
    # speed contract: 4 load steps of at most 5 iterations
    assert len(iterations) - 1 == 4 and max(iterations) <= 5


@pytest.mark.parametrize("basis", BASES)
def test_newton_converges_quadratically_on_the_bend(basis):
    beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=16),
                   sr.Section(**BEND_SECTION), strain_basis=basis)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    result = sr.solve(model, steps=4, force_tol=1e-14, moment_tol=1e-14)
    hist = np.array(result.residual_history[-1]) * 1e-14  # scaled residual
    # in the last iterations above the round-off floor: e_{k+1} ~ C e_k^2
    # (the residual is relative to the force and moment scales of the loads,
    # reactions and stress resultants: the first iterations of a step sit
    # near the relative load increment)
    tail = hist[(hist > 1e-13) & (hist < 1e-1)]
    assert tail.size >= 3
    # quadratic: e_{k+1} <= C e_k^2 with one moderate C over the whole tail
    # (linear convergence would make e_{k+1} / e_k^2 grow like 1 / e_k)
    assert np.max(tail[1:] / tail[:-1] ** 2) < 100.0


@pytest.mark.parametrize("basis", BASES)
@pytest.mark.parametrize("direction", [1, 2])
def test_small_load_cantilever_equals_timoshenko(direction, basis):
    # linear range (w/L ~ 1e-8, so geometric non-linearity is ~1e-16)
    L, EI, GA = 2.0, 3.0, 50.0
    sec = sr.Section(1e3, GA, GA, 1.0, EI, EI)
    P = 1e-7
    exact = P * L**3 / (3 * EI) + P * L / GA
    load = np.zeros(3)
    load[direction] = P
    for n in (16, 64):
        beam, model = _cantilever(n, L, sec, basis)
        model.force(beam, "end", load)
        w = sr.solve(model).positions(beam)[direction, -1]
        # constant curvature per element: the only discretisation error is the
        # bending term -P L h^2 / (12 EI), exact in shear
        h = L / n
        assert w == pytest.approx(exact - P * L * h**2 / (12 * EI), rel=1e-9)
    beam, model = _cantilever(8192, L, sec, basis)
    model.force(beam, "end", load)
    w = sr.solve(model).positions(beam)[direction, -1]
    assert w == pytest.approx(exact, rel=1e-8)


def test_axial_and_torsion_exact():
    L, EA, GJ = 2.0, 7.0, 5.0
    beam, model = _cantilever(3, L, sr.Section(EA, 10, 10, GJ, 1, 1))
    model.force(beam, "end", [1e-6, 0, 0])
    model.moment(beam, "end", [1e-6, 0, 0])
    result = sr.solve(model)
    assert result.displacements(beam)[0, -1] == pytest.approx(1e-6 * L / EA, rel=1e-9)
    twist = rot.to_rotation_vector(result.quaternions(beam)[:, -1])[0]
    assert twist == pytest.approx(1e-6 * L / GJ, rel=1e-9)


@pytest.mark.parametrize("direction, reference", [(1, 1.7532e-3), (2, 5.4245e-3)])
def test_pretwisted_cantilever(direction, reference):
    # Width 1.1 along G2 (= y at the root), thickness 0.32 along G3 (= z).
    # A load along the root width bends the stiff way where the moment is
    # largest, so it gives the *smaller* deflection (the integral
    # int (L-x)^2 sin^2(theta) dx / EI_thin = L^3 (1/6 - 1/pi^2) / EI_thin
    # ~ 1.75e-3); VERIFICATION.md lists the two values the other way round.
    # Our section: Saint-Venant J of the rectangle, shear factor 5/6,
    # G = E / (2 (1 + nu)); converged (256 elements) we get 1.7496e-3 and
    # 5.4293e-3, within 0.2 % of the references: the section constants
    # decide the last digits.
    n = 64
    sec = sr.Section.rectangle(width=1.1, height=0.32, E=29e6, nu=0.22)
    mesh = sr.line_mesh([0, 0, 0], [12.0, 0, 0], n)
    beam = sr.Beam(mesh, sec, twist=np.linspace(0, np.pi / 2, n + 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    load = np.zeros(3)
    load[direction] = 1.0
    model.force(beam, "end", load)
    result = sr.solve(model)
    tip = result.displacements(beam)[direction, -1]
    assert tip == pytest.approx(reference, rel=3e-3)


def _bend_model(rotation_vector=None, basis="material"):
    q = rot.from_rotation_vector(np.zeros(3) if rotation_vector is None else rotation_vector)
    mesh = sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=8)
    frames = sr.node_frames(mesh)
    mesh = type(mesh)(rot.rotate(q[:, None], mesh.p), mesh.t)
    frames = rot.multiply(q[:, None], frames)
    beam = sr.Beam(mesh, sr.Section(**BEND_SECTION), frames=frames, strain_basis=basis)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", rot.rotate(q, np.array([0.0, 0.0, 600.0])))
    model.moment(beam, "end", rot.rotate(q, np.array([100.0, -50.0, 20.0])))
    return beam, model, q


@pytest.mark.parametrize("basis", BASES)
def test_objectivity_under_superposed_rotation(basis):
    beam0, model0, _ = _bend_model(basis=basis)
    beam1, model1, q = _bend_model(np.array([0.4, -1.3, 2.2]), basis)
    r0 = sr.solve(model0, steps=4)
    r1 = sr.solve(model1, steps=4)
    pos = rot.rotate(q[:, None], r0.positions(beam0))
    assert np.abs(r1.positions(beam1) - pos).max() < 1e-9 * 100
    e0, e1 = r0.element_results(beam0), r1.element_results(beam1)
    for key in ("strain_material", "curvature_material", "force_mid_material",
                "moment_mid_material"):
        scale = np.abs(e0[key]).max()
        assert np.abs(e1[key] - e0[key]).max() < 1e-7 * scale, key


@pytest.mark.parametrize("basis", BASES)
def test_rigid_motion_gives_zero_strain_and_force(basis):
    beam = sr.Beam(sr.helix_mesh(radius=2.0, pitch=1.0, turns=1.0, nelems=12),
                   sr.Section(1e3, 1e3, 1e3, 10, 10, 10), strain_basis=basis)
    model = sr.Model([beam])
    assert rigid_motion_residual(model, [2.0, -1.0, 0.5], [1.0, 2.0, 3.0]) < 1e-9
    # and solved: a prescribed rigid rotation + translation of one end
    model.prescribe(beam, "start", displacement=[1.0, -2.0, 0.5], rotation=[0.0, 2.5, 1.0])
    result = sr.solve(model, steps=2)
    assert result.converged
    er = result.element_results(beam)
    for key in ("strain_material", "curvature_material", "force_b_global", "moment_b_global"):
        assert np.abs(er[key]).max() < 1e-9, key


@pytest.mark.parametrize("basis", BASES)
def test_model_tangent_with_distributed_and_follower_loads(basis):
    beam = sr.Beam(sr.arc_mesh(radius=2.0, angle=1.0, nelems=3),
                   sr.Section(50, 40, 30, 5, 4, 3), strain_basis=basis)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [1.0, 2.0, -1.0], follower=True)
    model.distributed_force(beam, [0.3, -0.2, 0.5])
    model.distributed_moment(beam, [0.1, 0.2, -0.3])
    result = sr.solve(model, steps=2)
    assert result.converged
    # a deformed, equilibrium state and a perturbed non-equilibrium state
    assert check_model_tangent(model, result.states[-1], 1.0) < 1e-6
    s = result.states[-1]
    s = type(s)(s.positions + 0.01, s.quaternions, s.strains + 0.01, s.curvatures - 0.1,
                s.forces + 0.3, s.moments - 0.2)
    assert check_model_tangent(model, s, 1.0) < 1e-6


def test_uniform_load_cantilever_small_load():
    L, EI, GA = 1.0, 2.0, 40.0
    sec = sr.Section(1e4, GA, GA, 1.0, EI, EI)
    q = 1e-7
    exact = q * L**4 / (8 * EI) + q * L**2 / (2 * GA)
    errs = []
    meshes = [8, 16, 32]
    for n in meshes:
        beam, model = _cantilever(n, L, sec)
        model.distributed_force(beam, [0.0, q, 0.0])
        errs.append(abs(sr.solve(model).positions(beam)[1, -1] - exact) / exact)
    assert _rate(1.0 / np.array(meshes), errs) == pytest.approx(2.0, abs=0.1)
    assert errs[-1] < 1e-3


def test_prescribed_displacement_reaction():
    L, EI = 1.0, 2.0
    sec = sr.Section(1e6, 1e6, 1e6, 1.0, EI, EI)
    beam, model = _cantilever(64, L, sec)
    model.prescribe(beam, "end", displacement=[None, 1e-6, None])
    result = sr.solve(model)
    reaction = result.reaction(beam, "end")
    # the support pulls the tip: force ~ 3 EI delta / L^3 (shear-rigid limit)
    assert reaction[1] == pytest.approx(3 * EI * 1e-6 / L**3, rel=2e-3)
    clamp = result.reaction(beam, "start")
    assert clamp[1] == pytest.approx(-reaction[1], rel=1e-9)
    assert clamp[5] == pytest.approx(-reaction[1] * L, rel=1e-6)
    assert np.abs(reaction[[0, 2, 3, 4, 5]]).max() < 1e-12


def test_mechanism_names_free_modes():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.pin(beam, "start")
    model.force(beam, "end", [0.0, 1.0, 0.0])
    with pytest.raises(sr.MechanismError, match="rotation about axis"):
        sr.solve(model)
    model2 = sr.Model([beam])
    model2.moment(beam, "end", [0.0, 0.0, 1.0])
    with pytest.raises(sr.MechanismError, match=r"translation along \[1.0, 0.0, 0.0\]"):
        sr.solve(model2)


def test_failed_run_keeps_converged_steps_and_says_why():
    beam, model = _cantilever(8)
    model.force(beam, "end", [0.0, -10.0, 0.0])
    result = sr.solve(model, steps=4, max_iterations=3, min_step=0.1)
    assert not result.converged
    assert "failed" in result.message
    assert len(result.states) == len(result.load_factors) >= 1
    assert result.load_factors[-1] < 1.0


def test_bad_input():
    with pytest.raises(ValueError, match="steps"):
        sr.solve(sr.Model([sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 1),
                                   sr.Section(1, 1, 1, 1, 1, 1))]), steps=0)
    beam, model = _cantilever(2)
    with pytest.raises(ValueError, match="unknown dof"):
        model.fix(beam, "end", ["u^1"])
    with pytest.raises(ValueError, match="3 components"):
        model.force(beam, "end", [1.0, 2.0])
    with pytest.raises(ValueError, match="unknown boundary"):
        model.force(beam, "middle", [1.0, 2.0, 3.0])


def test_strain_bases_agree_where_they_must_and_reject_bad_input():
    # both bases are exact for constant curvature and agree to O(h^2) otherwise
    tips = []
    for basis in BASES:
        beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=64),
                       sr.Section(**BEND_SECTION), strain_basis=basis)
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.force(beam, "end", [0.0, 0.0, 600.0])
        tips.append(sr.solve(model, steps=4).positions(beam)[:, -1])
    assert np.abs(tips[0] - tips[1]).max() < 1e-4 * 100.0
    with pytest.raises(ValueError, match="strain_basis"):
        sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1),
                strain_basis="local")
