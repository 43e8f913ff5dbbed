"""ParaView output: meshes, .vtu files and .pvd series (skfem_reissner.post.vtk)."""

from __future__ import annotations

import dataclasses
import errno
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import meshio
import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.interface.laws import Linear
from skfem_reissner.math import rotations as rot
from skfem_reissner.post import vtk as sv

W, H, NE = 0.1, 0.02, 16
ELEMENT_KEYS = {
    "strain_material", "curvature_material", "force_mid_material", "moment_mid_material",
    "force_b_global", "moment_b_global",
}


def _roll(section=None, steps=2, **kw):
    """A clamped strip rolled up into a half circle by an end moment about z."""
    sec = section or sr.Section.rectangle(W, H, E=1e5, nu=0.3)
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], NE), sec, name="strip")
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0, 0, np.pi * sec.EI3])
    return sr.solve(model, steps=steps, **kw), beam


@pytest.fixture(scope="module")
def roll():
    result, beam = _roll()
    assert result.converged
    return result, beam


@dataclass(frozen=True)
class _Remembering(Linear):
    """Linear law that remembers the largest gap norm (a history variable)."""

    def initial_history(self, npoints):
        return np.zeros(npoints)

    def updated_history(self, gap, history):
        return np.maximum(history, np.linalg.norm(gap, axis=1))


@dataclass(frozen=True)
class _Factor(Linear):
    """Linear law with a bond factor s(|gap|)."""

    def bond_factor(self, gap, history):
        return 1.0 / (1.0 + np.linalg.norm(gap, axis=1))


def _two_layer(n=8, K=1e3, law=None, q=1e-3, L=1.0, region=None):
    """Two bonded layers under a distributed load (as in test_interfaces)."""
    EA, EI, big = 1e4, 1.0, 1e9
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, big, big, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [L, 0, h / 2], n), sec, name="top")
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [L, 0, -h / 2], n), sec, name="bottom")
    model = sr.Model([top, bot])
    model.fix(bot, "start", ["r^1", "r^2", "r^3", "theta^1"])
    model.fix(bot, "end", ["r^2", "r^3"])
    model.fix(top, "start", ["r^2", "theta^1"])
    model.interface(top, bot, law or Linear([K, big, big]), offset_a=[0, 0, -h / 2],
                    offset_b=[0, 0, h / 2], region=region)
    model.distributed_force(top, [0, 0, -q])
    return sr.solve(model, steps=2)


def _pvd(path):
    root = ET.parse(path).getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(float(d.get("timestep")), int(d.get("part")), d.get("file"))
            for d in root.find("Collection").findall("DataSet")]


# --- centerline ---------------------------------------------------------------


