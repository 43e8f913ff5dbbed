import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from skfem import MeshLine1

from skfem_reissner.mesh.meshes import (
    arc_mesh,
    chain_nodes,
    element_lengths,
    helix_mesh,
    line_mesh,
    mesh_length,
    polyline_mesh,
    validate_line_mesh,
    with_end_boundaries,
)


def check_chain(m, nelems):
    assert type(m) is MeshLine1
    assert m.p.shape == (3, nelems + 1)
    assert m.t.shape == (2, nelems)
    np.testing.assert_array_equal(m.t[0], np.arange(nelems))
    np.testing.assert_array_equal(m.t[1], np.arange(1, nelems + 1))
    assert m.facets[0, m.boundaries["start"]].tolist() == [0]
    assert m.facets[0, m.boundaries["end"]].tolist() == [nelems]
    validate_line_mesh(m)


def test_line_mesh():
    m = line_mesh((1, 2, 3), (4, 6, 3), 5)
    check_chain(m, 5)
    np.testing.assert_allclose(element_lengths(m), 1.0, rtol=1e-14)
    assert mesh_length(m) == pytest.approx(5.0, rel=1e-15)
    np.testing.assert_array_equal(m.p[:, -1], [4, 6, 3])


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"start": (1.0, -2.0, 0.5), "tangent": (0.0, 0.0, 1.0), "normal": (1.0, 1.0, 0.0)},
        {"start": (0.0, 0.0, 0.0), "tangent": (1.0, 1.0, 1.0), "normal": (1.0, -1.0, 0.0)},
    ],
)
def test_arc_nodes_on_circle(kwargs):
    radius, angle, n = 2.5, 2.0, 7
    m = arc_mesh(radius, angle, n, **kwargs)
    check_chain(m, n)
    start = np.asarray(kwargs.get("start", (0.0, 0.0, 0.0)))
    normal = np.asarray(kwargs.get("normal", (0.0, 0.0, 1.0)), dtype=float)
    normal /= np.linalg.norm(normal)
    tangent = np.asarray(kwargs.get("tangent", (1.0, 0.0, 0.0)), dtype=float)
    tangent /= np.linalg.norm(tangent)
    centre = start + radius * np.cross(normal, tangent)
    d = m.p - centre[:, None]
    np.testing.assert_allclose(np.linalg.norm(d, axis=0), radius, rtol=0, atol=1e-12)
    np.testing.assert_allclose(normal @ d, 0.0, atol=1e-12)
    np.testing.assert_allclose(m.p[:, 0], start, atol=1e-15)
    # equal chords of 2 r sin(angle / 2n)
    np.testing.assert_allclose(element_lengths(m), 2 * radius * np.sin(angle / (2 * n)), rtol=1e-12)
    # the first chord leans from the tangent towards normal x tangent
    chord = m.p[:, 1] - m.p[:, 0]
    assert chord @ tangent > 0
    assert chord @ np.cross(normal, tangent) > 0


def test_arc_default_plane_and_direction():
    m = arc_mesh(1.0, np.pi / 2, 4)
    np.testing.assert_allclose(m.p[2], 0.0)
    np.testing.assert_allclose(m.p[:, -1], [1.0, 1.0, 0.0], atol=1e-15)


def test_arc_full_ring_keeps_distinct_ends():
    m = arc_mesh(1.0, 2 * np.pi, 12)
    check_chain(m, 12)
    np.testing.assert_allclose(m.p[:, -1], m.p[:, 0], atol=1e-14)
    assert m.boundaries["start"].tolist() != m.boundaries["end"].tolist()
    # more than one turn is allowed too
    assert arc_mesh(1.0, 5 * np.pi, 40).nelements == 40


