"""Scene files: loading, overrides, outputs, recorders and the curve."""

import os
from pathlib import Path

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.math import rotations as rot
from skfem_reissner.post.recorders import (
    CurveRecorder,
    ElementRecorder,
    InterfaceRecorder,
    NodeRecorder,
    ReactionRecorder,
    StepsRecorder,
    plot_curve,
)
from skfem_reissner.scene import SceneError, apply_overrides, load_scene

EXAMPLES = next(p for p in (Path(sr.__file__).parent / "examples",
                            Path(__file__).parent.parent / "examples")
                if (p / "shear_test.toml").exists())

BASE = """
[output]
folder = "{folder}"
vtk = {vtk}

[sections.s]
kind = "stiffness"
EA = 1e4
GA2 = 1e9
GA3 = 1e9
GJ = 1.0
EI2 = 1.0
EI3 = 1.0

[[layers]]
name = "lower"
section = "s"
{lower}

[[layers]]
name = "upper"
section = "s"
line = {{ start = [0, 0, 0.0346410162], end = [1, 0, 0.0346410162], nelems = 20 }}

[[supports]]
layer = "lower"
at = "start"
type = "clamp"

[[supports]]
layer = "upper"
at = "start"
type = "clamp"

[[loads]]
layer = "upper"
at = "end"
force = [0, 0, -1e-6]

[[interfaces]]
a = "lower"
b = "upper"
law = {{ kind = "linear", k = [1e5, 1e9, 1e9] }}
offset_a = [0, 0, 0.0173205081]
offset_b = [0, 0, -0.0173205081]
region = {region}
cutoff = {cutoff}
"""

CANTILEVER = """
[solver]
steps = 2

[output]
folder = "{folder}"

[sections.s]
kind = "stiffness"
EA = 1e6
GA2 = 1e6
GA3 = 1e6
GJ = 1.0
EI2 = 1.0
EI3 = 1.0

[[layers]]
name = "beam"
section = "s"
line = {{ start = [0, 0, 0], end = [1, 0, 0], nelems = 8 }}

[[supports]]
layer = "beam"
at = "start"
type = "clamp"

[[loads]]
layer = "beam"
at = "end"
force = [0, {fy}, 0]
moment = [0, 0, {mz}]
{extra}
"""


def _write(tmp_path, lower='line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 20 }',
           region='"bonded"', cutoff="0.01", vtk="false", extra="", name="scene.toml"):
    text = BASE.format(lower=lower, region=region, cutoff=cutoff, vtk=vtk,
                       folder=(tmp_path / "out").as_posix()) + extra
    path = tmp_path / name
    path.write_text(text)
    return path


def _cantilever(tmp_path, fy=1e-3, mz=0.0, extra="", name="cantilever.toml"):
    path = tmp_path / name
    path.write_text(CANTILEVER.format(folder=(tmp_path / "out").as_posix(), fy=fy, mz=mz,
                                      extra=extra))
    return path


def _solve(scene):
    """Solve a scene as its solver table says."""
    fn = sr.solve if scene.method == "newton" else sr.solve_path
    return fn(scene.model, **scene.solver_options)


def _lower_msh(tmp_path):
    mesh = sr.line_mesh([0, 0, 0], [1, 0, 0], 20)
    x = mesh.p[0, mesh.t].mean(axis=0)
    mesh = mesh.with_subdomains({"bonded": np.flatnonzero(x < 0.7),
                                 "delaminated": np.flatnonzero(x >= 0.7)})
    sr.save_mesh(mesh, tmp_path / "lower.msh")
    return 'mesh = { file = "lower.msh" }'


