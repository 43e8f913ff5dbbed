"""Scene files: running them and the errors of bad scenes."""

import csv
from pathlib import Path

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.scene import SceneError, load_scene, run_scene

EXAMPLES = Path(__file__).parent.parent / "examples"

BASE = """
[output]
folder = "out"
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


def _write(tmp_path, lower='line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 20 }',
           region='"bonded"', cutoff="0.01", vtk="false", extra=""):
    text = BASE.format(lower=lower, region=region, cutoff=cutoff, vtk=vtk) + extra
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


def _lower_msh(tmp_path):
    mesh = sr.line_mesh([0, 0, 0], [1, 0, 0], 20)
    x = mesh.p[0, mesh.t].mean(axis=0)
    mesh = mesh.with_subdomains({"bonded": np.flatnonzero(x < 0.7),
                                 "delaminated": np.flatnonzero(x >= 0.7)})
    sr.save_mesh(mesh, tmp_path / "lower.msh")
    return 'mesh = { file = "lower.msh" }'


def test_mesh_driven_scene_runs_and_writes(tmp_path):
    lower = _lower_msh(tmp_path)
    result, files = run_scene(_write(tmp_path, lower=lower, vtk="true"))
    assert result.converged
    rows = list(csv.reader(files["steps"].open()))
    assert rows[0][:3] == ["step", "load_factor", "iterations"] and len(rows) == 3
    assert list(Path(files["vtk"]).glob("*.pvd"))
    # a delaminated bond is softer than the fully bonded one
    bonded, _ = run_scene(_write(tmp_path, lower=lower, region='["bonded", "delaminated"]'))
    up = result.model.beams[1]
    assert (-result.displacements(up)[2, -1]) > (-bonded.displacements(bonded.model.beams[1])[2, -1])


def test_shear_test_scene_example(tmp_path):
    scene = load_scene(EXAMPLES / "shear_test.toml")
    assert [b.name for b in scene.model.beams] == ["lower", "upper"]
    assert len(scene.model.interfaces) == 1


@pytest.mark.parametrize("kind, edit, match", [
    ("unknown key", {"extra": "\n[[loads]]\nlayer = \"upper\"\nat = \"end\"\nforse = [1, 0, 0]\n"},
     r"loads\[1\]\.forse: unknown key"),
    ("wrong type", {"cutoff": '"far"'}, r"interfaces\[0\]\.cutoff: must be a number"),
    ("missing mesh file", {"lower": 'mesh = { file = "nowhere.msh" }'},
     r"layers\[0\]\.mesh\.file: mesh file .*nowhere.msh not found"),
    ("group not found", {"lower": None, "region": '"bonded"',
                         "extra_lower": 'mesh = { file = "lower.msh", group = "plates" }'},
     r"layers\[0\]\.mesh\.group: .*plates"),
    ("never within reach", {"cutoff": "1e-6", "lower":
                            'line = { start = [0, 1, 0], end = [1, 1, 0], nelems = 20 }',
                            "region": "[[0.0, 1.0]]"},
     r"interfaces: .*within the cutoff"),
    ("unknown tag", {"region": '"glued"'}, r"interfaces\[0\]: .*glued"),
])
def test_bad_scenes_name_file_and_key(tmp_path, kind, edit, match):
    lower = _lower_msh(tmp_path)
    args = {"lower": lower, "region": '"bonded"', "cutoff": "0.01", "extra": ""}
    for k, v in edit.items():
        if k == "extra_lower":
            args["lower"] = v
        elif v is not None:
            args[k] = v
    path = _write(tmp_path, **args)
    with pytest.raises(SceneError, match=match) as err:
        load_scene(path)
    assert str(path) in str(err.value)


def test_scene_errors_for_missing_file_and_mechanism(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "none.toml")
    path = _write(tmp_path, region="[[0.0, 1.0]]", extra="")
    text = path.read_text().replace('type = "clamp"', 'type = "pin"', 1)
    text = text.replace('at = "start"\ntype = "clamp"', 'at = "start"\ntype = "pin"')
    path.write_text(text)
    with pytest.raises(SceneError, match="supports: .*rigid-body modes"):
        load_scene(path)


def test_mesh_driven_shear_scene_equals_generated_geometry(tmp_path):
    import runpy
    import shutil

    for name in ("shear_test.toml", "shear_test_mesh.toml"):
        text = (EXAMPLES / name).read_text()
        (tmp_path / name).write_text(text.replace('folder = "../out/', 'folder = "out/'))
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
        result, files = run_scene(tmp_path / name)
        assert result.converged
        rows = list(csv.DictReader(files["steps"].open()))
        out[name] = np.array([float(r["lower@0:F1"]) for r in rows])
    a, b = out.values()
    assert a.shape == b.shape and np.abs(a - b).max() < 1e-8 * np.abs(a).max()
