"""Foundations and bonded layers (VERIFICATION.md: Hetenyi, Newmark)."""

import itertools
from functools import partial

import numpy as np
import pytest
from numpy_interfaces import contribute as numpy_contribute

import skfem_reissner as sr
from skfem_reissner.interface.interfaces import Region
from skfem_reissner.interface.laws import Linear
from skfem_reissner.math import rotations as rot
from skfem_reissner.testing import check_law_tangent, check_reduced_tangent

BIG = 1e9  # penalty: no uplift, shear-rigid layers


def _rate(h, err):
    return np.polyfit(np.log(h), np.log(err), 1)[0]


def _winkler(n, EI=1.0, k=1.0, P=1e-4):
    lam = (k / (4 * EI)) ** 0.25
    L = 20.0 / lam  # e^{-lambda L / 2} ~ 5e-5: the ends do not reach the load
    beam = sr.Beam(sr.line_mesh([-L / 2, 0, 0], [L / 2, 0, 0], n),
                   sr.Section(1e6, 1e6, 1e6, 1.0, EI, EI))
    model = sr.Model([beam])
    model.foundation(beam, Linear(k))
    mid = n // 2
    model.fix(beam, mid, ["theta^1"])  # a centroid foundation holds no torsion
    model.force(beam, mid, [0.0, -P, 0.0])
    result = sr.solve(model)
    w = -result.displacements(beam)[1, mid]
    M = abs(result.element_results(beam)["moment_b_global"][2, mid - 1])
    return w / (P * lam / (2 * k)) - 1.0, M / (P / (4 * lam)) - 1.0


def test_winkler_foundation_hetenyi():
    meshes = [128, 256, 512]
    errs = np.array([_winkler(n) for n in meshes])
    assert np.abs(errs[-1]).max() < 1e-3
    for j in range(2):
        assert _rate(1.0 / np.array(meshes), np.abs(errs[:, j])) == pytest.approx(2.0, abs=0.1)


def _newmark(K, q, L, EA1, EA2, EI1, EI2, r):
    EI0 = EI1 + EI2
    EAs = 1.0 / (1.0 / EA1 + 1.0 / EA2)
    EIinf = EI0 + EAs * r**2
    a = np.sqrt(K * EIinf / (EAs * EI0))
    x = a * L / 2
    if x < 0.05:  # the closed form cancels: its series
        bracket = 5 * x**4 / 24 - 61 * x**6 / 720 + 277 * x**8 / 8064
    else:
        bracket = a**2 * L**2 / 8 - 1 + 1 / np.cosh(x)
    return 5 * q * L**4 / (384 * EIinf) + (EIinf - EI0) / EIinf * q / (EI0 * a**4) * bracket


def _two_layer(n, K, q=1e-6, L=1.0, n_bottom=None, region=None, frame="global",
               hold_top=False):
    EA, EI = 1e4, 1.0
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, BIG, BIG, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [L, 0, h / 2], n), sec, name="top")
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [L, 0, -h / 2], n_bottom or n), sec,
                  name="bottom")
    model = sr.Model([top, bot])
    model.fix(bot, "start", ["r^1", "r^2", "r^3", "theta^1"])
    model.fix(bot, "end", ["r^2", "r^3"])
    # without shear connection (K = 0) the top layer would slide freely
    model.fix(top, "start", ["r^1", "r^2", "theta^1"] if hold_top else ["r^2", "theta^1"])
    model.interface(top, bot, Linear([K, BIG, BIG]), offset_a=[0, 0, -h / 2],
                    offset_b=[0, 0, h / 2], region=region, frame=frame)
    model.distributed_force(top, [0, 0, -q])
    return model, top, bot, (EA, EA, EI, EI, h)