def test_mesh_driven_scene_solves_and_a_delamination_softens(tmp_path):
    lower = _lower_msh(tmp_path)
    scene = load_scene(_write(tmp_path, lower=lower, vtk="true"))
    assert scene.vtk and scene.folder == tmp_path / "out"
    result = _solve(scene)
    assert result.converged
    steps = scene.recorders[0]
    assert isinstance(steps, StepsRecorder) and steps.name == "steps"
    assert steps.header()[:3] == ["step", "load_factor", "iterations"]
    assert len(steps.row(result, 1)) == len(steps.header())
    # a delaminated bond is softer than the fully bonded one
    bonded = load_scene(_write(tmp_path, lower=lower, region='["bonded", "delaminated"]',
                               name="bonded.toml"))
    rb = _solve(bonded)
    up = result.model.beams[1]
    assert (-result.displacements(up)[2, -1]) > (-rb.displacements(rb.model.beams[1])[2, -1])


def test_shear_test_scene_example():
    scene = load_scene(EXAMPLES / "shear_test.toml")
    assert [b.name for b in scene.model.beams] == ["lower", "upper"]
    assert len(scene.model.interfaces) == 1
    assert scene.method == "arc-length"
    assert scene.solver_options == {"initial_increment": 0.01, "max_arc_length": 2.0}
    # the only prescribed support: the upper layer's end, pulled along x
    curve = scene.curve
    assert isinstance(curve, CurveRecorder)
    assert curve.beam is scene.beams["upper"] and curve.node == scene.beams["upper"].nnodes - 1
    assert curve.component == 0 and curve.sign == 1 and curve.name == "curve"


def test_shear_test_curve_is_positive_in_tension():
    scene = load_scene(EXAMPLES / "shear_test.toml",
                       ["solver.max_steps=4", "layers.0.line.nelems=16",
                        "layers.1.line.nelems=16"])
    result = _solve(scene)
    assert len(result.load_factors) == 5
    rows = np.array([scene.curve.values(result, i) for i in range(5)])
    assert rows[0].tolist() == [0.0, 0.0]
    assert np.all(np.diff(rows[:, 0]) > 0) and np.all(rows[1:, 1] > 0)
    upper = scene.beams["upper"]
    for i in range(5):
        assert rows[i, 0] == result.displacements(upper, i)[0, -1]
        assert rows[i, 1] == result.reaction(upper, "end", i)[0]


def test_scene_paths_and_output_defaults(tmp_path):
    path = _cantilever(tmp_path)
    path.write_text(path.read_text().replace(f'folder = "{(tmp_path / "out").as_posix()}"', ""))
    scene = load_scene(path)
    # relative folders are taken from the working directory, not from the scene file
    assert Path(os.getcwd()) != tmp_path
    assert scene.folder == Path(os.getcwd()) / "out" / "cantilever"
    assert scene.vtk is True and scene.vtk_every == 1 and scene.vtk_steps == "all"
    assert scene.deformed is False and scene.checkpoint_every == 10
    assert scene.curve is None  # no prescribed displacement
    rel = load_scene(path, ["output.folder=res", "output.every=3", "output.deformed=true",
                            "output.checkpoint_every=4"])
    assert rel.folder == Path(os.getcwd()) / "res"
    assert (rel.vtk_every, rel.deformed, rel.checkpoint_every) == (3, True, 4)
    assert [k for k in range(8) if rel.writes_vtk(k, last=k == 7)] == [0, 3, 6, 7]
    listed = load_scene(path, ["output.steps=[4, 0, 2]"])
    assert listed.vtk_steps == (0, 2, 4)
    assert [k for k in range(6) if listed.writes_vtk(k, last=k == 5)] == [0, 2, 4]
    last = load_scene(path, ['output.steps="last"'])
    assert [k for k in range(6) if last.writes_vtk(k, last=k == 5)] == [5]
    off = load_scene(path, ["output.vtk=false"])
    assert off.vtk is False and not any(off.writes_vtk(k, True) for k in range(3))
    absolute = load_scene(path, [f'output.folder="{(tmp_path / "abs").as_posix()}"'])
    assert absolute.folder == tmp_path / "abs"