def test_centerline_fields(roll):
    result, beam = roll
    mesh = sv.centerline_mesh(result, beam)
    assert mesh.points.shape == (NE + 1, 3)
    assert mesh.cells[0].type == "line" and mesh.cells[0].data.shape == (NE, 2)
    pd = mesh.point_data
    np.testing.assert_array_equal(mesh.points, result.positions(beam, 0).T)  # reference
    np.testing.assert_allclose(mesh.points + pd["displacement"], result.positions(beam).T,
                               rtol=0, atol=1e-12)
    deformed = sv.centerline_mesh(result, beam, deformed=True)
    np.testing.assert_array_equal(deformed.points, result.positions(beam).T)
    np.testing.assert_array_equal(deformed.point_data["displacement"], pd["displacement"])
    np.testing.assert_allclose(pd["displacement"], result.displacements(beam).T)
    R = rot.to_matrix(result.quaternions(beam))
    for i in range(3):
        np.testing.assert_allclose(pd[f"G{i + 1}"], R[:, i].T)
    # tip of the half circle: G1 = -x, G2 = -y (towards the centre), G3 = z
    np.testing.assert_allclose(pd["G1"][-1], [-1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(pd["G2"][-1], [0, -1, 0], atol=1e-9)
    np.testing.assert_allclose(pd["rotation_vector"][-1], [0, 0, np.pi], atol=1e-9)
    np.testing.assert_allclose(pd["rotation_vector"][:, 2], np.linspace(0, np.pi, NE + 1),
                               atol=1e-9)
    er = result.element_results(beam)
    assert ELEMENT_KEYS <= set(mesh.cell_data)
    for k, v in er.items():
        np.testing.assert_allclose(mesh.cell_data[k][0], v.T)
    # pure bending: curvature pi / L about G3 in every element
    np.testing.assert_allclose(mesh.cell_data["curvature_material"][0][:, 2], np.pi, rtol=1e-9)


# --- solid ----------------------------------------------------------------------


def test_solid_rolled_strip_geometry(roll):
    result, beam = roll
    rho = 1.0 / np.pi
    mesh = sv.solid_mesh(result, beam, segments=4, deformed=True)
    pts = mesh.points
    assert mesh.cells[0].type == "hexahedron"
    assert mesh.cells[0].data.shape == (NE * 4, 8)
    assert pts.shape == ((NE * 4 + 1) * 4, 3)
    # tip section: tip node +- w/2 G2 +- h/2 G3 of the tip frame
    tip = result.positions(beam)[:, -1]
    Rt = rot.to_matrix(result.quaternions(beam)[:, -1])
    corners = np.array([tip + a * W / 2 * Rt[:, 1] + b * H / 2 * Rt[:, 2]
                        for a in (-1, 1) for b in (-1, 1)])
    near = pts[np.argsort(np.linalg.norm(pts - tip, axis=1))[:4]]
    for c in corners:
        assert np.min(np.linalg.norm(near - c, axis=1)) < 1e-10
    # top and bottom faces stay in the planes z = +-h/2
    np.testing.assert_allclose(np.abs(pts[:, 2]), H / 2, atol=1e-10)
    assert np.sum(pts[:, 2] > 0) == pts.shape[0] // 2
    # inner and outer side on circles about the centre (0, rho) of the roll,
    # also inside the elements (exact constant-curvature kinematics)
    radius = np.hypot(pts[:, 0], pts[:, 1] - rho)
    inner = radius < rho
    np.testing.assert_allclose(radius[inner], rho - W / 2, atol=1e-9)
    np.testing.assert_allclose(radius[~inner], rho + W / 2, atol=1e-9)
    assert inner.sum() == pts.shape[0] // 2
    # the inner side is the +G2 side: at the tip it is the one towards -y
    assert np.all(near[np.linalg.norm(near - (tip + W / 2 * Rt[:, 1]), axis=1) < H][:, 1]
                  < tip[1])
    # cell data copied from the elements; displacement of material points
    elem = mesh.cell_data["element"][0]
    np.testing.assert_array_equal(elem, np.repeat(np.arange(NE), 4))
    er = result.element_results(beam)
    np.testing.assert_allclose(mesh.cell_data["moment_mid_material"][0], er[
        "moment_mid_material"].T[elem])
    mesh0 = sv.solid_mesh(result, beam, step=0, segments=4)
    np.testing.assert_allclose(mesh.point_data["displacement"], pts - mesh0.points, atol=1e-14)
    np.testing.assert_allclose(mesh0.point_data["displacement"], 0.0)
    # default: the points of the reference solid, warped by displacement onto the deformed
    ref = sv.solid_mesh(result, beam, segments=4)
    np.testing.assert_array_equal(ref.points, mesh0.points)
    np.testing.assert_allclose(ref.points + ref.point_data["displacement"], pts,
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["circle", "tube", "none"])
def test_solid_sections(kind):
    r, ri = 0.03, 0.02
    sec = {
        "circle": sr.Section.circle(r, E=1e5, nu=0.3),
        "tube": sr.Section.tube(r, ri, E=1e5, nu=0.3),
        "none": sr.Section(1, 1, 1, 1, 1, 1),
    }[kind]
    result, beam = _roll(sec, steps=1)
    mesh = sv.solid_mesh(result, beam, step=0, segments=2, circle_points=12)
    assert mesh.cells[0].type == "hexahedron"
    pts = mesh.points
    dist = np.hypot(pts[:, 1], pts[:, 2])  # straight initial axis along x
    if kind == "circle":
        assert set(np.round(dist, 12)) == {0.0, r}
        assert mesh.cells[0].data.shape == (NE * 2 * 6, 8)
    elif kind == "tube":
        assert set(np.round(dist, 12)) == {ri, r}
        assert mesh.cells[0].data.shape == (NE * 2 * 12, 8)
    else:  # square of 5 % of the length, or of a given size
        np.testing.assert_allclose(np.abs(pts[:, 1:]), 0.025)
        big = sv.solid_mesh(result, beam, step=0, size=0.2)
        np.testing.assert_allclose(np.abs(big.points[:, 1:]), 0.1)
    # the deformed solid follows the axis: section centroids on the centerline
    last = sv.solid_mesh(result, beam, segments=2, circle_points=12, deformed=True)
    c = result.positions(beam)[:, -1]
    assert np.min(np.linalg.norm(last.points - c, axis=1)) <= (r if kind != "none" else 0.04)


# --- interfaces -------------------------------------------------------------------


@pytest.fixture(scope="module")
def layers():
    return _two_layer()


def test_interface_mesh_values(layers):
    result = layers
    assert result.converged
    data = result.interface(0)
    mesh = sv.interface_mesh(result, 0, deformed=True)
    m = data["gap"].shape[1]
    assert mesh.points.shape == (m, 3)
    assert mesh.cells[0].type == "vertex" and mesh.cells[0].data.shape == (m, 1)
    np.testing.assert_allclose(mesh.points, data["points_a"].T)
    np.testing.assert_allclose(mesh.point_data["gap"], data["gap"].T)
    np.testing.assert_allclose(mesh.point_data["traction"], data["traction"].T)
    np.testing.assert_allclose(mesh.point_data["points_b"], data["points_b"].T)
    np.testing.assert_allclose(mesh.point_data["bond_state"], 1.0)
    assert np.abs(data["traction"]).max() > 0
    # ribbon: one quad between consecutive points, points of B appended
    rib = sv.interface_mesh(result, 0, ribbon=True, deformed=True)
    assert rib.points.shape == (2 * m, 3)
    np.testing.assert_allclose(rib.points[m:], data["points_b"].T)
    quads = rib.cells[1].data
    assert rib.cells[1].type == "quad" and quads.shape == (m - 1, 4)
    np.testing.assert_array_equal(rib.point_data["side"], np.r_[np.zeros(m), np.ones(m)])


def test_interface_ribbon_skips_delamination():
    result = _two_layer(region=[(0.0, 0.4), (0.6, 1.0)])
    m = result.interface(0)["gap"].shape[1]
    assert m == 12  # 2 Gauss points in 3 + 3 of the 8 elements
    rib = sv.interface_mesh(result, 0, ribbon=True)
    assert rib.cells[1].data.shape == (m - 2, 4)


def test_interface_bond_state():
    big = 1e9
    result = _two_layer(law=_Remembering((1e3, big, big)))
    data = result.interface(0)
    mesh = sv.interface_mesh(result, 0)
    assert np.abs(data["history"]).max() > 0
    np.testing.assert_allclose(mesh.point_data["bond_state"], data["history"])
    result = _two_layer(law=_Factor((1e3, big, big)))
    data = result.interface(0)
    mesh = sv.interface_mesh(result, 0)
    expected = 1.0 / (1.0 + np.linalg.norm(data["gap"], axis=0))
    np.testing.assert_allclose(mesh.point_data["bond_state"], expected)
    assert np.all(expected < 1.0)


def test_interface_foundation_partners():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.foundation(beam, Linear(10.0))
    model.fix(beam, 0, ["theta^1"])
    model.force(beam, "end", [0, -0.01, 0])
    result = sr.solve(model)
    mesh = sv.interface_mesh(result, 0, deformed=True)
    np.testing.assert_allclose(mesh.point_data["points_b"], result.interface(0, 0)["points_a"].T)
    np.testing.assert_allclose(mesh.point_data["gap"],
                               mesh.point_data["points_b"] - mesh.points, atol=1e-14)


# --- files --------------------------------------------------------------------------


def test_write_vtu_reload_meshio(roll, tmp_path):
    result, beam = roll
    out = sv.write_vtu(result, tmp_path / "out", prefix="roll")
    assert out == tmp_path / "out"
    n = len(result.states)
    for kind in ("centerline", "solid"):
        entries = _pvd(out / f"roll_{kind}.pvd")
        assert len(entries) == n
        times = [e[0] for e in entries]
        assert times == list(range(n))  # the step index
        assert np.all(np.diff(times) > 0)
        assert all((out / f).is_file() and "/" not in f for _, _, f in entries)
    for s in range(n):
        line = meshio.read(out / f"roll_strip_{s:04d}.vtu")
        np.testing.assert_allclose(line.points, result.positions(beam, 0).T)
        np.testing.assert_allclose(line.point_data["displacement"],
                                   result.displacements(beam, s).T)
        assert line.point_data["G3"].shape == (NE + 1, 3)
        assert ELEMENT_KEYS <= set(line.cell_data)
        np.testing.assert_allclose(line.cell_data["force_b_global"][0],
                                   result.element_results(beam, s)["force_b_global"].T)
        solid = meshio.read(out / f"roll_strip_solid_{s:04d}.vtu")
        ref = sv.solid_mesh(result, beam, s)
        np.testing.assert_allclose(solid.points, ref.points)
        np.testing.assert_array_equal(solid.cells_dict["hexahedron"], ref.cells[0].data)
        np.testing.assert_allclose(solid.point_data["displacement"],
                                   ref.point_data["displacement"])


def test_write_vtu_layers_and_interfaces(layers, tmp_path):
    result = layers
    sv.write_vtu(result, tmp_path, steps=[-1], solid=False)
    last = len(result.states) - 1
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted([
        f"result_top_{last:04d}.vtu", f"result_bottom_{last:04d}.vtu",
        f"result_interface0_{last:04d}.vtu", "result_centerline.pvd", "result_interface0.pvd",
    ])
    parts = _pvd(tmp_path / "result_centerline.pvd")
    assert [(p, f) for _, p, f in parts] == [(0, f"result_top_{last:04d}.vtu"),
                                             (1, f"result_bottom_{last:04d}.vtu")]
    itf = meshio.read(tmp_path / f"result_interface0_{last:04d}.vtu")
    data = result.interface(0)
    m = data["gap"].shape[1]
    np.testing.assert_allclose(itf.point_data["gap"][:m], data["gap"].T)
    np.testing.assert_allclose(itf.point_data["traction"][:m], data["traction"].T)
    assert {"vertex", "quad"} <= set(itf.cells_dict)


def test_write_vtu_stopped_run(tmp_path):
    result = _roll(steps=4, max_steps=1)[0]
    assert not result.converged and len(result.states) == 2
    sv.write_vtu(result, tmp_path, solid=False)
    entries = _pvd(tmp_path / "result_centerline.pvd")
    assert [e[0] for e in entries] == [0.0, 1.0]
    sv.write_vtu(result, tmp_path, solid=False, time="load_factor")
    entries = _pvd(tmp_path / "result_centerline.pvd")
    assert [e[0] for e in entries] == pytest.approx([0.0, 0.25])


def test_reload_pyvista(roll, layers, tmp_path):
    pv = pytest.importorskip("pyvista", reason="pyvista is not installed (pip install pyvista)")
    result, beam = roll
    sv.write_vtu(result, tmp_path)
    last = len(result.states) - 1
    line = pv.read(tmp_path / f"result_strip_{last:04d}.vtu")
    np.testing.assert_allclose(line.points, result.positions(beam, 0).T)
    np.testing.assert_allclose(line.point_data["displacement"], result.displacements(beam).T)
    assert ELEMENT_KEYS <= set(line.cell_data.keys())
    solid = pv.read(tmp_path / f"result_strip_solid_{last:04d}.vtu")
    assert solid.n_cells == NE * 4
    vol = solid.compute_cell_sizes()["Volume"]
    assert np.all(vol > 0)  # VTK node order, cells not inside out
    assert vol.sum() == pytest.approx(W * H * 1.0, rel=1e-3)
    reader = pv.get_reader(tmp_path / "result_solid.pvd")
    np.testing.assert_allclose(reader.time_values, np.arange(len(result.states)))
    sv.write_vtu(result, tmp_path / "lf", time="load_factor")
    reader = pv.get_reader(tmp_path / "lf" / "result_solid.pvd")
    np.testing.assert_allclose(reader.time_values, result.load_factors)
    # interfaces and round sections through VTK
    res2 = layers
    sv.write_vtu(res2, tmp_path / "layers", steps=[-1])
    itf = pv.read(tmp_path / "layers" / f"result_interface0_{len(res2.states) - 1:04d}.vtu")
    m = res2.interface(0)["gap"].shape[1]
    np.testing.assert_allclose(itf.point_data["gap"][:m], res2.interface(0)["gap"].T)
    res3, tube = _roll(sr.Section.tube(0.03, 0.02, E=1e5, nu=0.3), steps=1)
    res4, circ = _roll(sr.Section.circle(0.03, E=1e5, nu=0.3), steps=1)
    for res, b in ((res3, tube), (res4, circ)):
        grid = pv.from_meshio(sv.solid_mesh(res, b))
        assert np.all(grid.compute_cell_sizes()["Volume"] > 0)


def test_write_vtu_time_when_load_factors_turn_back(roll, tmp_path):
    result = roll[0]
    n = len(result.states)
    back = dataclasses.replace(result, load_factors_list=[0.0, 1.0, 0.5][:n])
    sv.write_vtu(back, tmp_path, solid=False)  # auto: step index
    assert [e[0] for e in _pvd(tmp_path / "result_centerline.pvd")] == list(range(n))
    with pytest.raises(ValueError, match="do not increase"):
        sv.write_vtu(back, tmp_path, solid=False, time="load_factor")
    sv.write_vtu(result, tmp_path, solid=False, time="step", steps=[0, -1])
    assert [e[0] for e in _pvd(tmp_path / "result_centerline.pvd")] == [0, n - 1]


# --- output convention: reference points + displacement -------------------------


def _section_points(result, beam, step, sec_pts):
    """Section corners at every node from the result's positions and frames."""
    r = result.positions(beam, step).T
    R = np.moveaxis(rot.to_matrix(result.quaternions(beam, step)), -1, 0)
    return r[:, None, :] + np.einsum("nij,kj->nki", R, sec_pts)


def test_warp_by_displacement_gives_deformed(roll, layers, tmp_path):
    result, beam = roll
    last = len(result.states) - 1
    sv.write_vtu(result, tmp_path / "roll", segments=3)
    sv.write_vtu(layers, tmp_path / "layers", solid=False)
    line = meshio.read(tmp_path / "roll" / f"result_strip_{last:04d}.vtu")
    np.testing.assert_array_equal(line.points, result.positions(beam, 0).T)
    np.testing.assert_allclose(line.points + line.point_data["displacement"],
                               result.positions(beam).T, rtol=0, atol=1e-12)
    solid = meshio.read(tmp_path / "roll" / f"result_strip_solid_{last:04d}.vtu")
    warped = (solid.points + solid.point_data["displacement"]).reshape(-1, 4, 3)
    corners = 0.5 * np.array([[0, -W, -H], [0, W, -H], [0, W, H], [0, -W, H]])
    # the sections at the nodes are stations 0, 3, 6, ... (3 slices per element)
    np.testing.assert_allclose(warped[::3], _section_points(result, beam, last, corners),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(solid.points.reshape(-1, 4, 3)[::3],
                               _section_points(result, beam, 0, corners), rtol=0, atol=1e-12)
    # interface: points of A then their partners on B, at step 0, warped onto the current
    last = len(layers.states) - 1
    itf = meshio.read(tmp_path / "layers" / f"result_interface0_{last:04d}.vtu")
    d, d0 = layers.interface(0, last), layers.interface(0, 0)
    np.testing.assert_array_equal(itf.points, np.concatenate([d0["points_a"].T,
                                                              d0["points_b"].T]))
    np.testing.assert_allclose(itf.points + itf.point_data["displacement"],
                               np.concatenate([d["points_a"].T, d["points_b"].T]),
                               rtol=0, atol=1e-12)
    assert np.abs(itf.point_data["displacement"]).max() > 1e-6  # the layers did move


def test_deformed_points_as_before(roll, layers, tmp_path):
    result, beam = roll
    last = len(result.states) - 1
    sv.write_vtu(result, tmp_path, segments=3, deformed=True)
    line = meshio.read(tmp_path / f"result_strip_{last:04d}.vtu")
    np.testing.assert_array_equal(line.points, result.positions(beam).T)
    np.testing.assert_allclose(line.point_data["displacement"], result.displacements(beam).T)
    solid = meshio.read(tmp_path / f"result_strip_solid_{last:04d}.vtu")
    corners = 0.5 * np.array([[0, -W, -H], [0, W, -H], [0, W, H], [0, -W, H]])
    np.testing.assert_allclose(solid.points.reshape(-1, 4, 3)[::3],
                               _section_points(result, beam, last, corners), atol=1e-12)
    ref = sv.solid_mesh(result, beam, step=0, segments=3)
    np.testing.assert_allclose(solid.points - solid.point_data["displacement"], ref.points,
                               atol=1e-12)
    sv.write_vtu(layers, tmp_path / "layers", solid=False, deformed=True, ribbon=False)
    last = len(layers.states) - 1
    itf = meshio.read(tmp_path / "layers" / f"result_interface0_{last:04d}.vtu")
    np.testing.assert_array_equal(itf.points, layers.interface(0)["points_a"].T)


def test_station_kinematics_match_interior_points():
    from numpy_beam import interior_point_kinematics

    # a helix: initial curvature and chord offsets enter the interior kinematics
    beam = sr.Beam(sr.helix_mesh(0.5, 0.3, 1.5, 6), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.4, 0.3, 1.0])
    model.force(beam, "end", [0.1, -0.2, 0.3])
    with np.errstate(over="ignore"):  # unused closed-form branch of a series in the solver
        result = sr.solve(model)
    assert result.converged
    assert np.abs(beam.geometry.curvature).max() > 0.1
    xi = np.linspace(0, 1, 5)
    p, R = sv._station_kinematics(result, beam, -1, xi)
    s = result.states[-1]
    t = beam.mesh.t
    elems = np.repeat(np.arange(beam.nelems), 3)
    kin = interior_point_kinematics(
        beam.geometry, elems, np.tile(xi[1:-1], beam.nelems), np.zeros((elems.size, 3)),
        s.positions[:, t[0, elems]].T, s.quaternions[:, t[0, elems]].T,
        s.strains[:, elems].T, s.curvatures[:, elems].T)
    inner = np.ones(p.shape[0], dtype=bool)
    inner[::4] = False
    np.testing.assert_allclose(p[inner], kin["p"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(R[inner], kin["Rx"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(p[::4], result.positions(beam).T, rtol=0, atol=1e-15)


# --- field data, timesteps, names -------------------------------------------------


def test_field_data_read_back(layers, tmp_path):
    pv = pytest.importorskip("pyvista")
    result = layers
    n = len(result.states)
    imposed = np.linspace(0.0, 0.3, n)
    sv.write_vtu(result, tmp_path, field_data={"imposed_displacement": imposed,
                                               "force": -np.arange(n) * 1.5, "run": 7})
    for s in range(n):
        for f in (f"result_top_{s:04d}.vtu", f"result_bottom_solid_{s:04d}.vtu",
                  f"result_interface0_{s:04d}.vtu"):
            for fd in (meshio.read(tmp_path / f).field_data, pv.read(tmp_path / f).field_data):
                assert set(fd.keys()) == {"step", "load_factor", "imposed_displacement",
                                          "force", "run"}
                assert int(fd["step"][0]) == s and np.asarray(fd["step"]).dtype.kind == "i"
                assert float(fd["load_factor"][0]) == result.load_factors[s]
                assert float(fd["imposed_displacement"][0]) == imposed[s]
                assert float(fd["force"][0]) == -1.5 * s
                assert int(fd["run"][0]) == 7
    with pytest.raises(ValueError, match="one value per stored step"):
        sv.write_vtu(result, tmp_path / "bad", field_data={"force": [1.0, 2.0, 3.0, 4.0]})
    with pytest.raises(ValueError, match="written anyway"):
        sv.write_vtu(result, tmp_path / "bad", field_data={"step": 1.0})
    with pytest.raises(ValueError, match="must be a number"):
        sv.VtkSeries(result.model, tmp_path / "bad").write_step(
            result, 0, field_data={"label": "x"})
    # the in-memory meshes carry step and load factor too
    mesh = sv.centerline_mesh(result, result.model.beams[0], step=1)
    assert mesh.field_data["step"][0] == 1
    assert mesh.field_data["load_factor"][0] == result.load_factors[1]


@pytest.fixture(scope="module")
def unloading():
    """A roll-up loaded to 1 then unloaded to 0.5: the load factors go down."""
    sec = sr.Section.rectangle(W, H, E=1e5, nu=0.3)
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sec, name="strip")
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0, 0, np.pi * sec.EI3])
    result = sr.solve(model, load_factors=[1.0, 0.5])
    assert result.converged and np.any(np.diff(result.load_factors) < 0)
    return result


def test_timesteps_increase_when_unloading(unloading, tmp_path):
    pv = pytest.importorskip("pyvista")
    result = unloading
    n = len(result.states)
    for time in ("step", "auto"):
        sv.write_vtu(result, tmp_path / time, time=time)
        for kind in ("centerline", "solid"):
            times = [e[0] for e in _pvd(tmp_path / time / f"result_{kind}.pvd")]
            assert times == list(range(n))
        reader = pv.get_reader(tmp_path / time / "result_solid.pvd")
        np.testing.assert_allclose(reader.time_values, np.arange(n))
    # the load factor is data: it goes down in the files
    lfs = [float(meshio.read(tmp_path / "step" / f"result_strip_{s:04d}.vtu")
                 .field_data["load_factor"][0]) for s in range(n)]
    np.testing.assert_array_equal(lfs, result.load_factors)
    k = int(np.flatnonzero(np.diff(result.load_factors) <= 0)[0])
    with pytest.raises(ValueError, match=rf"do not increase \(step {k}: .*step {k + 1}:"):
        sv.write_vtu(result, tmp_path / "lf", time="load_factor")
    assert not list((tmp_path / "lf").glob("*"))  # refused before writing anything
    # a caller's times: per written step or per stored step; they must increase
    sv.write_vtu(result, tmp_path / "own", steps=[0, -1], time=[0.0, 2.5])
    assert [e[0] for e in _pvd(tmp_path / "own" / "result_centerline.pvd")] == [0.0, 2.5]
    sv.write_vtu(result, tmp_path / "own", time=np.arange(n) ** 2.0)
    assert [e[0] for e in _pvd(tmp_path / "own" / "result_centerline.pvd")] == [
        float(s * s) for s in range(n)]
    bad = np.arange(n, dtype=float)
    bad[2] = bad[1]
    with pytest.raises(ValueError, match=r"step 1: 1\.0, step 2: 1\.0"):
        sv.write_vtu(result, tmp_path / "own2", time=bad)
    # streaming: a time that does not fit between the neighbours is refused
    series = sv.VtkSeries(result.model, tmp_path / "series", solid=False)
    series.write_step(result, 0, time=0.0)
    series.write_step(result, 2, time=1.0)
    with pytest.raises(ValueError, match="step 1 has timestep 1.5, the later step 2"):
        series.write_step(result, 1, time=1.5)
    with pytest.raises(ValueError, match="step 2 has timestep -1.0, the earlier step 0"):
        series.write_step(result, 2, time=-1.0)  # rewriting a step checks its time too
    assert not (tmp_path / "series" / "result_strip_0001.vtu").exists()
    series.write_step(result, 1, time=0.5)
    assert [e[0] for e in _pvd(series.collection())] == [0.0, 0.5, 1.0]


def test_names_from_model(tmp_path):
    EA, EI, big = 1e4, 1.0, 1e9
    sec = sr.Section(EA, big, big, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, 0.1], [1, 0, 0.1], 4), sec, name="top")
    bot = sr.Beam(sr.line_mesh([0, 0, -0.1], [1, 0, -0.1], 4), sec, name="Top solid")
    model = sr.Model([top, bot])
    model.clamp(bot, "start")
    model.clamp(top, "start")
    law = Linear([1e3, big, big])
    names = ["adhesive", "adhesive", None, "top", "solid", "glue / 2!"]
    for name in names:
        model.interface(top, bot, law, name=name)
    model.force(top, "end", [0.01, 0, 0])
    result = sr.solve(model)
    series = sv.VtkSeries(model, tmp_path)
    written = series.write_step(result, 1)
    layers, itfs = sv._output_names(model)
    # "Top solid" would write Top_solid_0001.vtu, the solid of "top" (ignoring case)
    assert layers == ["top", "Top_solid_1"]
    assert itfs == ["adhesive", "adhesive_1", "interface2", "top_3", "solid_4", "glue_2"]
    assert [f.name for f in written] == [
        "result_top_0001.vtu", "result_top_solid_0001.vtu", "result_Top_solid_1_0001.vtu",
        "result_Top_solid_1_solid_0001.vtu", *(f"result_{n}_0001.vtu" for n in itfs)]
    pvds = sorted(p.name for p in tmp_path.glob("*.pvd"))
    assert pvds == sorted(["result_centerline.pvd", "result_solid.pvd",
                           *(f"result_{n}.pvd" for n in itfs)])
    assert len({f.name.casefold() for f in series.files}) == len(series.files) == 4 + 6 + 8
    assert _pvd(tmp_path / "result_adhesive_1.pvd") == [(1.0, 0, "result_adhesive_1_0001.vtu")]


def test_shear_test_interface_named(tmp_path):
    from skfem_reissner.apps.shear_test import ShearTest, build_shear_test

    model = build_shear_test(ShearTest(nelems=4))[0]
    assert model.interfaces[0].name == "adhesive"
    result = sr.solve(model, steps=1)
    sv.write_vtu(result, tmp_path, prefix="shear")
    assert (tmp_path / "shear_adhesive.pvd").is_file()
    assert (tmp_path / "shear_adhesive_0001.vtu").is_file()
    assert not list(tmp_path.glob("*interface*"))


# --- reading back -------------------------------------------------------------------


def _same_as_meshes(grid, ref, cell_types):
    """A grid read back (meshio or pyvista) has exactly the arrays of ``ref``."""
    assert set(grid.field_data.keys()) == set(ref.field_data) == {"step", "load_factor"}
    for k, v in ref.field_data.items():
        np.testing.assert_array_equal(np.ravel(grid.field_data[k]), v)
    if isinstance(grid, meshio.Mesh):
        np.testing.assert_array_equal(grid.points, ref.points)
        assert [c.type for c in grid.cells] == [c.type for c in ref.cells]
        for c, r in zip(grid.cells, ref.cells):
            np.testing.assert_array_equal(c.data, r.data)
        assert set(grid.point_data) == set(ref.point_data)
        for k, v in ref.point_data.items():
            np.testing.assert_array_equal(grid.point_data[k], v)
        assert set(grid.cell_data) == set(ref.cell_data)
        for k, v in ref.cell_data.items():
            for a, b in zip(grid.cell_data[k], v):
                np.testing.assert_array_equal(a, b)
        return
    np.testing.assert_array_equal(grid.points, ref.points)
    assert set(grid.point_data.keys()) == set(ref.point_data)
    for k, v in ref.point_data.items():
        np.testing.assert_array_equal(grid.point_data[k], v)
    assert set(grid.cell_data.keys()) == set(ref.cell_data)
    for k, v in ref.cell_data.items():
        np.testing.assert_array_equal(grid.cell_data[k], np.concatenate(v))
    conn = np.concatenate([c.data.ravel() for c in ref.cells])
    np.testing.assert_array_equal(grid.cell_connectivity, conn)
    assert grid.n_cells == sum(len(c.data) for c in ref.cells)
    assert set(np.unique(grid.celltypes)) == set(cell_types)


def test_read_back_same_as_meshes(roll, layers, tmp_path):
    pv = pytest.importorskip("pyvista")
    result, beam = roll
    s = 1
    sv.write_vtu(result, tmp_path / "roll", steps=[s], segments=3, circle_points=8)
    res, layer = layers, layers.model.beams[1]
    sv.write_vtu(res, tmp_path / "layers", steps=[s], segments=3, circle_points=8)
    tube_res, tube = _roll(sr.Section.tube(0.03, 0.02, E=1e5, nu=0.3), steps=1)
    sv.write_vtu(tube_res, tmp_path / "tube", segments=2, circle_points=8)
    cases = [
        (tmp_path / "roll" / f"result_strip_{s:04d}.vtu",
         sv.centerline_mesh(result, beam, s), [3]),
        (tmp_path / "roll" / f"result_strip_solid_{s:04d}.vtu",
         sv.solid_mesh(result, beam, s, segments=3, circle_points=8), [12]),
        (tmp_path / "layers" / f"result_bottom_solid_{s:04d}.vtu",
         sv.solid_mesh(res, layer, s, segments=3), [12]),
        (tmp_path / "layers" / f"result_interface0_{s:04d}.vtu",
         sv.interface_mesh(res, 0, s, ribbon=True), [1, 9]),
        (tmp_path / "tube" / "result_strip_solid_0001.vtu",
         sv.solid_mesh(tube_res, tube, 1, segments=2, circle_points=8), [12]),
    ]
    for path, ref, types in cases:
        _same_as_meshes(meshio.read(path), ref, types)
        grid = pv.read(path)
        _same_as_meshes(grid, ref, types)
        if 12 in types:
            assert np.all(grid.compute_cell_sizes()["Volume"] > 0)


# --- streaming and atomic writing ---------------------------------------------------


def _listed_files_complete(folder):
    """Every file of every .pvd in ``folder`` exists and reads."""
    listed = []
    for pvd in folder.glob("*.pvd"):
        for _, _, f in _pvd(pvd):
            meshio.read(folder / f)
            listed.append(f)
    return listed


def test_series_step_twice_no_duplicates(roll, tmp_path):
    result = roll[0]
    series = sv.VtkSeries(result.model, tmp_path, prefix="r", segments=2)
    first = series.write_step(result, 0)
    assert [f.name for f in first] == ["r_strip_0000.vtu", "r_strip_solid_0000.vtu"]
    series.write_step(result, -1)
    series.write_step(result, -1, field_data={"again": 1.0})
    series.write_step(result, 0)
    last = len(result.states) - 1
    for kind in ("centerline", "solid"):
        entries = _pvd(tmp_path / f"r_{kind}.pvd")
        assert [e[0] for e in entries] == [0.0, float(last)]
        assert len({e[2] for e in entries}) == 2
    assert series.steps == [0, last]
    names = [f.name for f in series.files]
    assert len(names) == len(set(names)) == 6
    assert set(names) == {p.name for p in tmp_path.iterdir()}
    fd = meshio.read(tmp_path / f"r_strip_{last:04d}.vtu").field_data
    assert fd["again"][0] == 1.0
    # a result of another model is refused
    other = _roll(steps=1)[0]
    with pytest.raises(ValueError, match="not a result of this model"):
        series.write_step(other, 0)


def test_atomic_write_failure_mid_file(roll, tmp_path, monkeypatch):
    result = roll[0]
    series = sv.VtkSeries(result.model, tmp_path, segments=2)
    series.write_step(result, 0)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    calls = {"n": 0}
    real = sv._write_chunk

    def failing(fh, chunk):
        calls["n"] += 1
        if calls["n"] == 60:  # inside the second file of the step (the solid)
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fh, chunk)

    monkeypatch.setattr(sv, "_write_chunk", failing)
    target = tmp_path / "result_strip_solid_0001.vtu"
    with pytest.raises(OSError) as info:
        series.write_step(result, 1)
    assert info.value.filename == str(target)
    assert info.value.errno == errno.ENOSPC
    assert not target.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".") or "tmp" in p.name]
    # the centerline of step 1 is complete (written before); the collections are unchanged
    assert (tmp_path / "result_strip_0001.vtu").is_file()
    for name, data in before.items():
        assert (tmp_path / name).read_bytes() == data
    assert sorted(_listed_files_complete(tmp_path)) == ["result_strip_0000.vtu",
                                                        "result_strip_solid_0000.vtu"]
    # overwriting an existing file that fails leaves the old file intact
    calls["n"] = 0
    with pytest.raises(OSError):
        series.write_step(result, 0)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()
            if p.name in before} == before
    # a failing .pvd leaves the previous collection
    monkeypatch.setattr(sv, "_write_chunk", real)
    series.write_step(result, 1)
    pvd = tmp_path / "result_centerline.pvd"
    old = pvd.read_bytes()
    monkeypatch.setattr(sv, "_write_chunk", lambda fh, c: (_ for _ in ()).throw(
        OSError(errno.EIO, "I/O error")))
    with pytest.raises(OSError) as info:
        series.write_collections()
    assert info.value.filename == str(pvd)
    assert pvd.read_bytes() == old
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    monkeypatch.setattr(sv, "_write_chunk", real)
    assert len(_listed_files_complete(tmp_path)) == 4


