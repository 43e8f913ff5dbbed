"""scikit-fem in the model: its dofs in supports, its forms as loads, the solution as its
dof vector, and no clash with ``from skfem import *``."""

import itertools

import numpy as np
import pytest
import skfem
from skfem import BilinearForm, LinearForm

import skfem_reissner as sr
from skfem_reissner import testing
from skfem_reissner.interface import laws
from skfem_reissner.math import rotations as rot
from skfem_reissner.solvers.system import DiscreteSystem

SECTION = sr.Section(1e4, 1e4, 1e4, 50.0, 100.0, 100.0)


def straight(nelems=4, length=2.0):
    return sr.Beam(sr.line_mesh([0, 0, 0], [length, 0, 0], nelems), SECTION)


def supports(model):
    return [(s.node, s.components, None if s.displacement is None else s.displacement.tolist(),
             None if s.rotation is None else s.rotation.tolist()) for s in model.supports]


# -- dofs --------------------------------------------------------------------------------

def test_fix_takes_scikit_fem_dofs():
    beam = straight()
    basis = sr.beam_basis(beam.mesh)
    ours, theirs = sr.Model([beam]), sr.Model([beam])
    ours.clamp(beam, "start")
    ours.fix(beam, "end", ["theta^3"])
    ours.fix(beam, 2, ["r^1", "r^3"])
    theirs.fix(beam, basis.get_dofs("start"))
    theirs.fix(beam, basis.get_dofs("end").nodal["theta^3"])
    theirs.fix(beam, [12, 14])  # global beam-basis indices: node 2, r^1 and r^3
    assert supports(theirs) == supports(ours)


def test_prescribe_takes_scikit_fem_dofs_and_gives_the_same_solution():
    beam = straight()
    basis = sr.beam_basis(beam.mesh)
    end = basis.get_dofs("end")
    ours, theirs = sr.Model([beam]), sr.Model([beam])
    for m in (ours, theirs):
        m.clamp(beam, "start")
    ours.prescribe(beam, "end", displacement=[None, 0.1, None], rotation=[0.0, 0.0, 0.2])
    theirs.prescribe(beam, end.nodal["r^2"], 0.1)
    theirs.prescribe(beam, [27, 28, 29], values=[0.0, 0.0, 0.2])  # theta of node 4
    assert [(s.node, s.components) for s in theirs.supports[1:]] == [(4, (1,)), (4, (3, 4, 5))]
    assert theirs.supports[2].displacement is None
    assert theirs.supports[2].rotation.tolist() == [0.0, 0.0, 0.2]
    a, b = sr.solve(ours), sr.solve(theirs)
    assert a.converged and b.converged
    # the same supports in another grouping: the same Newton iterates
    assert np.abs(a.positions(beam) - b.positions(beam)).max() < 1e-13
    assert np.abs(b.positions(beam)[1, -1] - 0.1) < 1e-12


@pytest.mark.parametrize("call, error, message", [
    (lambda m, b, B: m.fix(b, [30]), IndexError, r"dof index 30 not in 0\.\.29"),
    (lambda m, b, B: m.fix(b, np.array([3, -1])), IndexError, r"dof index -1 not in 0\.\.29"),
    (lambda m, b, B: m.fix(b, [1, 1]), ValueError, "dof index 1 is given twice"),
    (lambda m, b, B: m.fix(b, [True]), TypeError, "must be integers, got True"),
    (lambda m, b, B: m.fix(b, [2.0]), TypeError, "must be integers, got 2.0"),
    (lambda m, b, B: m.fix(b, 24), TypeError, r"write \[24\]"),
    (lambda m, b, B: m.fix(b, []), ValueError, "no dofs given"),
    (lambda m, b, B: m.fix(b, "start"), ValueError, "give a node and its dofs"),
    (lambda m, b, B: m.fix(b, sr.beam_basis(sr.line_mesh([0, 0, 0], [1, 0, 0], 4))
                           .get_dofs("start")), ValueError, "another mesh"),
    (lambda m, b, B: m.fix(b, sr.line_basis(b.mesh).get_dofs("start")), ValueError,
     "numbered for ElementLineP1"),
    (lambda m, b, B: m.prescribe(b, B.get_dofs("end").nodal["theta^3"], 0.1), ValueError,
     r"node 4: a rotation is prescribed as a whole rotation vector"),
    (lambda m, b, B: m.prescribe(b, [24, 25], [0.1, 0.2, 0.3]), ValueError,
     r"values must be one number or 2"),
    (lambda m, b, B: m.prescribe(b, [24, 25]), ValueError, "no values given"),
    (lambda m, b, B: m.prescribe(b, "end", values=1.0), ValueError, "values go with"),
    (lambda m, b, B: (m.fix(b, [24]), m.prescribe(b, [24], 0.1)), ValueError,
     "both held .* and prescribed"),
])
def test_bad_scikit_fem_dofs_are_refused_naming_them(call, error, message):
    beam = straight()
    model = sr.Model([beam])
    with pytest.raises(error, match=message):
        call(model, beam, sr.beam_basis(beam.mesh))


