"""Generated meshes carry their curve: one element per arc or helix is exact."""

import pickle

import numpy as np
import pytest
from skfem import MeshLine1

import skfem_reissner as sr
from skfem_reissner.mesh.meshes import curve_geometry

SECTION = sr.Section(1e4, 1e4, 1e4, 50.0, 100.0, 100.0)


@pytest.mark.parametrize("nelems", [1, 2, 5])
def test_arc_elements_have_the_arc_length_and_curvature(nelems):
    # a quarter arc of radius 3: length 3 pi / 2 (the chord of one element is 4.243)
    beam = sr.Beam(sr.arc_mesh(3.0, np.pi / 2, nelems), SECTION)
    assert beam.geometry.length.sum() == pytest.approx(1.5 * np.pi, rel=1e-12)
    # bending about G3 = +z (the plane normal) at 1 / R, no twist, no other bending
    k = beam.geometry.curvature
    assert np.allclose(np.abs(k[:, 2]), 1.0 / 3.0, rtol=1e-12, atol=0)
    assert np.abs(k[:, :2]).max() < 1e-12


@pytest.mark.parametrize("axis", [(0, 0, 1), (1, 0, 0), (1, 2, -2)])
@pytest.mark.parametrize("nelems", [1, 3])
def test_helix_elements_have_its_length_curvature_and_torsion(axis, nelems):
    a, pitch, turns = 1.0, 0.5, 0.5
    c = pitch / (2 * np.pi)
    beam = sr.Beam(sr.helix_mesh(a, pitch, turns, nelems, axis=axis), SECTION)
    # a half turn: length 3.152 (one element's chord is 2.016)
    assert beam.geometry.length.sum() == pytest.approx(turns * np.hypot(2 * np.pi * a, pitch),
                                                       rel=1e-12)
    # the frames are the helix's Frenet frames: twist tau about G1, bending kappa about
    # the binormal G3
    k = beam.geometry.curvature
    assert np.allclose(np.abs(k[:, 0]), c / (a * a + c * c), rtol=1e-12, atol=0)
    assert np.allclose(np.abs(k[:, 2]), a / (a * a + c * c), rtol=1e-12, atol=0)
    assert np.abs(k[:, 1]).max() < 1e-12


def test_one_arc_element_bends_exactly_under_an_end_moment():
    # a cantilever quarter arc (radius 3) under an in-plane end moment stays an arc of
    # curvature 1/R + M/EI and the same length: one element gives it to round-off
    R, M, EI = 3.0, 20.0, 100.0
    beam = sr.Beam(sr.arc_mesh(R, np.pi / 2, 1), SECTION)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, M])
    r = sr.solve(model)
    assert r.converged
    L = 1.5 * np.pi
    curvature = 1.0 / R + M / EI
    theta = L * curvature
    tip = np.array([np.sin(theta), 1.0 - np.cos(theta), 0.0]) / curvature
    assert np.abs(r.positions(beam)[:, -1] - tip).max() < 1e-10 * L


def test_meshes_without_the_curve_keep_the_node_estimate():
    arc = sr.arc_mesh(3.0, np.pi / 2, 1)
    assert curve_geometry(arc) is not None
    # the same points without the carried curve (as read from a file): the chord
    plain = MeshLine1(arc.p.copy(), arc.t.copy())
    assert curve_geometry(plain) is None
    with pytest.warns(UserWarning, match="element 0 has only its chord"):
        chord = sr.Beam(plain, SECTION).geometry.length.sum()
    assert chord == pytest.approx(3.0 * np.sqrt(2.0), rel=1e-12)
    # points moved after the mesh was made: the carried curve no longer applies
    moved = sr.arc_mesh(3.0, np.pi / 2, 4)
    moved.p[1, 2] += 0.1
    assert curve_geometry(moved) is None
    # it travels with the mesh
    again = pickle.loads(pickle.dumps(arc))
    assert np.array_equal(curve_geometry(again).tangents, curve_geometry(arc).tangents)


def test_straight_and_multi_element_meshes_keep_their_frames():
    # a line's carried tangent is its direction; a fine arc's frames are as the
    # node estimate gave them (exact on arcs already)
    line = sr.line_mesh((0, 0, 0), (1, 2, 2), 3)
    assert np.allclose(sr.node_tangents(line), np.array([[1], [2], [2]]) / 3.0, atol=1e-15)
    arc = sr.arc_mesh(2.0, 1.0, 6, tangent=(0, 1, 1), normal=(1, 0, 0))
    estimate = sr.node_tangents(MeshLine1(arc.p.copy(), arc.t.copy()))
    assert np.allclose(sr.node_tangents(arc), estimate, atol=1e-12)
    assert np.allclose(sr.node_frames(arc),
                       sr.node_frames(MeshLine1(arc.p.copy(), arc.t.copy())), atol=1e-12)