def test_solver_options_reflect_the_solver_table(tmp_path):
    path = _cantilever(tmp_path)
    assert load_scene(path).solver_options == {"steps": 2}
    scene = load_scene(path, ["solver.steps=5", "solver.max_iterations=30",
                              "solver.max_steps=40"])
    assert scene.method == "newton"
    assert scene.solver_options == {"steps": 5, "max_iterations": 30, "max_steps": 40}
    with pytest.raises(SceneError, match=r"solver\.steps: not a key of method"):
        load_scene(path, ['solver.method="arc-length"'])
    text = path.read_text().replace("steps = 2", "")
    path.write_text(text)
    arc = load_scene(path, ['solver.method="arc-length"', "solver.initial_increment=0.1",
                            "solver.max_arc_length=3", "solver.max_steps=7",
                            'solver.constraint="normal-plane"', "solver.max_load_factor=2",
                            "solver.max_iterations=12"])
    opts = arc.solver_options
    assert opts == {"initial_increment": 0.1, "max_arc_length": 3.0, "max_steps": 7,
                    "constraint": "normal-plane", "max_load_factor": 2.0,
                    "max_iterations": 12}
    assert all(type(opts[k]) is float for k in ("initial_increment", "max_arc_length"))
    result = _solve(arc)  # 7 steps of at most 0.3 do not reach the load factor 2
    assert not result.converged and len(result.load_factors) == 8
    assert result.load_factors[1] == pytest.approx(0.1)
    longer = _solve(load_scene(path, arc.overrides + ("solver.max_steps=100",)))
    assert longer.converged and longer.load_factors[-1] == pytest.approx(2.0)


def test_overrides_change_the_model(tmp_path):
    path = _write(tmp_path, region="[[0.0, 1.0]]")
    scene = load_scene(path)
    assert scene.model.beams[0].nelems == 20
    assert scene.model.interfaces[0].law.k == (1e5, 1e9, 1e9)
    changed = load_scene(path, ["layers.0.line.nelems=8", "interfaces.0.law.k=2e5"])
    assert changed.model.beams[0].nelems == 8 and changed.model.beams[1].nelems == 20
    assert changed.model.interfaces[0].law.k == (2e5, 2e5, 2e5)
    assert changed.overrides == ("layers.0.line.nelems=8", "interfaces.0.law.k=2e5")
    # the canonical text follows the data: equal for equal scenes, different after a change
    assert load_scene(path).text == scene.text != changed.text
    assert load_scene(path, ["layers.0.line.nelems=20"]).text == scene.text
    tanh = load_scene(path, ['interfaces.0.law={kind = "tanh", k = 3.0, d0 = 0.1, w = 0.01}'])
    law = tanh.model.interfaces[0].law
    assert isinstance(law, sr.laws.TanhAdhesive) and (law.k, law.d0) == ((3.0,) * 3, 0.1)


def test_apply_overrides_edits_a_copy():
    data = {"layers": [{"line": {"nelems": 4}}], "solver": {"steps": 1}}
    out = apply_overrides(data, ["layers.0.line.nelems=6", "solver.steps=3",
                                 "output.every=5", 'output.folder=my results',
                                 "layers.0.reference=[0, 0, 1]", "layers.0.name=top"],
                          Path("s.toml"))
    assert data == {"layers": [{"line": {"nelems": 4}}], "solver": {"steps": 1}}
    assert out["layers"][0]["line"]["nelems"] == 6 and out["solver"]["steps"] == 3
    assert out["output"] == {"every": 5, "folder": "my results"}
    assert out["layers"][0]["reference"] == [0, 0, 1] and out["layers"][0]["name"] == "top"
    assert apply_overrides(data, ["x.y=ture"], Path("s.toml"))["x"] == {"y": "ture"}
    with pytest.raises(SceneError, match=r"^s\.toml: --set layers\.3\.name=a: index 3"):
        apply_overrides(data, ["layers.3.name=a"], Path("s.toml"))