# -- the solution as a dof vector --------------------------------------------------------

def test_result_dofs_are_positions_and_continued_rotation_vectors():
    # a cantilever rolled three quarters of a turn by an end moment: the rotation vector
    # of the end grows continuously to 1.5 pi (the shortest vector would be -0.5 pi)
    L, EI = 2.0, 100.0
    beam = straight(6, L)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, 1.5 * np.pi * EI / L])
    result = sr.solve(model, 4)
    assert result.converged
    x = result.dofs(beam)
    assert x.shape == (6 * beam.nnodes,)
    nodes = x.reshape(-1, 6).T
    assert np.array_equal(nodes[:3], result.positions(beam))
    # a uniform bend: theta^3 grows linearly along the beam, to 1.5 pi at the end
    assert np.abs(nodes[5] - 1.5 * np.pi * np.linspace(0, 1, 7)).max() < 1e-9
    q = rot.multiply(rot.from_rotation_vector(nodes[3:]), result.quaternions(beam, 0))
    assert np.abs(np.abs(np.sum(q * result.quaternions(beam), axis=0)) - 1).max() < 1e-12
    # the initial state: initial positions, zero rotations
    x0 = result.dofs(beam, 0).reshape(-1, 6).T
    assert np.array_equal(x0[:3], beam.mesh.p) and not x0[3:].any()
    # scikit-fem post-processing: the displacement interpolated at the quadrature points
    basis = sr.beam_basis(beam.mesh)
    u = basis.interpolate(result.dofs(beam) - result.dofs(beam, 0))
    d = result.displacements(beam)
    t = beam.mesh.t
    X = basis.X[0]  # reference coordinates of the quadrature points in [0, 1]
    expected = d[:, t[0], None] * (1 - X) + d[:, t[1], None] * X
    assert np.abs(u[:3] - expected).max() < 1e-13


# -- forms as loads -----------------------------------------------------------------------

def cantilever(nelems, section=SECTION, length=2.0):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [length, 0, 0], nelems), section)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    return beam, model


def test_a_linear_form_is_a_dead_load_like_distributed_force():
    # a uniform load q along y on a cantilever: the form's nodal loads are the consistent
    # ones of the linear basis; distributed_force acts at the element's interior points.
    # Both are consistent: they differ by the discretisation's second-order error
    q, EI, GA, L = 1e-3, 100.0, 1e4, 2.0
    uniform = LinearForm(lambda v, w: q * v[1])
    gaps = []
    for n in (4, 8):
        beam, ours = cantilever(n)
        ours.load(beam, uniform)
        _, builtin = cantilever(n)
        builtin.distributed_force(builtin.beams[0], [0, q, 0])
        a = sr.solve(ours).displacements(beam)[1, -1]
        b = sr.solve(builtin).displacements(builtin.beams[0])[1, -1]
        # small deflection (1e-5 L): the linear closed form with shear, q L^4/8EI + q L^2/2GA,
        # to the geometric nonlinearity (of relative size 1e-5)
        assert a == pytest.approx(q * L**4 / (8 * EI) + q * L**2 / (2 * GA), rel=1e-5)
        gaps.append(abs(a - b))
    assert 3.5 < gaps[0] / gaps[1] < 4.5  # second order: halving h quarters the gap
    assert gaps[1] < 1e-2 * abs(a)
    # scaled by the load factor (linear regime: half the load, half the deflection)
    half = sr.solve(ours, load_factors=[0.5]).displacements(beam)[1, -1]
    assert half == pytest.approx(0.5 * a, rel=1e-4)