@pytest.mark.parametrize("K", [1e2, 1e3, 1e4, 1e5, 1e6])
def test_two_layer_slip_newmark(K):
    n = 64
    model, _top, bot, props = _two_layer(n, K)
    result = sr.solve(model)
    assert result.converged and result.iterations[-1] <= 3
    w = -result.displacements(bot)[2, n // 2]
    exact = _newmark(K, 1e-6, 1.0, *props)
    # constant-strain elements: O(h^2), ~2e-4 at 64 elements for every K
    assert w == pytest.approx(exact, rel=1e-3)


def test_two_layer_slip_limits():
    n = 64
    model, _top, bot, (EA1, EA2, EI1, EI2, r) = _two_layer(n, 0.0, hold_top=True)
    result = sr.solve(model)
    assert result.converged
    w0 = -result.displacements(bot)[2, n // 2]
    assert w0 == pytest.approx(5e-6 / (384 * (EI1 + EI2)), rel=1e-3)
    model, _top, bot, _ = _two_layer(n, 1e10)
    winf = -sr.solve(model).displacements(bot)[2, n // 2]
    EIinf = EI1 + EI2 + r**2 / (1 / EA1 + 1 / EA2)
    assert winf == pytest.approx(5e-6 / (384 * EIinf), rel=1e-3)


def _cantilever_pair(n, delaminated, K=1e5, P=1e-6):
    L, EA, EI = 1.0, 1e4, 1.0
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, BIG, BIG, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [L, 0, h / 2], n), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [L, 0, -h / 2], n), sec)
    model = sr.Model([top, bot])
    model.clamp(top, "start")
    model.clamp(bot, "start")
    if delaminated < L:
        model.interface(top, bot, Linear([K, BIG, BIG]), offset_a=[0, 0, -h / 2],
                        offset_b=[0, 0, h / 2], region=(0.0, L - delaminated))
    model.force(top, "end", [0.0, 0.0, -P])
    result = sr.solve(model)
    return -result.displacements(top)[2, -1], EI, L, P


def test_delamination_between_bonded_and_free_and_monotonic():
    n = 40
    lengths = [0.0, 0.1, 0.3, 0.5, 0.8, 1.0]
    w = [_cantilever_pair(n, a)[0] for a in lengths]
    _, EI, L, P = _cantilever_pair(n, 1.0)
    # fully delaminated: the top layer carries the load alone
    assert w[-1] == pytest.approx(P * L**3 / (3 * EI), rel=1e-3)
    assert all(np.diff(w) > 0)
    assert w[0] < w[-1]


def test_inner_delamination_and_coordinate_box_region():
    # the same unbonded middle segment given as two intervals and as a box
    L, h = 1.0, np.sqrt(12 * 1.0 / 1e4)
    results = []
    for region in (Region(intervals=((0.0, 0.4), (0.6, 1.0))),
                   Region(box=((-1, -1, -1), (0.4, 1, 1))),):
        model, _top, bot, _ = _two_layer(40, 1e4, region=region)
        results.append(sr.solve(model).displacements(bot)[2])
    w_inner = results[0]
    model, _top, bot, _ = _two_layer(40, 1e4)
    w_bonded = sr.solve(model).displacements(bot)[2]
    assert np.all(np.abs(w_inner) >= np.abs(w_bonded) - 1e-15)
    assert np.abs(w_inner).max() > np.abs(w_bonded).max() * (1 + 1e-4)
    # the box bonds only x <= 0.4: more delaminated than the inner segment
    assert np.abs(results[1]).max() > np.abs(w_inner).max()
    del L, h


