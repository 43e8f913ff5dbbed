import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skfem_reissner.beam.frames import (
    frame_matrices,
    frames_from_matrices,
    node_frames,
    node_tangents,
)
from skfem_reissner.math import rotations
from skfem_reissner.mesh.meshes import arc_mesh, helix_mesh, line_mesh, polyline_mesh


def check_orthonormal(R):
    gram = np.einsum("kin,kjn->ijn", R, R)
    np.testing.assert_allclose(gram, np.eye(3)[:, :, None] * np.ones(R.shape[2]), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(np.moveaxis(R, 2, 0)), 1.0, atol=1e-12)


def circle_points(radius, angles, centre=(0.0, 0.0, 0.0), e1=(1, 0, 0), e2=(0, 1, 0)):
    c, e1, e2 = (np.asarray(v, dtype=float) for v in (centre, e1, e2))
    return (c[:, None] + radius * (np.outer(e1, np.cos(angles)) + np.outer(e2, np.sin(angles)))).T


def exact_circle_tangents(angles, e1=(1, 0, 0), e2=(0, 1, 0)):
    e1, e2 = np.asarray(e1, float), np.asarray(e2, float)
    return np.outer(e1, -np.sin(angles)) + np.outer(e2, np.cos(angles))


def test_tangents_exact_on_arc_mesh():
    m = arc_mesh(3.0, 2.5, 9)
    phi = 2.5 * np.arange(10) / 9
    exact = np.array([np.cos(phi), np.sin(phi), 0 * phi])
    np.testing.assert_allclose(node_tangents(m), exact, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.05, 1.0), min_size=2, max_size=12),
    st.floats(0.1, 100.0),
    st.floats(-np.pi, np.pi),
)
def test_tangents_exact_on_unequally_spaced_circle(steps, radius, phase):
    angles = phase + np.concatenate(([0.0], np.cumsum(steps)))
    # tilted plane, off-origin centre
    e1 = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    e2 = np.array([-1.0, 1.0, 2.0]) / np.sqrt(6)
    pts = circle_points(radius, angles, centre=(1.0, -2.0, 0.5), e1=e1, e2=e2)
    t = node_tangents(polyline_mesh(pts))
    np.testing.assert_allclose(t, exact_circle_tangents(angles, e1, e2), atol=1e-12)


