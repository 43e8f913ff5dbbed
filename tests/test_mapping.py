import numpy as np
import pytest
from skfem import (
    BilinearForm,
    ElementLineP1,
    ElementLineP2,
    FacetBasis,
    Functional,
    LinearForm,
)
from skfem.helpers import dot

from skfem_reissner.mesh.mapping import MappingLine3D, line_basis
from skfem_reissner.mesh.meshes import (
    arc_mesh,
    element_lengths,
    helix_mesh,
    line_mesh,
    mesh_length,
    polyline_mesh,
)

MESHES = {
    "line": line_mesh((0, 0, 0), (1, 2, 2), 5),
    "arc": arc_mesh(2.0, 3.0, 17, tangent=(0, 1, 1), normal=(1, 0, 0)),
    "helix": helix_mesh(0.8, 0.4, 2.5, 60, axis=(1, 1, 0)),
    "polyline": polyline_mesh([[0, 0, 0], [0, 3, 4], [12, 3, 9], [12, 3, 12], [0, 0, 0]]),
}


@Functional
def one(w):
    return 1.0 + 0.0 * w.x[0]


@pytest.mark.parametrize("name", list(MESHES))
def test_length_functional(name):
    m = MESHES[name]
    basis = line_basis(m)
    assert one.assemble(basis) == pytest.approx(element_lengths(m).sum(), rel=1e-13)
    assert basis.dx.sum() == pytest.approx(mesh_length(m), rel=1e-13)


def test_arc_length_converges_to_radius_times_angle():
    m = arc_mesh(2.0, 3.0, 2000)
    assert one.assemble(line_basis(m)) == pytest.approx(6.0, rel=1e-6)


@pytest.mark.parametrize("name", list(MESHES))
def test_uniform_load_and_mass(name):
    m = MESHES[name]
    basis = line_basis(m)
    q = 3.5

    @LinearForm
    def load(v, w):
        return q * v

    @BilinearForm
    def mass(u, v, w):
        return u * v

    L = mesh_length(m)
    assert load.assemble(basis).sum() == pytest.approx(q * L, rel=1e-13)
    assert mass.assemble(basis).sum() == pytest.approx(L, rel=1e-13)
    # lumped load of a P1 element: q h / 2 to each end
    f = load.assemble(basis)
    h = element_lengths(m)
    assert f[0] == pytest.approx(q * h[0] / 2, rel=1e-13)


@pytest.mark.parametrize("name", list(MESHES))
def test_global_coordinates_are_3d(name):
    m = MESHES[name]
    basis = line_basis(m, intorder=3)
    x = np.asarray(basis.global_coordinates())
    assert x.shape[0] == 3
    X = basis.X[0]
    a, b = m.p[:, m.t[0]], m.p[:, m.t[1]]
    expected = a[:, :, None] + (b - a)[:, :, None] * X[None, None, :]
    np.testing.assert_allclose(x, expected, atol=1e-14)

    @Functional
    def centroid_z(w):
        return w.x[2]

    # exact for the chords: sum of h * mid_z
    mid = 0.5 * (a + b)
    assert centroid_z.assemble(basis) == pytest.approx(
        np.sum(element_lengths(m) * mid[2]), rel=1e-12, abs=1e-12
    )


@pytest.mark.parametrize("name", list(MESHES))
def test_tangential_derivative(name):
    m = MESHES[name]
    basis = line_basis(m)
    s = np.concatenate(([0.0], np.cumsum(element_lengths(m))))
    u = 2.0 * s + 1.0  # linear in arc length
    tangents = MappingLine3D(m).tangents

    @Functional
    def du_ds(w):
        return dot(w["u"].grad, w["t"])

    t_field = tangents[:, :, None] * np.ones(basis.X.shape[1])
    L = mesh_length(m)
    assert du_ds.assemble(basis, u=basis.interpolate(u), t=t_field) == pytest.approx(2.0 * L)

    @BilinearForm
    def stiffness(u, v, w):
        return dot(u.grad, v.grad)

    K = stiffness.assemble(basis)
    np.testing.assert_allclose(K @ np.ones_like(u), 0.0, atol=1e-12)
    assert u @ K @ u == pytest.approx(4.0 * L, rel=1e-12)
    # the gradient is tangential
    g = basis.interpolate(u).grad
    np.testing.assert_allclose(g, 2.0 * t_field, atol=1e-12)