def test_node_element_and_reaction_recorders_give_the_result(tmp_path):
    extra = """
[[recorders]]
name = "tip"
kind = "node"
layer = "beam"
at = ["end", 4]
quantity = "displacement"

[[recorders]]
kind = "node"
layer = "beam"
at = -1
quantity = "rotation"
components = [3]

[[recorders]]
kind = "node"
layer = "beam"
at = "all"
quantity = "position"
components = 2

[[recorders]]
kind = "element"
layer = "beam"
at = [0, -1]
quantity = "moment"

[[recorders]]
kind = "element"
layer = "beam"
at = "all"
quantity = "curvature"
components = [3, 2]

[[recorders]]
kind = "reaction"
layer = "beam"
at = "start"

[[recorders]]
name = "root_moment"
kind = "reaction"
layer = "beam"
at = "all"
quantity = "moment"
components = [3]
"""
    scene = load_scene(_cantilever(tmp_path, fy=2e-3, mz=0.3, extra=extra))
    result = _solve(scene)
    assert result.converged
    beam = scene.beams["beam"]
    recs = {r.name: r for r in scene.recorders}
    assert list(recs) == ["steps", "tip", "beam_rotation_8", "beam_position_all",
                          "beam_moment_e0-e7", "beam_curvature_all",
                          "beam_reaction_force_start", "root_moment"]
    for step in range(len(result.load_factors)):
        u = result.displacements(beam, step)
        tip = recs["tip"]
        assert tip.columns()[0] == "beam@end:displacement_global_1"
        assert tip.values(result, step) == [*u[:, -1], *u[:, 4]]
        assert recs["beam_position_all"].values(result, step) == list(
            result.positions(beam, step)[1])
        er = result.element_results(beam, step)
        assert recs["beam_moment_e0-e7"].columns()[3] == "beam@e7:moment_material_1"
        assert recs["beam_moment_e0-e7"].values(result, step) == [
            *er["moment_mid_material"][:, 0], *er["moment_mid_material"][:, 7]]
        curv = recs["beam_curvature_all"].values(result, step)
        assert curv == list(er["curvature_material"][[2, 1]].T.ravel())
        r = result.reaction(beam, "start", step)
        assert recs["beam_reaction_force_start"].values(result, step) == list(r[:3])
        assert recs["root_moment"].values(result, step) == [r[5]]
        assert recs["root_moment"].columns() == ["beam@0:reaction_moment_global_3"]
        # equilibrium: the support holds the end force
        assert r[1] == pytest.approx(-2e-3 * result.load_factors[step], abs=1e-12)
    # the tip rotation about z: the relative rotation of the end frame
    q = result.quaternions(beam)[:, -1]
    q0 = result.quaternions(beam, 0)[:, -1]
    phi = rot.to_rotation_vector(rot.multiply(q, rot.conjugate(q0)), shortest=True)
    rz = recs["beam_rotation_8"].values(result, -1)[0]
    assert rz == phi[2] and rz > 0.3  # more than the moment alone turns it (EI = L = 1)
    assert recs["beam_rotation_8"].columns() == ["beam@8:rotation_global_3"]


def test_pure_bending_rotation_recorder(tmp_path):
    """A tip moment M on a cantilever turns the tip by M L / EI."""
    scene = load_scene(_cantilever(tmp_path, fy=0.0, mz=0.7, extra="""
[[recorders]]
kind = "node"
layer = "beam"
at = "end"
quantity = "rotation"
"""))
    result = _solve(scene)
    values = scene.recorders[1].values(result, -1)
    assert values == pytest.approx([0.0, 0.0, 0.7], abs=1e-9)


@pytest.mark.parametrize("law", ['{ kind = "linear", k = [1e5, 1e9, 1e9] }',
                                 '{ kind = "tanh", k = 1e5, d0 = 1e-9, w = 1e-9 }',
                                 '{ kind = "damage", k = 1e5, d0 = 1e-9, w = 1e-9 }'])
