"""The command line: the demo, scenes, bad invocations (exit 2, one line, no traceback)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import meshio
import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.cli import main
from skfem_reissner.examples import example_path

#: A small scene that solves in a fraction of a second.
CANTILEVER = """
[solver]
method = "newton"
steps = 4

[output]
folder = "out"

[sections.s]
kind = "rectangle"
width = 0.1
height = 0.02
E = 2.1e11
nu = 0.3

[[layers]]
name = "beam"
section = "s"
line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 8 }

[[supports]]
layer = "beam"
at = "start"
type = "clamp"

[[loads]]
layer = "beam"
at = "end"
force = [0, 0, -1000.0]
"""


@pytest.fixture
def scene(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "cantilever.toml"
    path.write_text(CANTILEVER)
    return path


def test_demo_streams_curve_and_series(tmp_path, capsys):
    assert main(["demo", str(tmp_path), "--set", "nelems=24", "--every", "10"]) == 0
    rows = list(csv.DictReader((tmp_path / "curve.csv").open()))
    force = [float(r["force_clamp"]) for r in rows]
    assert max(force) > 0 and abs(force[-1]) < 1e-8 * max(force)
    assert (tmp_path / "curve.png").stat().st_size > 0
    vtus = sorted((tmp_path / "vtk").glob("shear_lower_0*.vtu"))
    last = len(rows) - 1
    assert [int(p.stem[-4:]) for p in vtus] == sorted({*range(0, last + 1, 10), last})
    # FieldData: step, load factor, the imposed displacement and the force of the curve
    mesh = meshio.read(vtus[1])
    row = rows[10]
    assert int(np.ravel(mesh.field_data["step"])[0]) == 10
    assert float(np.ravel(mesh.field_data["force"])[0]) == pytest.approx(
        float(row["force_clamp"]), rel=1e-12)
    assert float(np.ravel(mesh.field_data["imposed_displacement"])[0]) == pytest.approx(
        float(row["imposed_displacement"]), rel=1e-12)
    assert (tmp_path / "vtk" / "shear_adhesive.pvd").exists()  # named after the interface
    out = capsys.readouterr().out
    assert "peak force" in out and "converged" in out


def test_check_validates_and_solves_nothing(scene, capsys):
    assert main(["run", str(scene), "--check"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "ok" in out and "8 elements" in out
    assert not (scene.parent / "out").exists()


def test_run_writes_relative_to_the_working_folder_and_overrides(scene, capsys):
    assert main(["run", str(scene), "--set", "layers.0.line.nelems=4", "-o", "res",
                 "--steps", "last"]) == 0
    rows = list(csv.reader((scene.parent / "res" / "steps.csv").open()))
    assert rows[0][:3] == ["step", "load_factor", "iterations"]
    assert float(rows[-1][1]) == 1.0
    vtus = sorted(p.name for p in (scene.parent / "res" / "vtk").glob("*.vtu"))
    last = len(rows) - 2
    assert vtus == [f"cantilever_beam_{last:04d}.vtu", f"cantilever_beam_solid_{last:04d}.vtu"]
    mesh = meshio.read(scene.parent / "res" / "vtk" / vtus[0])
    assert mesh.points.shape == (5, 3)  # the override gave 4 elements
    # reference points + displacement: the deformed tip bends down (-z) by the load
    tip = mesh.points[-1] + mesh.point_data["displacement"][-1]
    assert mesh.points[-1] == pytest.approx([1, 0, 0]) and tip[2] < -1e-4


def test_version_and_help_without_markup(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and sr.__version__ in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = capsys.readouterr().out
    assert "``" not in text and ":func:" not in text and "--resume" in text


def test_example_copies_a_scene_that_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["example", "--list"]) == 0
    assert "shear_test" in capsys.readouterr().out.split()
    assert main(["example", "shear_test_mesh", "here"]) == 0
    assert (tmp_path / "here" / "shear_test_mesh.toml").exists()
    assert main(["run", "here/shear_test_mesh.toml", "--check"]) == 0
    assert main(["example", "shear_test_mesh", "here"]) == 2  # nothing overwritten
    assert "exists" in capsys.readouterr().err


def _scene_variant(old: str, new: str) -> str:
    assert old in CANTILEVER
    return CANTILEVER.replace(old, new)


#: (arguments after the program name, scene text or None, what the message must name)
BAD = [
    (["demo", "D", "--set", "size=3"], None, "unknown parameter 'size'"),
    (["demo", "D", "--set", "nelems=many"], None, "nelems needs an integer"),
    (["demo", "D", "--set", "nelems=2.5"], None, "nelems needs an integer"),
    (["demo", "D", "--set", "irreversible=ture"], None, "true or false"),
    (["demo", "D", "--set", "irreversible=1"], None, "true or false"),
    (["demo", "D", "--set", "irreversible=no"], None, "true or false"),
    (["demo", "D", "--set", "overlap=500"], None, "overlap"),
    (["demo", "D", "--set", "k=-1"], None, "k must be"),
    (["demo", "D", "--set", "nu=0.5"], None, "nu must"),
    (["demo", "D", "--set", "nelems"], None, "NAME=VALUE"),
    (["demo", "D", "--every", "0"], None, "--every"),
    (["demo", "D", "--every", "two"], None, "--every"),
    (["demo", "D", "--steps", "x"], None, "--steps"),
    (["demo", "D", "--steps", "-1,2"], None, "--steps"),
    (["demo", "F/D"], None, "regular file"),
    (["demo", "D", "--bogus"], None, "unrecognized arguments"),
    (["demo", "D", "--resume"], None, "no checkpoint"),
    (["bogus"], None, "invalid choice"),
    ([], None, "required"),
    (["run"], None, "required: scene"),
    (["run", "missing.toml"], None, "missing.toml: scene file not found"),
    (["run", "S", "--set", "solver.steps"], CANTILEVER, "--set solver.steps"),
    (["run", "S", "--set", "solver.bad=1"], CANTILEVER, "solver.bad"),
    (["run", "S", "--set", "solver.steps=2.5"], CANTILEVER, "solver.steps"),
    (["run", "S", "--set", "solver.steps=true"], CANTILEVER, "solver.steps"),
    (["run", "S", "--set", "solver.method=arc"], CANTILEVER, "solver.method"),
    (["run", "S", "--set", "interfaces.5.law.k=1"], CANTILEVER, "interfaces"),
    (["run", "S", "--set", "layers.3.name=x"], CANTILEVER, "layers"),
    (["run", "S", "--set", "layers.0.line.nelems=2.5"], CANTILEVER, "nelems"),
    (["run", "S", "--set", "supports.0.at=2.5"], CANTILEVER, "supports[0].at"),
    (["run", "S", "--set", "supports.0.at=99"], CANTILEVER, "supports[0]"),
    (["run", "S", "--set", "loads.0.follower=\"false\""], CANTILEVER, "follower"),
    (["run", "S", "--set", "loads.0.force=[1,2]"], CANTILEVER, "loads[0].force"),
    (["run", "S", "--set", "output.vtk=ture"], CANTILEVER, "output.vtk"),
    (["run", "S", "--set", "output.vtk=1"], CANTILEVER, "output.vtk"),
    (["run", "S", "--set", "output.every=0"], CANTILEVER, "output.every"),
    (["run", "S", "--set", "output.folder=5"], CANTILEVER, "output.folder"),
    (["run", "S", "--set", "output.checkpoint_every=-2"], CANTILEVER, "checkpoint_every"),
    (["run", "S", "-o", "F/out"], CANTILEVER, "output.folder"),
    (["run", "S", "--every", "0"], CANTILEVER, "--every"),
    (["run", "S", "--steps", "last,3"], CANTILEVER, "--steps"),
    (["run", "S", "--every", "2", "--steps", "last"], CANTILEVER, "every"),
    (["run", "S", "--resume"], CANTILEVER, "no checkpoint"),
    (["run", "S"], "[solver\nmethod = 1", "not valid TOML"),
    (["run", "S"], _scene_variant('kind = "rectangle"', 'kind = "hexagon"'),
     "sections.s.kind"),
    (["run", "S"], _scene_variant("nelems = 8", "nelems = 0"), "nelems"),
    (["run", "S"], _scene_variant("E = 2.1e11", "E = true"), "sections.s.E"),
    (["run", "S"], _scene_variant('at = "start"', 'at = "middle"'), "supports[0]"),
    (["run", "S"], _scene_variant('type = "clamp"', 'type = "pin"'), "supports"),
    (["run", "S"], _scene_variant('layer = "beam"\nat = "end"', 'layer = "bean"\nat = "end"'),
     "loads[0].layer"),
    (["run", "S"], _scene_variant("[output]", "[output]\nvtk = \"no\""), "output.vtk"),
    (["run", "S"], _scene_variant("force = [0, 0, -1000.0]", "force = [0, 0, 0.0]"),
     "nothing to solve"),
    (["example", "nosuch"], None, "nosuch"),
]


@pytest.mark.parametrize("args, text, names", BAD, ids=[" ".join(b[0]) or "(none)"
                                                         for b in BAD])
def test_bad_invocation_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, args, text,
                                              names):
    """In process: any exception other than the parser's exit fails the test."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "F").write_text("a regular file")
    if text is not None:
        (tmp_path / "S").write_text(text)
    try:
        code = main(args)
    except SystemExit as exit_:
        code = exit_.code
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert names in err
    if text is not None and args[0] == "run" and "--every" not in args and "--steps" not in \
            args:
        assert err.startswith(("S:", str(tmp_path / "S"))), err


def test_a_bad_scene_through_the_installed_command(tmp_path):
    """The real entry point: exit 2, one line, no traceback."""
    (tmp_path / "S").write_text(_scene_variant("nelems = 8", "nelems = 8.0"))
    proc = subprocess.run([sys.executable, "-m", "skfem_reissner", "run", "S"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1 and "nelems" in proc.stderr
    assert not (tmp_path / "D").exists() or not any((tmp_path / "D").iterdir())


def test_the_shipped_scene_checks(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(example_path("shear_test")), "--check"]) == 0
    assert not Path("out").exists()