def test_quadratic_element_and_intorder():
    m = MESHES["helix"]
    basis = line_basis(m, ElementLineP2(), intorder=4)
    assert one.assemble(basis) == pytest.approx(mesh_length(m), rel=1e-13)

    @Functional
    def x0_squared(w):
        return w.x[0] ** 2

    # exact for polynomials of degree 2 along each chord
    a, b = m.p[:, m.t[0]], m.p[:, m.t[1]]
    h = element_lengths(m)
    exact = np.sum(h * (a[0] ** 2 + a[0] * b[0] + b[0] ** 2) / 3)
    assert x0_squared.assemble(basis) == pytest.approx(exact, rel=1e-12)


def test_doflocs_are_3d_and_get_dofs_by_location():
    m = MESHES["polyline"]
    basis = line_basis(m)
    np.testing.assert_allclose(basis.doflocs, m.p)
    dofs = basis.get_dofs(lambda x: np.isclose(x[2], 9.0)).flatten()
    assert dofs.tolist() == [2]


def test_facet_basis_normals_and_points():
    m = MESHES["arc"]
    mapping = MappingLine3D(m)
    for name, node, sign, elem in (("start", 0, -1.0, 0), ("end", m.nelements, 1.0, -1)):
        fb = FacetBasis(m, ElementLineP1(), mapping=mapping, facets=name)
        np.testing.assert_allclose(np.asarray(fb.global_coordinates())[:, 0, 0], m.p[:, node])
        np.testing.assert_allclose(np.asarray(fb.normals)[:, 0, 0], sign * mapping.tangents[:, elem])

        @LinearForm
        def point_load(v, w):
            return 1.0 * v

        f = point_load.assemble(fb)
        assert f[node] == pytest.approx(1.0)
        assert f.sum() == pytest.approx(1.0)


def test_elements_subset():
    m = MESHES["line"]
    basis = line_basis(m, elements=np.array([1, 3]))
    assert one.assemble(basis) == pytest.approx(2 * 3.0 / 5)


def test_invF_roundtrip():
    m = MESHES["helix"]
    mapping = MappingLine3D(m)
    X = np.array([[0.1, 0.5, 0.9]])
    x = mapping.F(X)
    np.testing.assert_allclose(mapping.invF(x)[0], np.broadcast_to(X[0], x.shape[1:]))
    tind = np.array([3, 7])
    np.testing.assert_allclose(mapping.F(X, tind), x[:, tind])
    assert mapping.detDF(X, tind).shape == (2, 3)
    assert mapping.DF(X).shape == (3, 1, m.nelements, 3)
    np.testing.assert_allclose(
        np.einsum("ijkl,jmkl->imkl", mapping.invDF(X), mapping.DF(X))[0, 0], 1.0
    )


def test_mapping_rejects_1d_mesh():
    from skfem import MeshLine1

    with pytest.raises(ValueError, match=r"shape \(3, nnodes\)"):
        MappingLine3D(MeshLine1(np.array([[0.0, 1.0, 2.0]]), np.array([[0, 1], [1, 2]])))


def test_mapping_accepts_several_curves_in_one_mesh():
    from skfem import MeshLine1

    a = arc_mesh(1.0, 1.0, 4)
    b = line_mesh((0, 0, 1), (0, 2, 1), 3)
    p = np.hstack((a.p, b.p))
    t = np.hstack((a.t, b.t + a.p.shape[1]))
    m = MeshLine1(p, t)
    assert one.assemble(line_basis(m)) == pytest.approx(mesh_length(a) + 2.0, rel=1e-13)
    bad = MeshLine1(np.hstack((p, p[:, -1:])), np.hstack((t, [[p.shape[1] - 1], [p.shape[1]]])))
    with pytest.raises(ValueError, match="element 7 .* zero length"):
        MappingLine3D(bad)