@pytest.mark.parametrize(
    ("axis", "center", "radial"),
    [
        ((0, 0, 1), (0, 0, 0), (1, 0, 0)),
        ((1, 2, 2), (1.0, -1.0, 3.0), (0, 1, 0)),
    ],
)
def test_helix_nodes_on_curve(axis, center, radial):
    radius, pitch, turns, n = 0.7, 0.3, 2.5, 45
    m = helix_mesh(radius, pitch, turns, n, axis=axis, center=center, radial=radial)
    check_chain(m, n)
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    c = np.asarray(center, float)
    d = m.p - c[:, None]
    height = a @ d
    off_axis = d - np.outer(a, height)
    np.testing.assert_allclose(np.linalg.norm(off_axis, axis=0), radius, atol=1e-12)
    phi = 2 * np.pi * turns * np.arange(n + 1) / n
    np.testing.assert_allclose(height, pitch * phi / (2 * np.pi), atol=1e-12)
    e1 = off_axis[:, 0] / radius
    e2 = np.cross(a, e1)
    np.testing.assert_allclose(e1 @ off_axis, radius * np.cos(phi), atol=1e-12)
    np.testing.assert_allclose(e2 @ off_axis, radius * np.sin(phi), atol=1e-12)
    # the chord sum tends to the helix length
    exact = turns * np.hypot(2 * np.pi * radius, pitch)
    assert mesh_length(m) < exact
    assert mesh_length(helix_mesh(radius, pitch, turns, 4000)) == pytest.approx(exact, rel=1e-6)


def test_helix_zero_pitch_is_a_ring():
    m = helix_mesh(1.0, 0.0, 1, 8)
    np.testing.assert_allclose(m.p[:, -1], m.p[:, 0], atol=1e-14)
    check_chain(m, 8)


def test_polyline_length_is_sum_of_segments():
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [1, 2, 3], [0, 0, 0]], float)
    m = polyline_mesh(pts)
    check_chain(m, 4)
    np.testing.assert_array_equal(m.p, pts.T)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    np.testing.assert_allclose(element_lengths(m), seg)
    assert mesh_length(m) == pytest.approx(seg.sum(), rel=1e-15)
    # closed polyline: first and last node coincide but stay separate boundaries
    assert m.boundaries["start"].tolist() == [0]
    assert m.boundaries["end"].tolist() == [4]


@settings(max_examples=30, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.floats(-10, 10, allow_nan=False) for _ in range(3)]),
        min_size=2,
        max_size=12,
    )
)
def test_polyline_property(points):
    pts = np.array(points)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(seg <= 1e-12 * seg.mean()):
        with pytest.raises(ValueError, match="element"):
            polyline_mesh(pts)
        return
    d = np.diff(pts, axis=0)
    turn = np.linalg.norm(np.cross(d[:-1], d[1:]), axis=1)
    if np.any((np.sum(d[:-1] * d[1:], axis=1) < 0) & (turn <= 1e-8 * seg[:-1] * seg[1:])):
        with pytest.raises(ValueError, match="folds back on itself at node"):
            polyline_mesh(pts)
        return
    m = polyline_mesh(pts)
    assert mesh_length(m) == pytest.approx(seg.sum(), rel=1e-12)