def test_interface_recorders_give_gaps_tractions_and_bond(tmp_path, law):
    extra = """
[[recorders]]
kind = "interface"
quantity = "gap"
at = [0, 5, 11]

[[recorders]]
kind = "interface"
quantity = "traction"
components = [1, 3]
summary = true

[[recorders]]
name = "bond"
kind = "interface"
interface = 0
quantity = "bond"
"""
    path = _write(tmp_path, region="[[0.0, 1.0]]", extra=extra)
    path.write_text(path.read_text().replace(
        'law = { kind = "linear", k = [1e5, 1e9, 1e9] }', f"law = {law}"))
    scene = load_scene(path)
    result = _solve(scene)
    gap_rec, trac_rec, bond_rec = scene.recorders[1:]
    assert gap_rec.name == "interface0_gap" and trac_rec.name == "interface0_traction_summary"
    assert gap_rec.columns()[:4] == ["interface0@p0:gap_global_1", "interface0@p0:gap_global_2",
                                     "interface0@p0:gap_global_3",
                                     "interface0@p5:gap_global_1"]
    assert trac_rec.columns()[:3] == ["interface0:traction_global_1_min",
                                      "interface0:traction_global_1_max",
                                      "interface0:traction_global_1_mean"]
    data = result.interface(0, -1)
    gap, trac = data["gap"], data["traction"]
    assert gap_rec.values(result, -1) == list(gap[:, [0, 5, 11]].T.ravel())
    expect = []
    for c in (0, 2):
        expect += [trac[c].min(), trac[c].max(), trac[c].mean()]
    assert trac_rec.values(result, -1) == pytest.approx(expect, rel=1e-14, abs=0)
    bond = np.array(bond_rec.values(result, -1))
    npoints = gap.shape[1]
    assert bond.shape == (npoints,) and len(bond_rec.columns()) == npoints
    model_law = scene.model.interfaces[0].law
    if "damage" in law:
        assert bond_rec.columns()[0] == "interface0@p0:history"
        assert np.array_equal(bond, data["history"]) and bond.max() > 0
    elif "tanh" in law:
        assert bond_rec.columns()[0] == "interface0@p0:bond_factor"
        assert np.array_equal(bond, model_law.bond_factor(gap.T))
        assert 0 <= bond.min() < bond.max() <= 1  # some points broken, others not
    else:
        assert bond_rec.columns()[0] == "interface0@p0:bond_factor"
        assert np.all(bond == 1.0)


def test_curve_table_and_its_defaults(tmp_path):
    path = _cantilever(tmp_path, fy=0.0, extra="""
[[supports]]
layer = "beam"
at = "end"
type = "prescribe"
displacement = [0.0, -0.02, 0.01]
""")
    scene = load_scene(path)
    curve = scene.curve
    assert (curve.component, curve.sign, curve.node) == (1, -1, 8)  # largest: -0.02 along y
    result = _solve(scene)
    rows = np.array([curve.values(result, k) for k in range(len(result.load_factors))])
    beam = scene.beams["beam"]
    assert rows[-1, 0] == pytest.approx(0.02)
    assert rows[-1, 1] == -result.reaction(beam, "end")[1] and rows[-1, 1] > 0
    chosen = load_scene(path, ["curve.component=3", 'curve.name="pull"',
                               'curve.layer="beam"', "curve.at=8"])
    assert (chosen.curve.component, chosen.curve.sign, chosen.curve.name) == (2, 1, "pull")
    res = _solve(chosen)
    beam = chosen.beams["beam"]
    assert chosen.curve.values(res, -1) == [
        res.displacements(beam)[2, -1], res.reaction(beam, -1)[2]]
    assert load_scene(path, ["curve=false"]).curve is None
    assert load_scene(path, ["curve.name=fd"]).curve.name == "fd"
    # two prescribed supports: no default curve
    two = path.read_text() + '\n[[supports]]\nlayer = "beam"\nat = 4\ntype = "prescribe"\n' \
        "displacement = [0, 0, 0.001]\n"
    path.write_text(two)
    assert load_scene(path).curve is None
    assert load_scene(path, ['curve.layer="beam"', 'curve.at=4']).curve.component == 2


