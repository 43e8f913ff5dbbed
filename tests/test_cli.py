"""The command line."""

import csv

from skfem_reissner.cli import main


def test_demo_writes_curve_and_series(tmp_path, capsys):
    assert main(["demo", str(tmp_path), "--set", "nelems=24"]) == 0
    rows = list(csv.DictReader((tmp_path / "curve.csv").open()))
    force = [float(r["force_clamp"]) for r in rows]
    assert max(force) > 0 and abs(force[-1]) < 1e-8 * max(force)
    assert (tmp_path / "curve.png").stat().st_size > 0
    assert list((tmp_path / "vtk").glob("*.pvd"))
    assert "peak force" in capsys.readouterr().out


def test_demo_rejects_unknown_parameter(tmp_path, capsys):
    assert main(["demo", str(tmp_path), "--set", "size=3"]) == 2
    assert "unknown parameter 'size'" in capsys.readouterr().err
    assert main(["demo", str(tmp_path), "--set", "nelems=many"]) == 2
    assert main(["demo", str(tmp_path), "--set", "overlap=500"]) == 2


def test_run_scene_and_bad_scene(tmp_path, capsys):
    import shutil
    from pathlib import Path

    scene = tmp_path / "shear.toml"
    shutil.copy(Path(__file__).parent.parent / "examples" / "shear_test.toml", scene)
    text = scene.read_text().replace('folder = "../out/shear_test_scene"', 'folder = "out"')
    scene.write_text(text.replace("nelems = 48", "nelems = 24"))
    assert main(["run", str(scene)]) == 0
    assert (tmp_path / "out" / "steps.csv").exists()
    scene.write_text(text.replace("[solver]", "[solver]\nmethd = 1"))
    assert main(["run", str(scene)]) == 2
    assert "solver.methd: unknown key" in capsys.readouterr().err