def test_polyline_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"shape \(npoints, 3\).*transposed"):
        polyline_mesh(np.zeros((3, 5)))
    with pytest.raises(ValueError, match=r"shape \(npoints, 3\)"):
        polyline_mesh(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"shape \(npoints, 3\)"):
        polyline_mesh([0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="at least 2"):
        polyline_mesh([[0.0, 1.0, 2.0]])


def test_polyline_duplicate_consecutive_points_names_element():
    pts = [[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 0, 0], [3, 0, 0]]
    with pytest.raises(ValueError, match=r"element 2 \(nodes 2 -> 3\) has zero length"):
        polyline_mesh(pts)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_polyline_nonfinite_names_node(bad):
    pts = [[0, 0, 0], [1, 0, 0], [2, bad, 0], [3, 0, 0]]
    with pytest.raises(ValueError, match="node 2 has a non-finite coordinate"):
        polyline_mesh(pts)


def test_validate_zero_length_relative_to_mean():
    p = np.array([[0.0, 1.0, 1.0 + 1e-13, 2.0], [0, 0, 0, 0], [0, 0, 0, 0]])
    m = MeshLine1(p, np.array([[0, 1, 2], [1, 2, 3]]))
    with pytest.raises(ValueError, match=r"element 1 .* zero length"):
        validate_line_mesh(m)
    # a short but not degenerate element is fine
    p[0, 2] = 1.0 + 1e-9
    validate_line_mesh(MeshLine1(p, np.array([[0, 1, 2], [1, 2, 3]])))


def test_validate_element_joining_node_to_itself():
    p = np.array([[0.0, 1.0, 2.0], [0, 0, 0], [0, 0, 0]])
    m = MeshLine1(p, np.array([[0, 1, 1], [1, 1, 2]]))
    with pytest.raises(ValueError, match="element 1 joins node 1 to itself"):
        validate_line_mesh(m)


def test_validate_rejects_non_chain_and_2d_points():
    p = np.array([[0.0, 1.0, 2.0, 3.0], [0, 0, 0, 0], [0, 0, 0, 0]])
    m = MeshLine1(p, np.array([[0, 2, 1], [1, 3, 2]]))
    with pytest.raises(ValueError, match="do not form a chain: element 0 ends at node 1"):
        validate_line_mesh(m)
    m1d = MeshLine1(np.array([[0.0, 1.0, 2.0]]), np.array([[0, 1], [1, 2]]))
    with pytest.raises(ValueError, match=r"shape \(3, nnodes\)"):
        validate_line_mesh(m1d)
    unused = MeshLine1(p, np.array([[0, 1], [1, 2]]))
    with pytest.raises(ValueError, match="node 3 is not used"):
        validate_line_mesh(unused)
    closed = MeshLine1(p[:, :3], np.array([[0, 1, 2], [1, 2, 0]]))
    with pytest.raises(ValueError, match="node 0 more than once"):
        validate_line_mesh(closed)
    with pytest.raises(TypeError):
        validate_line_mesh("not a mesh")


def test_validate_nonfinite_node():
    p = np.array([[0.0, 1.0, 2.0], [0, 0, np.inf], [0, 0, 0]])
    with pytest.raises(ValueError, match="node 2"):
        validate_line_mesh(MeshLine1(p, np.array([[0, 1], [1, 2]])))


def test_argument_validation():
    with pytest.raises(ValueError, match="angle"):
        arc_mesh(1.0, 0.0, 4)
    with pytest.raises(ValueError, match="angle"):
        arc_mesh(1.0, -1.0, 4)
    with pytest.raises(ValueError, match="radius"):
        arc_mesh(-1.0, 1.0, 4)
    with pytest.raises(ValueError, match="tangent must not be parallel to normal"):
        arc_mesh(1.0, 1.0, 4, tangent=(0, 0, 2))
    with pytest.raises(ValueError, match="nelems"):
        line_mesh((0, 0, 0), (1, 0, 0), 0)
    with pytest.raises(TypeError, match="nelems"):
        line_mesh((0, 0, 0), (1, 0, 0), 2.5)
    with pytest.raises(ValueError, match="start and end must differ"):
        line_mesh((1, 0, 0), (1, 0, 0), 2)
    with pytest.raises(ValueError, match=r"start must have shape \(3,\)"):
        line_mesh((0, 0), (1, 0, 0), 2)
    with pytest.raises(ValueError, match="turns"):
        helix_mesh(1.0, 1.0, 0, 4)
    with pytest.raises(ValueError, match="radial must not be parallel to axis"):
        helix_mesh(1.0, 1.0, 1, 4, radial=(0, 0, 1))
    with pytest.raises(ValueError, match="pitch"):
        helix_mesh(1.0, np.nan, 1, 4)


def test_with_end_boundaries_after_refinement():
    m = arc_mesh(1.0, 1.0, 3).refined()
    m = with_end_boundaries(m)
    validate_line_mesh(m)
    nodes = chain_nodes(m)
    assert m.facets[0, m.boundaries["start"]].tolist() == [nodes[0]]
    assert m.facets[0, m.boundaries["end"]].tolist() == [nodes[-1]]


def test_helix_default_radial_for_axis_along_x():
    m = helix_mesh(1.0, 0.5, 1, 8, axis=(-2, 0, 0))
    np.testing.assert_allclose(m.p[:, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(m.p[1:], axis=0), 1.0, atol=1e-12)