K_FOUNDATION = 50.0


@LinearForm
def foundation_force(v, w):
    """Springs tying the centre line to its initial position: -k u."""
    return -K_FOUNDATION * (w["u"][0] * v[0] + w["u"][1] * v[1] + w["u"][2] * v[2])


@BilinearForm
def foundation_derivative(u, v, w):
    """The derivative of foundation_force: -k (the load falls as the beam moves)."""
    return -K_FOUNDATION * (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


def test_a_foundation_written_as_forms_is_model_foundation():
    # large deflection (the tip moves a quarter of the length sideways): the same linear
    # law integrated at the same two Gauss points per element moving with the element
    # ends, so the same equations: equal to round-off
    models = {}
    for kind in ("forms", "builtin"):
        beam, model = cantilever(6)
        model.force(beam, "end", [0, 30.0, 10.0])
        if kind == "forms":
            model.load(beam, foundation_force, tangent=foundation_derivative, scaled=False)
        else:
            model.foundation(beam, laws.Linear(K_FOUNDATION))
        models[kind] = (model, beam, sr.solve(model))
    (model, beam, newton), (_, beam_b, newton_b) = models["forms"], models["builtin"]
    assert newton.converged
    assert newton.positions(beam)[1, -1] > 0.4
    assert np.abs(newton.positions(beam) - newton_b.positions(beam_b)).max() < 1e-12
    assert newton.iterations == newton_b.iterations
    # the springs act in full at every load factor: the load rate of path following is
    # the end force alone, and the arc-length path ends on the same state
    rate = DiscreteSystem(model).load_rate(newton.states[-1])
    expected = np.zeros(model.ndofs)
    expected[6 * 6 + 1: 6 * 6 + 3] = [30.0, 10.0]
    assert np.array_equal(rate, expected)
    # a beam held by the form alone (and against spinning about its axis, which springs on
    # its centre line cannot hold): the mechanism check counts the form as the foundation
    floating = {}
    for kind in ("forms", "builtin"):
        free = sr.Beam(sr.line_mesh([0, 0, 0], [2, 0, 0], 6), SECTION)
        m = sr.Model([free])
        m.fix(free, "start", ["theta^1"])
        m.force(free, "end", [0, 3.0, 1.0])
        if kind == "forms":
            m.load(free, foundation_force, tangent=foundation_derivative, scaled=False)
        else:
            m.foundation(free, laws.Linear(K_FOUNDATION))
        floating[kind] = sr.solve(m).positions(free)
    assert np.abs(floating["forms"] - floating["builtin"]).max() < 1e-12
    _, loose = cantilever(2)
    loose.supports.clear()
    loose.load(loose.beams[0], foundation_force, tangent=foundation_derivative, scaled=False)
    with pytest.raises(sr.MechanismError, match=r"rotation about axis \[1.0, 0.0, 0.0\]"):
        sr.solve(loose)
    path = sr.solve_path(model, max_load_factor=1.0)
    assert path.converged and path.load_factors[-1] == pytest.approx(1.0, abs=1e-12)
    # Newton's tolerance (1e-10 of the model size) apart
    assert np.abs(path.positions(beam) - newton.positions(beam)).max() < 1e-9


PRESSURE = 20.0


def chord_derivative(field, w):
    """The derivative of a field along the initial element chord, d/ds."""
    return np.einsum("ij...,j...->i...", field.grad[:3], w["t"])


@LinearForm
def follower_pressure(v, w):
    """A pressure p per current length normal to the current centre line (x-y plane):
    f = p e3 x dx/ds per initial length."""
    d = chord_derivative(w["x"], w)
    return PRESSURE * (-d[1] * v[0] + d[0] * v[1])


@BilinearForm
def follower_pressure_derivative(u, v, w):
    d = chord_derivative(u, w)
    return PRESSURE * (-d[1] * v[0] + d[0] * v[1])


@BilinearForm
def no_derivative(u, v, w):
    return 0.0 * u[0] * v[0]


def test_newton_stays_quadratic_with_a_follower_pressure():
    beam, model = cantilever(8)
    model.load(beam, follower_pressure, tangent=follower_pressure_derivative)
    result = sr.solve(model, 4)
    assert result.converged
    tip = result.positions(beam)[:, -1]
    assert tip[1] > 0.3  # a large deflection: the pressure turned with the beam
    # the tangent is the derivative of the residual: finite differences of the condensed
    # residual (central, h = 1e-6: truncation 1e-12 relative) at a deformed state of a
    # coarser model (the check costs two solves of the element equations per dof), with
    # a foundation form as well (scaled and unscaled loads together)
    small, coarse = cantilever(2)
    coarse.load(small, follower_pressure, tangent=follower_pressure_derivative)
    coarse.load(small, foundation_force, tangent=foundation_derivative, scaled=False)
    bent = sr.solve(coarse, load_factors=[0.7])
    assert testing.check_reduced_tangent(coarse, bent.states[-1], 0.7) < 1e-7
    assert testing.check_model_tangent(coarse, bent.states[-1], 0.7) < 1e-7
    # quadratic convergence: the residual relative to its tolerance's scale (history /
    # 1e10) falls at least like its square, down to round-off
    for history in result.residual_history[1:]:
        rel = np.array(history) * 1e-10
        for before, after in itertools.pairwise(rel):
            if after > 1e-13:
                assert after <= 10.0 * before**2, history
    # without the load's derivative Newton falls back to linear convergence
    _, lagging = cantilever(8)
    lagging.load(lagging.beams[0], follower_pressure, tangent=no_derivative)
    slow = sr.solve(lagging, 4)
    assert slow.converged
    assert np.abs(slow.positions(lagging.beams[0])[:, -1] - tip).max() < 1e-9
    assert sum(slow.iterations) > sum(result.iterations) + 4


def test_a_model_with_module_level_form_loads_is_saved_and_read_back(tmp_path):
    # decorated forms do not pickle by themselves (the module name is the form, not its
    # function): they travel as references to their module's names
    beam, model = cantilever(3)
    model.load(beam, foundation_force, tangent=foundation_derivative, scaled=False)
    model.force(beam, "end", [0, 1.0, 0])
    result = sr.solve(model)
    again = sr.load_result(result.save(tmp_path / "result.npz"))
    assert again.model.form_loads[0].form is foundation_force
    assert again.model.form_loads[0].tangent is foundation_derivative
    copy = again.model
    assert np.array_equal(sr.solve(copy).positions(copy.beams[0]), result.positions(beam))


@pytest.mark.parametrize("call, error, message", [
    (lambda m, b: m.load(b, foundation_derivative), TypeError, "form must be a skfem.LinearForm"),
    (lambda m, b: m.load(b, LinearForm), TypeError, "form must be a skfem.LinearForm"),
    (lambda m, b: m.load(b, foundation_force, tangent=foundation_force), TypeError,
     "tangent must be a skfem.BilinearForm"),
    (lambda m, b: m.load(b, foundation_force, scaled=False), ValueError,
     "a dead form load .* scales with the load factor"),
    (lambda m, b: m.load(b, foundation_force, tangent=foundation_derivative, scaled=1),
     TypeError, "scaled must be True or False"),
    (lambda m, b: m.load(b, LinearForm(lambda v, w: w["y"] * v[0])), ValueError,
     r"Model.load: beam 0: the load form raised KeyError"),
    (lambda m, b: m.load(b, LinearForm(lambda v, w: np.nan * v[0])), ValueError,
     "the load form gives non-finite values"),
    (lambda m, b: m.load(b, foundation_force, tangent=BilinearForm(lambda u, v, w: w.q)),
     ValueError, "the tangent form raised AttributeError"),
    (lambda m, b: m.load(sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), SECTION),
                         foundation_force), ValueError, "is not part of this model"),
])
def test_bad_form_loads_are_refused_before_solving(call, error, message):
    beam, model = cantilever(2)
    with pytest.raises(error, match=message):
        call(model, beam)
    assert model.form_loads == []


# -- the star import ---------------------------------------------------------------------

def test_star_import_keeps_scikit_fem_solve():
    ns = {}
    exec("from skfem import *\nfrom skfem_reissner import *", ns)  # noqa: S102 (a star import)
    assert ns["solve"] is skfem.solve
    assert ns["solve_model"] is sr.solve and ns["path_mesh"] is sr.path_mesh
    assert not set(skfem.__all__) & set(sr.__all__)
    assert sr.solve is sr.solve_model  # sr.solve stays as it is
