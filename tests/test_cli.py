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
