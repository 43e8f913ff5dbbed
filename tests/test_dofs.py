import numpy as np
import pytest
from skfem import BilinearForm, CellBasis, LinearForm

from skfem_reissner.mesh.dofs import BEAM_DOFNAMES, ElementLineBeamP1, beam_basis, dof_index
from skfem_reissner.mesh.mapping import MappingLine3D
from skfem_reissner.mesh.meshes import arc_mesh, helix_mesh, line_mesh, mesh_length


def test_dofnames_and_counts():
    assert BEAM_DOFNAMES == ("r^1", "r^2", "r^3", "theta^1", "theta^2", "theta^3")
    e = ElementLineBeamP1()
    assert e.dofnames == list(BEAM_DOFNAMES)
    assert e.nodal_dofs == 6
    assert e.dim == 1


def test_numbering_is_six_per_node():
    m = helix_mesh(1.0, 0.5, 1, 7)
    basis = CellBasis(m, ElementLineBeamP1(), mapping=MappingLine3D(m))
    nnodes = m.p.shape[1]
    assert basis.N == 6 * nnodes
    for k in range(6):
        np.testing.assert_array_equal(basis.nodal_dofs[k], 6 * np.arange(nnodes) + k)
    assert basis.element_dofs.shape == (12, m.nelements)
    for e in range(m.nelements):
        a, b = m.t[:, e]
        expected = np.concatenate((6 * a + np.arange(6), 6 * b + np.arange(6)))
        np.testing.assert_array_equal(basis.element_dofs[:, e], expected)


def test_get_dofs_start_end():
    m = arc_mesh(1.0, 2.0, 5)
    basis = beam_basis(m)
    start = basis.get_dofs("start")
    end = basis.get_dofs("end")
    assert set(start.nodal) == set(BEAM_DOFNAMES)
    for k, name in enumerate(BEAM_DOFNAMES):
        assert start.nodal[name].tolist() == [k]
        assert end.nodal[name].tolist() == [6 * 5 + k]
        assert dof_index(5, name) == 6 * 5 + k
    assert start.nodal["theta^3"].tolist() == [5]
    np.testing.assert_array_equal(start.all(["r^1", "r^2", "r^3"]), [0, 1, 2])
    np.testing.assert_array_equal(dof_index(np.array([0, 2]), "r^2"), [1, 13])
    with pytest.raises(ValueError, match="unknown dof name"):
        dof_index(0, "u")


def test_get_dofs_on_closed_ring_keeps_ends_apart():
    m = arc_mesh(1.0, 2 * np.pi, 8)
    basis = beam_basis(m)
    assert basis.get_dofs("start").nodal["r^1"].tolist() == [0]
    assert basis.get_dofs("end").nodal["r^1"].tolist() == [48]


def test_field_interpolation_and_forms():
    m = line_mesh((0, 0, 0), (0, 3, 4), 4)
    basis = beam_basis(m)
    L = mesh_length(m)

    @LinearForm
    def load(v, w):
        return 2.0 * v[2] + 0.0 * v[0]

    f = load.assemble(basis)
    assert f[basis.nodal_dofs[2]].sum() == pytest.approx(2.0 * L)
    assert np.abs(f[basis.nodal_dofs[[0, 1, 3, 4, 5]]]).max() == 0.0

    @BilinearForm
    def mass(u, v, w):
        return sum(u[i] * v[i] for i in range(6))

    M = mass.assemble(basis)
    assert M.sum() == pytest.approx(6 * L)

    # a linear field is interpolated exactly and its gradient is tangential
    s = np.linspace(0.0, L, 5)
    x = np.zeros(basis.N)
    x[basis.nodal_dofs[4]] = 3.0 * s
    field = basis.interpolate(x)
    assert field.shape == (6, m.nelements, basis.X.shape[1])
    tangent = np.array([0.0, 0.6, 0.8])
    np.testing.assert_allclose(field.grad[4], 3.0 * tangent[:, None, None] * np.ones(field.shape[1:]))
    np.testing.assert_allclose(field.grad[[0, 1, 2, 3, 5]], 0.0)


def test_index_error():
    m = line_mesh((0, 0, 0), (1, 0, 0), 1)
    with pytest.raises(ValueError):
        ElementLineBeamP1().gbasis(MappingLine3D(m), np.array([[0.5]]), 12)