def test_tangents_straight_and_two_node():
    pts = np.array([[0, 0, 0], [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [1.5, 3.0, 4.5]])
    t = node_tangents(polyline_mesh(pts))
    np.testing.assert_allclose(t, (np.array([1, 2, 3]) / np.sqrt(14))[:, None] * np.ones(4),
                               atol=1e-12)
    t2 = node_tangents(line_mesh((0, 0, 0), (0, 3, 4), 1))
    np.testing.assert_allclose(t2, np.array([[0, 0], [0.6, 0.6], [0.8, 0.8]]), atol=1e-15)


def test_straight_beam_along_x():
    R = frame_matrices(line_mesh((0, 0, 0), (5, 0, 0), 4))
    np.testing.assert_allclose(R, np.eye(3)[:, :, None] * np.ones(5), atol=1e-15)
    q = node_frames(line_mesh((0, 0, 0), (5, 0, 0), 4))
    np.testing.assert_allclose(q, np.array([[1.0], [0], [0], [0]]) * np.ones(5), atol=1e-15)


def test_straight_beam_along_z_uses_y():
    R = frame_matrices(line_mesh((0, 0, 0), (0, 0, 2), 3))
    np.testing.assert_allclose(R[:, 0, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(R[:, 1, 0], [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(R[:, 2, 0], [0, 1, 0], atol=1e-15)
    R = frame_matrices(line_mesh((0, 0, 0), (0, 0, -2), 3))
    np.testing.assert_allclose(R[:, 2, 0], [0, 1, 0], atol=1e-15)
    check_orthonormal(R)


def test_straight_oblique_beam():
    R = frame_matrices(line_mesh((0, 0, 0), (1, 1, 1), 2))
    check_orthonormal(R)
    g3 = np.array([-1, -1, 2]) / np.sqrt(6)
    np.testing.assert_allclose(R[:, 2, :], g3[:, None] * np.ones(3), atol=1e-14)


def test_default_arc_frame():
    m = arc_mesh(2.0, 3.0, 6)
    R = frame_matrices(m)
    check_orthonormal(R)
    np.testing.assert_allclose(R[:, 2, :], np.array([[0.0], [0], [1]]) * np.ones(7), atol=1e-12)
    centre = np.array([0.0, 2.0, 0.0])
    inward = (centre[:, None] - m.p) / 2.0
    np.testing.assert_allclose(R[:, 1, :], inward, atol=1e-12)


def test_arc_turning_the_other_way_keeps_g2_inward():
    m = arc_mesh(1.0, 1.0, 5, normal=(0, 0, -1))  # turns towards -y
    R = frame_matrices(m)
    np.testing.assert_allclose(R[:, 2, 0], [0, 0, -1], atol=1e-12)
    centre = np.array([0.0, -1.0, 0.0])
    np.testing.assert_allclose(R[:, 1, :], centre[:, None] - m.p, atol=1e-12)


def test_tilted_plane_curve():
    normal = np.array([1.0, 2.0, 2.0]) / 3.0
    m = arc_mesh(1.5, 2.0, 8, start=(1, 1, 1), tangent=(2, -1, 0), normal=normal)
    R = frame_matrices(m)
    check_orthonormal(R)
    np.testing.assert_allclose(R[:, 2, :], normal[:, None] * np.ones(9), atol=1e-12)


def test_helix_default_frame_is_binormal_frame():
    radius, pitch = 1.0, 0.8
    m = helix_mesh(radius, pitch, 1.5, 120)
    R = frame_matrices(m)
    check_orthonormal(R)
    phi = 2 * np.pi * 1.5 * np.arange(121) / 120
    c = pitch / (2 * np.pi)
    s = np.hypot(radius, c)
    t = np.array([-radius * np.sin(phi), radius * np.cos(phi), c * np.ones_like(phi)]) / s
    np.testing.assert_allclose(R[:, 0, :], t, atol=1e-3)  # chord-circle estimate
    inward = np.array([-np.cos(phi), -np.sin(phi), 0 * phi])
    np.testing.assert_allclose(R[:, 1, :], inward, atol=1e-3)
    assert np.all(R[2, 2, :] > 0)


def test_reference_parallel_to_tangent_names_node():
    # straight along x at the start, straight along z at the end
    m = polyline_mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 1, 0], [2, 1, 1], [2, 1, 2]])
    t = node_tangents(m)
    np.testing.assert_allclose(t[:, [0, 1]], [[1, 1], [0, 0], [0, 0]], atol=1e-15)
    np.testing.assert_allclose(t[:, [4, 5]], [[0, 0], [0, 0], [1, 1]], atol=1e-15)
    with pytest.raises(ValueError, match="at node 0"):
        frame_matrices(m, reference=(1, 0, 0))
    with pytest.raises(ValueError, match=r"parallel to the tangent .* at node 4"):
        node_frames(m, reference=(0, 0, 1))
    # the default reference of this non-planar curve is +z: fails at node 4 too
    with pytest.raises(ValueError, match=r"default reference \+z.* at node 4"):
        node_frames(m)
    per_node = np.cross(t.T, [0.3, 0.5, 0.7]).T
    per_node[:, 2] = -3.0 * t[:, 2]
    with pytest.raises(ValueError, match="at node 2"):
        frame_matrices(m, reference=per_node)
    per_node[:, 2] = per_node[:, 1]
    check_orthonormal(frame_matrices(m, reference=per_node))


def test_reference_shapes():
    m = arc_mesh(1.0, 1.0, 3)
    R = frame_matrices(m, reference=np.tile([[0.0], [0.0], [1.0]], (1, 4)))
    np.testing.assert_allclose(R, frame_matrices(m), atol=1e-14)
    with pytest.raises(ValueError, match="reference must have shape"):
        frame_matrices(m, reference=np.zeros((3, 2)))
    with pytest.raises(ValueError, match="reference direction at node 1 is not finite"):
        frame_matrices(m, reference=np.array([[0, 0, 0, 0], [0, np.nan, 0, 0], [1, 1, 1, 1.0]]))


def test_twist():
    m = line_mesh((0, 0, 0), (1, 0, 0), 2)
    R = frame_matrices(m, twist=np.pi / 2)
    np.testing.assert_allclose(R[:, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(R[:, 2, 0], [0, -1, 0], atol=1e-15)
    angles = np.array([0.0, 0.3, 0.6])
    R = frame_matrices(m, twist=angles)
    np.testing.assert_allclose(R[:, 1, :], [np.zeros(3), np.cos(angles), np.sin(angles)],
                               atol=1e-15)
    check_orthonormal(R)
    with pytest.raises(ValueError, match="twist must be a scalar"):
        frame_matrices(m, twist=[0.0, 1.0])
    with pytest.raises(ValueError, match="twist angle at node 1"):
        frame_matrices(m, twist=[0.0, np.inf, 1.0])


def test_quaternions_match_matrices():
    for m in (arc_mesh(1.0, 4.0, 7), helix_mesh(0.5, 0.2, 2, 20), line_mesh((0, 0, 0),
                                                                            (-1, 0, 0), 2)):
        R = frame_matrices(m, twist=0.4)
        q = node_frames(m, twist=0.4)
        assert q.shape == (4, m.p.shape[1])
        np.testing.assert_allclose(np.linalg.norm(q, axis=0), 1.0, atol=1e-14)
        np.testing.assert_allclose(rotations.to_matrix(q), R, atol=1e-12)


def test_frames_from_matrices():
    R = frame_matrices(helix_mesh(1.0, 0.3, 1, 8))
    np.testing.assert_allclose(rotations.to_matrix(frames_from_matrices(R)), R, atol=1e-12)
    bad = R.copy()
    bad[:, :, 3] *= 1.01
    with pytest.raises(ValueError, match="node 3 is not orthonormal"):
        frames_from_matrices(bad)
    refl = R.copy()
    refl[:, 2, 5] *= -1
    with pytest.raises(ValueError, match="node 5 has determinant -1"):
        frames_from_matrices(refl)
    nan = R.copy()
    nan[0, 0, 1] = np.nan
    with pytest.raises(ValueError, match="node 1 is not finite"):
        frames_from_matrices(nan)
    with pytest.raises(ValueError, match="shape"):
        frames_from_matrices(np.eye(3))
    # 180 degree rotation
    q = frames_from_matrices(np.diag([-1.0, -1.0, 1.0])[:, :, None])
    np.testing.assert_allclose(np.abs(q[:, 0]), [0, 0, 0, 1], atol=1e-15)


def test_helix_about_other_axis_with_axis_reference():
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    m = helix_mesh(1.0, 0.5, 1, 200, axis=axis, radial=(0, 1, -1))
    R = frame_matrices(m, reference=axis)
    check_orthonormal(R)
    off_axis = m.p - np.outer(axis, axis @ m.p)
    np.testing.assert_allclose(R[:, 1, :], -off_axis, atol=1e-3)
    assert np.all(axis @ R[:, 2, :] > 0)
