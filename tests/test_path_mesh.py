"""path_mesh: pieces of lines, arcs and helices, one element each reproduces the curve."""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.beam.frames import frame_matrices
from skfem_reissner.mesh.meshes import curve_geometry

SECTION = sr.Section(1e4, 1e4, 1e4, 50.0, 100.0, 100.0)
# round-off of the closed forms and of element_geometry on lengths of order 1-10
EXACT = 1e-12


def test_line_arc_line_has_the_exact_length_curvature_and_end():
    pieces = [("line", {"length": 2.0}, 1), ("arc", {"radius": 3.0, "angle": np.pi / 2}, 1),
              ("line", {"length": 1.5}, 1)]
    beam = sr.Beam(sr.path_mesh(pieces), SECTION)
    # 2 + 3 pi / 2 + 1.5 (the arc's chord would give 4.243 instead of 4.712)
    assert beam.length == pytest.approx(3.5 + 1.5 * np.pi, rel=EXACT)
    assert np.abs(beam.mesh.p[:, -1] - [5.0, 4.5, 0.0]).max() < EXACT
    k = beam.geometry.curvature
    assert np.abs(k[[0, 2]]).max() < EXACT
    assert np.abs(k[1] - [0.0, 0.0, 1.0 / 3.0]).max() < EXACT


def test_a_helix_piece_is_the_helix_of_helix_mesh():
    # the same helix built by helix_mesh and as a piece starting with its start tangent:
    # an independent construction of points and frames
    ref = sr.helix_mesh(1.0, 0.5, 0.4, 1)
    t0 = curve_geometry(ref).tangents[:, 0]
    piece = sr.path_mesh([("helix", {"radius": 1.0, "pitch": 0.5, "turns": 0.4,
                                     "axis": (0, 0, 1)}, 1)],
                         start=ref.p[:, 0], tangent=t0, normal=(0, 0, 1))
    assert np.abs(piece.p - ref.p).max() < EXACT
    assert np.abs(frame_matrices(piece) - frame_matrices(ref)).max() < EXACT


@pytest.mark.parametrize("nelems", [1, 3])
def test_every_piece_keeps_its_curvature_and_twist_and_the_frame_is_continuous(nelems):
    a, pitch, turns = 1.0, 0.5, 0.4
    c = pitch / (2 * np.pi)
    pieces = [("line", {"length": 2.0}, nelems),
              ("arc", {"radius": 3.0, "angle": np.pi / 2}, nelems),
              ("helix", {"radius": a, "pitch": pitch, "turns": turns}, nelems),
              # leaves the plane: its natural frame (G3 = its normal) is rolled
              ("arc", {"radius": 2.0, "angle": 1.0, "normal": (1, 1, 0)}, nelems),
              ("line", {"length": 1.0}, nelems)]
    mesh = sr.path_mesh(pieces)
    beam = sr.Beam(mesh, SECTION)
    lengths = [2.0, 1.5 * np.pi, turns * np.hypot(2 * np.pi * a, pitch), 2.0, 1.0]
    k = beam.geometry.curvature
    for i, length in enumerate(lengths):
        el = mesh.subdomains[f"piece{i}"]
        assert beam.geometry.length[el].sum() == pytest.approx(length, rel=EXACT)
        # constant along the piece whatever its number of elements
        assert np.abs(k[el] - k[el[0]]).max() < EXACT
    bend = lambda i: np.hypot(*k[mesh.subdomains[f"piece{i}"][0], 1:])
    twist = lambda i: k[mesh.subdomains[f"piece{i}"][0], 0]
    # the helix: its Frenet twist and bending (its natural frame, the incoming G3 = +z is
    # the side of its axis), the arcs bend at 1 / R without twist, the lines not at all
    assert twist(2) == pytest.approx(c / (a * a + c * c), rel=EXACT)
    assert bend(2) == pytest.approx(a / (a * a + c * c), rel=EXACT)
    for i, radius in ((1, 3.0), (3, 2.0)):
        assert bend(i) == pytest.approx(1.0 / radius, rel=EXACT)
        assert abs(twist(i)) < EXACT
    assert np.abs(k[mesh.subdomains["piece4"]]).max() < EXACT
    # the out-of-plane arc bends about an axis between G2 and G3 (its frame is rolled to
    # stay continuous), the in-plane one about G3
    arc2 = k[mesh.subdomains["piece3"][0]]
    assert abs(arc2[1]) > 0.1 and abs(arc2[2]) > 0.1
    # continuity at the junctions: the frames of the nodes next to a junction differ by
    # the same rotation as two nodes inside a piece (one element's rotation), checked
    # through the relative rotation angle of consecutive frames against L |kappa|
    R = frame_matrices(mesh)
    rel = np.einsum("jin,jkn->nik", R[:, :, :-1], R[:, :, 1:])
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert np.allclose(angle, beam.geometry.length * np.linalg.norm(k, axis=1),
                       rtol=1e-10, atol=1e-12)


