"""scikit-fem in the model: its dofs in supports, its forms as loads, the solution as its
dof vector, and no clash with ``from skfem import *``."""

import numpy as np
import pytest
import skfem

import skfem_reissner as sr
from skfem_reissner import rotations as rot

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


# -- the star import ---------------------------------------------------------------------

def test_star_import_keeps_scikit_fem_solve():
    ns = {}
    exec("from skfem import *\nfrom skfem_reissner import *", ns)  # noqa: S102 (a star import)
    assert ns["solve"] is skfem.solve
    assert ns["solve_model"] is sr.solve and ns["path_mesh"] is sr.path_mesh
    assert not set(skfem.__all__) & set(sr.__all__)
    assert sr.solve is sr.solve_model  # sr.solve stays as it is