def test_plot_curve_writes_a_png(tmp_path):
    out = plot_curve([0.0, 0.5, 1.0], [0.0, 2.0, 1.0], tmp_path / "c.png", "a curve")
    assert out == tmp_path / "c.png" and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_recorder_classes_refuse_bad_arguments(tmp_path):
    scene = load_scene(_cantilever(tmp_path))
    beam, model = scene.beams["beam"], scene.model
    with pytest.raises(ValueError, match="out of range"):
        NodeRecorder(beam, [9], "displacement")
    with pytest.raises(ValueError, match="quantity"):
        ElementRecorder(beam, [0], "stress")
    with pytest.raises(ValueError, match="no support"):
        ReactionRecorder(model, beam, ["end"], "force")
    with pytest.raises(ValueError, match="components"):
        NodeRecorder(beam, [0], "position", components=[0])
    with pytest.raises(ValueError, match="out of range"):
        InterfaceRecorder(model, 0, "gap", [0])
    with pytest.raises(ValueError, match="sign"):
        CurveRecorder(beam, "end", 1, sign=0)


def test_mesh_driven_shear_scene_equals_generated_geometry(tmp_path):
    import runpy
    import shutil

    for name in ("shear_test.toml", "shear_test_mesh.toml"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    shutil.copytree(EXAMPLES / "meshes", tmp_path / "meshes")
    # the committed .msh files are what the writer script produces
    writer = runpy.run_path(str(EXAMPLES / "meshes" / "write_shear_meshes.py"))
    (tmp_path / "fresh").mkdir()
    for new, old in zip(writer["write"](tmp_path / "fresh"),
                        (tmp_path / "meshes" / "shear_lower.msh",
                         tmp_path / "meshes" / "shear_upper.msh")):
        a, b = sr.load_mesh(new), sr.load_mesh(old)
        assert np.array_equal(a.p, b.p) and set(a.subdomains) == set(b.subdomains)
    out = {}
    for name in ("shear_test.toml", "shear_test_mesh.toml"):
        scene = load_scene(tmp_path / name, ["solver.max_steps=30"])
        result = _solve(scene)
        steps = scene.recorders[0]
        col = steps.columns().index("lower@0:F1")
        out[name] = np.array([steps.values(result, k)[col]
                              for k in range(len(result.load_factors))])
    a, b = out.values()
    assert a.shape == b.shape == (31,) and np.abs(a - b).max() < 1e-8 * np.abs(a).max()


def test_arc_length_scene_takes_distributed_loads(tmp_path):
    # self-weight along the layer plus the tip force, followed by arc length: the
    # path ends where Newton's load control ends (the same equilibrium)
    path = _cantilever(tmp_path, fy=0.5, extra="")
    path.write_text(path.read_text().replace("steps = 2", "") + """
[[loads]]
layer = "beam"
distributed_force = [0, 1.0, 0]
""")
    arc = load_scene(path, ['solver.method="arc-length"', "solver.max_load_factor=1",
                            "solver.initial_increment=0.2"])
    assert len(arc.model.distributed_loads) == 1
    path_result = _solve(arc)
    assert path_result.converged, path_result.message
    assert path_result.load_factors[-1] == pytest.approx(1.0)
    newton = _solve(load_scene(path))
    beam = newton.model.beams[0]
    # both stop at the Newton tolerance on the same 8-element model: 1e-9 of the
    # unit length is well above it and far below the tip deflection (~0.3)
    gap = np.abs(path_result.positions(arc.model.beams[0]) - newton.positions(beam))
    assert gap.max() < 1e-9
    assert np.abs(newton.displacements(beam)[1, -1]) > 0.1