def test_a_bent_path_of_one_element_per_piece_is_exact():
    # a cantilever line + quarter arc under an in-plane end moment stays a line bent to
    # curvature M/EI followed by an arc of curvature 1/R + M/EI
    R, M, EI, L1 = 3.0, 20.0, 100.0, 2.0
    mesh = sr.path_mesh([("line", {"length": L1}, 1),
                         ("arc", {"radius": R, "angle": np.pi / 2}, 1)])
    beam = sr.Beam(mesh, SECTION)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, M])
    r = sr.solve(model)
    assert r.converged
    k1, k2 = M / EI, 1.0 / R + M / EI
    a1 = k1 * L1
    x1 = np.array([np.sin(a1), 1 - np.cos(a1), 0.0]) / k1
    a2 = k2 * 1.5 * np.pi
    t1 = np.array([np.cos(a1), np.sin(a1), 0.0])
    n1 = np.array([-np.sin(a1), np.cos(a1), 0.0])
    tip = x1 + (np.sin(a2) * t1 + (1 - np.cos(a2)) * n1) / k2
    # Newton's tolerance on a model of size 5
    assert np.abs(r.positions(beam)[:, -1] - tip).max() < 1e-9


@pytest.mark.parametrize("pieces, message", [
    ([], "pieces is empty"),
    ("line", "pieces must be a sequence"),
    ([("line", {"length": 1.0})], r"pieces\[0\] must be a tuple"),
    ([("line", {"length": 1.0}, 1), ("spiral", {}, 1)], r"pieces\[1\]: unknown kind 'spiral'"),
    ([("arc", {"radius": 1.0}, 1)], r"pieces\[0\]: an arc needs the key 'angle'"),
    ([("line", {"length": 1.0}, 1), ("arc", {"radus": 1.0, "angle": 1.0}, 2)],
     r"pieces\[1\]: unknown key 'radus'"),
    ([("line", {"length": -1.0}, 1)], r"pieces\[0\]\['length'\] must be a positive"),
    ([("line", {"length": 1.0}, 0)], r"pieces\[0\]: nelems must be an integer >= 1"),
    ([("line", {"length": 1.0}, 2.0)], r"pieces\[0\]: nelems must be an integer"),
    ([("line", {"length": 1.0}, 1), ("helix", {"radius": 1.0, "pitch": 0.1, "turns": True}, 1)],
     r"pieces\[1\]\['turns'\]"),
    ([("line", {"length": 1.0}, 1), ("arc", {"radius": 1.0, "angle": 1.0, "normal": (2, 0, 0)},
                                     1)], r"pieces\[1\]\['normal'\] must not be parallel"),
    ([("line", {"length": 1.0}, 1), ("arc", [1.0, 1.0], 1)], r"pieces\[1\]: the parameters"),
])
def test_bad_pieces_are_refused_naming_the_piece_and_the_key(pieces, message):
    with pytest.raises(ValueError, match=message):
        sr.path_mesh(pieces)


def test_a_two_node_mesh_without_its_curve_warns_naming_the_beam_and_the_element():
    import warnings

    from skfem import MeshLine1

    arc = sr.arc_mesh(3.0, np.pi / 2, 1)
    with pytest.warns(UserWarning, match=r"Beam 'quarter': element 0 has only its chord"):
        sr.Beam(MeshLine1(arc.p.copy(), arc.t.copy()), SECTION, name="quarter")
    moved = sr.arc_mesh(3.0, np.pi / 2, 1)
    moved.p[2] += 1.0  # points changed after generation: the carried curve no longer holds
    with pytest.warns(UserWarning, match="element 0 has only its chord"):
        sr.Beam(moved, SECTION)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sr.Beam(arc, SECTION)  # carries its curve
        sr.Beam(sr.path_mesh([("arc", {"radius": 3.0, "angle": 1.0}, 1)]), SECTION)
        sr.Beam(sr.polyline_mesh([[0, 0, 0], [1, 0, 0]]), SECTION)  # a segment, as given
        sr.Beam(MeshLine1(arc.p.copy(), arc.t.copy()), SECTION, frames=sr.node_frames(arc))
        # three nodes: the estimate takes the circle through them (exact on an arc)
        three = sr.arc_mesh(3.0, np.pi / 2, 2)
        sr.Beam(MeshLine1(three.p.copy(), three.t.copy()), SECTION)