@pytest.mark.parametrize("how", ["chmod", "refused open"])
def test_atomic_write_read_only_folder(roll, tmp_path, monkeypatch, how):
    result = roll[0]
    series = sv.VtkSeries(result.model, tmp_path, solid=False)
    series.write_step(result, 0)
    if how == "chmod":
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            pytest.skip("root writes into read-only folders")
        tmp_path.chmod(0o555)
    else:  # as a read-only folder looks to the writer: no new file can be made in it
        real_open = os.open

        def refuse(path, *args, **kw):
            if str(path).startswith(str(tmp_path)):
                raise PermissionError(errno.EACCES, "Permission denied", str(path))
            return real_open(path, *args, **kw)

        monkeypatch.setattr(sv.os, "open", refuse)
    try:
        with pytest.raises(PermissionError) as info:
            series.write_step(result, 1)
        assert info.value.filename == str(tmp_path / "result_strip_0001.vtu")
        assert "Permission denied" in str(info.value)
    finally:
        tmp_path.chmod(0o755)
        monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result_centerline.pvd",
                                                         "result_strip_0000.vtu"]
    assert _listed_files_complete(tmp_path) == ["result_strip_0000.vtu"]


def test_write_vtu_interrupted_leaves_complete_series(roll, tmp_path, monkeypatch):
    result = roll[0]
    assert len(result.states) == 3
    real = sv._atomic_write
    vtus = []

    def interrupted(path, chunks):
        if path.suffix == ".vtu":
            vtus.append(path)
            if len(vtus) == 3:  # Ctrl-C in the middle of the third file

                def cut(chunks):
                    it = iter(chunks)
                    yield next(it)
                    raise KeyboardInterrupt

                chunks = cut(chunks)
        real(path, chunks)

    monkeypatch.setattr(sv, "_atomic_write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sv.write_vtu(result, tmp_path, solid=False)
    monkeypatch.setattr(sv, "_atomic_write", real)
    # the collections were written after the first and the second step
    assert sorted(_listed_files_complete(tmp_path)) == ["result_strip_0000.vtu",
                                                        "result_strip_0001.vtu"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "result_centerline.pvd", "result_strip_0000.vtu", "result_strip_0001.vtu"]


def test_write_vtu_reports_its_progress(roll, tmp_path):
    result, _ = roll
    calls = []
    progress = type("P", (), {"writing": lambda self, done, total: calls.append((done, total))})
    sv.write_vtu(result, tmp_path, steps=[0, 2], progress=progress())
    assert calls == [(1, 2), (2, 2)]
