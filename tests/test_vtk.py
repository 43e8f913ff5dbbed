"""ParaView output: meshes, .vtu files and .pvd series (skfem_reissner.vtk)."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import meshio
import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner import rotations as rot
from skfem_reissner import vtk as sv
from skfem_reissner.laws import Linear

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
    return sr.solve(model, steps=steps, kernel="numpy", **kw), beam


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
    return sr.solve(model, steps=2, kernel="numpy")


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
    result = sr.solve(model, kernel="numpy")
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