def test_non_matching_meshes_converge_to_matching():
    K = 1e4
    model, top, bot, _props = _two_layer(64, K)
    ref = -sr.solve(model).displacements(bot)[2, 32]
    errs = []
    meshes = [16, 32, 64]
    for n in meshes:
        model, top, bot, _ = _two_layer(n, K, n_bottom=(3 * n) // 2)
        w = -sr.solve(model).displacements(top)[2, n // 2]
        errs.append(abs(w - ref) / ref)
    assert errs[-1] < 1e-3
    assert errs[0] > errs[1] > errs[2]


def test_three_layer_stack_full_composite_action():
    # three equal layers bonded rigidly act as one section: EI = sum EI_i + sum EA_i z_i^2
    n, L, EA, EI, P = 64, 1.0, 1e4, 1.0, 1e-6
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, BIG, BIG, 1.0, EI, EI)
    layers = [sr.Beam(sr.line_mesh([0, 0, z], [L, 0, z], n), sec) for z in (h, 0.0, -h)]
    model = sr.Model(layers)
    for b in layers:
        model.clamp(b, "start")
    for upper, lower in itertools.pairwise(layers):
        model.interface(upper, lower, Linear(1e11), offset_a=[0, 0, -h / 2],
                        offset_b=[0, 0, h / 2])
    model.force(layers[1], "end", [0.0, 0.0, -P])
    w = -sr.solve(model).displacements(layers[1])[2, -1]
    EI_composite = 3 * EI + 2 * EA * h**2
    assert w == pytest.approx(P * L**3 / (3 * EI_composite), rel=2e-3)


def _random_state(model, rng, scale=0.02):
    from skfem_reissner.solvers.system import DiscreteSystem

    s = DiscreteSystem(model).initial
    q = rot.multiply(rot.from_rotation_vector(0.3 * rng.normal(size=(3, s.quaternions.shape[1]))),
                     s.quaternions)
    return type(s)(s.positions + scale * rng.normal(size=s.positions.shape), q,
                   s.strains, s.curvatures, s.forces, s.moments)


@pytest.mark.parametrize("frame", ["global", "interface"])
def test_interface_tangent_on_random_states(frame):
    rng = np.random.default_rng(7)
    b1 = sr.Beam(sr.arc_mesh(radius=2.0, angle=1.0, nelems=3), sr.Section(50, 40, 30, 5, 4, 3))
    b2 = sr.Beam(sr.arc_mesh(radius=2.2, angle=1.0, nelems=2, start=(0, -0.2, 0)),
                 sr.Section(60, 30, 20, 4, 5, 3))
    model = sr.Model([b1, b2])
    model.clamp(b1, "start")
    model.clamp(b2, "end")
    model.interface(b1, b2, Linear([3.0, 5.0, 7.0]), offset_a=[0, -0.1, 0.05],
                    offset_b=[0, 0.1, 0.0], frame=frame, cutoff=1.0)
    assert check_reduced_tangent(model, _random_state(model, rng)) < 1e-6


def test_foundation_tangent_on_random_state():
    rng = np.random.default_rng(8)
    beam = sr.Beam(sr.helix_mesh(radius=1.0, pitch=0.5, turns=0.5, nelems=4),
                   sr.Section(50, 40, 30, 5, 4, 3))
    model = sr.Model([beam])
    model.foundation(beam, Linear([3.0, 5.0, 7.0]), offset=[0.0, 0.1, -0.2], order=3)
    assert check_reduced_tangent(model, _random_state(model, rng)) < 1e-6


def _bonded_rollup(q_rigid=None):
    n, L, EA, EI = 16, 1.0, 1e4, 1.0
    h = np.sqrt(12 * EI / EA)
    q = rot.from_rotation_vector(np.zeros(3) if q_rigid is None else q_rigid)
    sec = sr.Section(EA, 1e6, 1e6, 1.0, EI, EI)
    beams = []
    for z in (h / 2, -h / 2):
        mesh = sr.line_mesh([0, 0, z], [L, 0, z], n)
        frames = sr.node_frames(mesh)
        mesh = type(mesh)(rot.rotate(q[:, None], mesh.p), mesh.t)
        beams.append(sr.Beam(mesh, sec, frames=rot.multiply(q[:, None], frames)))
    top, bot = beams
    model = sr.Model(beams)
    model.clamp(top, "start")
    model.clamp(bot, "start")
    model.interface(top, bot, Linear(1e10), offset_a=[0, 0, -h / 2], offset_b=[0, 0, h / 2],
                    frame="interface")
    EI_c = 2 * EI + 0.5 * EA * h**2
    moment = rot.rotate(q, np.array([0.0, -np.pi * EI_c / L / 2, 0.0]))
    model.moment(top, "end", moment)
    model.moment(bot, "end", moment)
    return model, top, bot, q


def test_bonded_rollup_stays_bonded_and_is_objective():
    model, top, _bot, _ = _bonded_rollup()
    r0 = sr.solve(model, steps=2)
    assert r0.converged
    tip = r0.displacements(top)[:, -1]
    assert np.linalg.norm(tip) > 0.5  # rolled up to a half circle
    gap = r0.interface(0)["gap"]
    assert np.abs(gap).max() < 1e-4 * np.linalg.norm(tip)
    model1, top1, _bot1, q = _bonded_rollup(np.array([0.5, 1.0, -0.7]))
    r1 = sr.solve(model1, steps=2)
    assert np.abs(r1.positions(top1) - rot.rotate(q[:, None], r0.positions(top))).max() < 1e-9
    assert np.abs(r1.interface(0)["gap"] - gap).max() < 1e-9 * np.linalg.norm(tip)


def test_linear_law_and_errors():
    assert check_law_tangent(Linear([1.0, 2.0, 3.0]), np.random.default_rng(0).normal(size=(4, 3))) < 1e-8
    with pytest.raises(ValueError, match="non-negative"):
        Linear([-1.0, 1.0, 1.0])
    model, top, bot, _ = _two_layer(4, 1.0)
    with pytest.raises(ValueError, match="frame"):
        model.interface(top, bot, Linear(1.0), frame="local")
    far = sr.Beam(sr.line_mesh([0, 5, 0], [1, 5, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    m = sr.Model([top, far])
    m.clamp(top, "start")
    m.clamp(far, "start")
    m.interface(top, far, Linear(1.0), cutoff=0.5)
    with pytest.raises(ValueError, match="within the cutoff"):
        sr.solve(m)
    m2 = sr.Model([top])
    m2.clamp(top, "start")
    with pytest.raises(ValueError, match="no-such-tag"):  # refused when declared
        m2.foundation(top, Linear(1.0), region="no-such-tag")


def _random_full_state(model, rng):
    s = _random_state(model, rng)
    return type(s)(s.positions, s.quaternions, 0.01 * rng.normal(size=s.strains.shape),
                   0.3 * rng.normal(size=s.curvatures.shape), rng.normal(size=s.forces.shape),
                   rng.normal(size=s.moments.shape))


def _compiled_vs_numpy_models():
    sec_a, sec_b = sr.Section(50, 40, 30, 5, 4, 3), sr.Section(60, 30, 20, 4, 5, 3)
    out = []
    for frame in ("global", "interface"):  # non-matching meshes, offsets on the faces
        b1 = sr.Beam(sr.arc_mesh(radius=2.0, angle=1.0, nelems=5), sec_a)
        b2 = sr.Beam(sr.arc_mesh(radius=2.2, angle=1.0, nelems=3, start=(0, -0.2, 0)), sec_b)
        model = sr.Model([b1, b2])
        model.interface(b1, b2, Linear([3.0, 5.0, 7.0]), offset_a=[0, -0.1, 0.05],
                        offset_b=[0, 0.1, 0.0], frame=frame, cutoff=1.0, order=3)
        out.append(model)
    beam = sr.Beam(sr.helix_mesh(radius=1.0, pitch=0.5, turns=0.5, nelems=4), sec_a)
    model = sr.Model([beam])
    model.foundation(beam, sr.laws.TanhAdhesive([4.0, 3.0, 5.0], d0=0.05, w=0.02),
                     offset=[0.0, 0.1, -0.2])
    out.append(model)
    return out


@pytest.mark.parametrize("case", range(3))
def test_compiled_interface_passes_match_numpy(case):
    """The numba passes (kinematics, per element, per pair) compute what the
    numpy versions compute, to round-off, on a random deformed state with
    random element unknowns (curvatures up to ~1 rad per element)."""
    from numpy_beam import interior_point_kinematics

    from skfem_reissner.interface.kernels import point_kinematics
    from skfem_reissner.solvers.system import DiscreteSystem

    model = _compiled_vs_numpy_models()[case]
    rng = np.random.default_rng(11 + case)
    comp = DiscreteSystem(model)
    state = _random_full_state(model, rng)
    _, K, _, X = comp.element_system(state, 1.0)
    itf = comp.interfaces[0]
    ea = comp.ea[itf._elems]
    ref = interior_point_kinematics(comp.geometry, itf._elems, itf._xi, itf._offsets,
                                    state.positions[:, ea].T, state.quaternions[:, ea].T,
                                    state.strains[:, itf._elems].T,
                                    state.curvatures[:, itf._elems].T)
    got = point_kinematics(comp.geometry, comp.ea, state, itf._elems, itf._xi, itf._offsets)
    assert set(got) - set(ref) == {"coefficients"}  # kept for the per-element pass
    for key in set(got) & set(ref):
        value = got[key]
        r = ref[key][:, :, :18] if key == "Jp" else ref[key]
        assert np.allclose(value, r, rtol=0, atol=1e-14 * max(1.0, np.abs(r).max())), key
    outs = {}
    for compiled in (True, False):
        Kc = K.copy()
        contribute = itf.contribute if compiled else partial(numpy_contribute, itf)
        o = contribute(comp, state, X, None, Kc)
        for el, kg in o["geo"]:
            Kc[el] += kg
        outs[compiled] = {"K": Kc, "mu": o["mu"][0][1].copy(), "cel": o["const_elem"][0][1].copy(),
                          "pair": np.asarray(o["pair"]), "res": o["res"].copy(),
                          "const": o["pair_const"].copy()}
    assert np.abs(outs[True]["K"] - K).max() > 1e-6  # the interface changed K
    for key, value in outs[True].items():
        r = outs[False][key]
        assert np.allclose(value, r, rtol=0, atol=1e-13 * np.abs(r).max()), key


@pytest.mark.parametrize("gap", [1e-3, 1e-8])
def test_compiled_end_force_shift_near_a_rank_loss(gap):
    """The end-force shift of an element whose closure map is nearly singular
    (|phi| = 2 pi (1 - gap), smallest singular value of T about gap): the
    compiled pass solves with the closed-form block inverses while T keeps
    rank above 1e-6, with an LU below, and matches the numpy LU in both
    regimes. The bond points move with the element's end points, and the one
    at x = L carries T(L Omega) in its force vector P_s^T f as B_s does (the
    product B_s^-T P_s^T f cancels): between the closed-form inverses and the
    LU the round-off is amplified by the condition of T squared, 1 / gap^2
    (measured 1.4e-12 relative at gap 1e-3, 1.0e-8 at 1e-5); between two LUs
    (gap 1e-8) by about 1 / gap (measured 2.2e-10)."""
    from skfem_reissner.solvers.system import DiscreteSystem

    sec = sr.Section(50, 40, 30, 5, 4, 3)
    b1 = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 3), sec)
    b2 = sr.Beam(sr.line_mesh([0, 0, 0.1], [1, 0, 0.1], 3), sec)
    model = sr.Model([b1, b2])
    model.interface(b1, b2, Linear([3.0, 5.0, 7.0]), offset_a=[0, 0, 0.05],
                    offset_b=[0, 0, -0.05])
    comp = DiscreteSystem(model)
    state = _random_full_state(model, np.random.default_rng(5))
    L = comp.geometry.length[0]
    state.curvatures[:, 0] = [0.0, 0.0, 2 * np.pi * (1 - gap) / L]
    _, K, _, X = comp.element_system(state, 1.0)
    itf = comp.interfaces[0]
    mus = {}
    for compiled in (True, False):
        contribute = itf.contribute if compiled else partial(numpy_contribute, itf)
        o = contribute(comp, state, X, None, K.copy())
        mus[compiled] = o["mu"][0][1]
    assert np.all(np.isfinite(mus[True]))
    scale = np.abs(mus[False]).max()
    bound = 1e-16 / gap**2 if gap > 1e-6 else 1e-16 / gap
    assert np.abs(mus[True] - mus[False]).max() <= bound * scale
