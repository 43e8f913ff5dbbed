"""Calibration of scene values to a measured force--displacement curve."""

from __future__ import annotations

import argparse
import csv
import json
import sys

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from strip_scene import scene_text

from skfem_reissner.apps.calibrate import (
    CalibrationResult,
    add_calibrate_arguments,
    branch_forces,
    calibrate,
    calibrate_main,
    force_at,
    parse_fit,
    read_measured,
)
from skfem_reissner.apps.study import evaluate

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

K, D0 = "interfaces.0.law.k", "interfaces.0.law.d0"
TRUE = {K: 1300.0, D0: 0.065}
# the scene's own values are the start: 1.3 times below the true ones
OWN = {K: 1000.0, D0: 0.05}
FIT = {K: (300.0, 1.0e4), D0: (0.01, 0.2)}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("calibrate")


@pytest.fixture(scope="module")
def scene(folder):
    path = folder / "strip.toml"
    path.write_text(scene_text(OWN[K], OWN[D0]))
    return path


@pytest.fixture(scope="module")
def synthetic(scene):
    ev = evaluate(scene, TRUE)
    assert ev.converged, ev.row["message"]
    u, f = ev.curve
    assert np.all(np.diff(u) > 0)  # no snap-back: every path point is a measured point
    assert 0.02 < u[np.argmax(f)] < 0.1 and f[-1] < 0.2 * f.max()  # through the peak
    return u, f


@pytest.fixture(scope="module")
def clean_fit(scene, synthetic, folder):
    return calibrate(scene, synthetic, FIT, workers=0, output=folder / "clean")


def write_csv(path, u, f, header=("displacement", "force")):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for a, b in zip(u, f):
            w.writerow([a, b])
    return path


# -- reading the computed path -------------------------------------------------

def test_force_at_monotone_path_is_monotone_cubic_interpolation():
    u = np.array([0.0, 0.5, 1.5, 2.0, 4.0])
    f = np.array([0.0, 1.0, 3.0, 2.0, 0.5])
    x = np.linspace(0.0, 4.0, 17)
    assert np.allclose(force_at(u, f, x), PchipInterpolator(u, f)(x))
    assert np.allclose(force_at(u, f, u), f)  # through the path's points
    # monotone between them: within the forces of the two ends of each segment
    got = force_at(u, f, x)
    k = np.clip(np.searchsorted(u, x), 1, u.size - 1)
    assert np.all(got >= np.minimum(f[k - 1], f[k]) - 1e-12)
    assert np.all(got <= np.maximum(f[k - 1], f[k]) + 1e-12)
    # held constant beyond the ends
    assert force_at(u, f, [-1.0, 5.0]).tolist() == [0.0, 0.5]


def test_force_at_snap_back_drops_onto_the_final_branch():
    # peak 3 at u = 2, the path turns back at u = 2.5 to u = 1.5 and comes forward again
    u = [0.0, 1.0, 2.0, 2.5, 1.5, 2.0, 3.0, 4.0]
    f = [0.0, 2.0, 3.0, 2.8, 1.0, 0.8, 0.6, 0.4]
    got = force_at(u, f, [0.5, 1.5, 2.0, 2.25, 2.5, 2.5 + 1e-9, 3.0])
    # rising branch up to the turning point, the returning branch (1.0 at 1.5) never
    rising = PchipInterpolator([0.0, 1.0, 2.0, 2.5], [0.0, 2.0, 3.0, 2.8])
    assert got[:5] == pytest.approx(rising([0.5, 1.5, 2.0, 2.25, 2.5]))
    assert got[2] == pytest.approx(3.0) and got[4] == pytest.approx(2.8)
    # just past the turning point: the final branch at 2.5 (0.7 between 0.8 and 0.6)
    assert got[5] == pytest.approx(0.7, abs=1e-6)
    assert got[6] == pytest.approx(0.6)


def test_located_peak_is_put_into_the_path():
    # the path's largest force 3 at u = 2; the located peak (2.2, 3.1) lies towards the
    # larger neighbour (2.8 at u = 2.5): the force there is the peak's, and a point
    # before the peak sees the rising branch through it
    u = [0.0, 1.0, 2.0, 2.5, 3.0]
    f = [0.0, 2.0, 3.0, 2.8, 1.0]
    assert force_at(u, f, [2.2], peak=(2.2, 3.1))[0] == pytest.approx(3.1)
    assert force_at(u, f, [2.2])[0] < 3.0
    # a located value below the path's own largest force is not a peak: ignored
    assert force_at(u, f, [2.2], peak=(2.2, 2.0))[0] == force_at(u, f, [2.2])[0]


def test_force_at_two_snap_backs():
    u = [0, 1, 2, 1, 3, 2.5, 4]
    f = [0, 1, 2, 0, 1, 0.5, 2]
    # the second return (3 -> 2.5) is passed over: at 3.5 between (3, 1) and the
    # crossing of 3 on the segment (2.5, 0.5)-(4, 2), which is (3, 1)
    assert force_at(u, f, [1.5, 3.5]).tolist() == pytest.approx([1.5, 1.5])


# -- the measured curve --------------------------------------------------------

def test_read_measured_round_trip(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("time,Force,displacement\n0,0,0\n1,2.5,0.1\n2,3,0.2\n\n3,1,0.3\n4,0.5,0.4\n")
    u, f = read_measured(p)
    assert u.tolist() == [0, 0.1, 0.2, 0.3, 0.4]
    assert f.tolist() == [0, 2.5, 3, 1, 0.5]


@pytest.mark.parametrize("text, message", [
    (None, "measured curve not found"),
    ("displacement,load\n0,0\n1,1\n2,2\n3,3\n4,4\n", "no 'force' column"),
    ("force\n0\n1\n2\n3\n4\n", "no 'displacement' column"),
    ("displacement,force\n0,0\n1,1\n2,x\n3,3\n4,4\n", "line 4: force 'x' is not a number"),
    ("displacement,force\n0,0\n1,1\n2,2\n3,3\n4\n", "line 6: force '' is not a number"),
    ("displacement,force\n0,0\n1,nan\n2,2\n3,3\n4,4\n", "line 3: force 'nan' is not finite"),
    ("displacement,force\n0,0\n1,1\n2,2\n3,3\n", "4 points; a calibration needs at least 5"),
    ("", "empty"),
])
def test_bad_measured_files(tmp_path, text, message):
    p = tmp_path / "m.csv"
    if text is not None:
        p.write_text(text)
    with pytest.raises(ValueError, match=message) as err:
        read_measured(p)
    assert "\n" not in str(err.value)


# -- fits of the strip ---------------------------------------------------------

def test_recovers_the_values_of_a_noiseless_curve(clean_fit):
    r = clean_fit
    assert isinstance(r, CalibrationResult)
    assert r.converged, r.message
    for p, v in TRUE.items():
        assert abs(r.parameters[p] / v - 1) < 1e-3, (p, r.parameters[p])
        lo, hi = r.ci95[p]
        assert lo < r.parameters[p] < hi
        assert hi - lo < 1e-3 * v  # a noiseless curve pins them down
    assert r.cost < 1e-10
    assert 3 <= r.evaluations <= 40  # start, trial points and two columns per iterate
    assert np.allclose(r.fitted[1], r.measured[1], atol=1e-4 * r.measured[1].max())


def test_output_files(clean_fit, synthetic):
    r = clean_fit
    assert sorted(r.files) == ["csv", "json", "png"]
    doc = json.loads(r.files["json"].read_text())
    assert sorted(doc) == ["converged", "cost", "evaluations", "message", "parameters"]
    assert doc["evaluations"] == r.evaluations and doc["converged"] is True
    for p in TRUE:
        assert doc["parameters"][p]["value"] == r.parameters[p]
        assert doc["parameters"][p]["ci95"] == list(r.ci95[p])
    rows = list(csv.reader(r.files["csv"].read_text().splitlines()))
    assert rows[0] == ["displacement", "force", "fitted_force"]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (synthetic[0].size, 3)
    assert np.array_equal(table[:, 0], synthetic[0])
    assert np.array_equal(table[:, 1], synthetic[1])
    assert np.array_equal(table[:, 2], r.fitted[1])
    assert r.files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_noisy_curve_intervals_contain_the_true_values(scene, synthetic):
    u, f = synthetic
    sigma = 0.01 * f.max()
    noisy = f + sigma * np.random.default_rng(1).standard_normal(f.size)
    r = calibrate(scene, (u, noisy), FIT, workers=0)
    assert r.converged, r.message
    assert r.evaluations <= 40
    for p, v in TRUE.items():
        lo, hi = r.ci95[p]
        assert lo < v < hi, (p, lo, hi)
        assert 0 < hi - lo < 0.2 * v
        assert abs(r.parameters[p] / v - 1) < 0.05
    # the residuals are about the noise: cost ~ (m - n) / 2 (sigma / peak)^2
    expected = 0.5 * (u.size - 2) * (sigma / noisy.max()) ** 2
    assert 0.3 * expected < r.cost < 3 * expected


def test_a_true_value_outside_the_bounds_ends_at_the_bound(scene, synthetic):
    r = calibrate(scene, synthetic, {K: (500.0, 1100.0), D0: (0.01, 0.2)}, workers=0,
                  max_evaluations=40)
    # a minimum on the bound: the remaining step points out of the bounds
    assert r.converged, r.message
    assert 500.0 <= r.parameters[K] <= 1100.0
    assert r.parameters[K] == pytest.approx(1100.0, rel=1e-4)
    assert 0.01 <= r.parameters[D0] <= 0.2
    assert r.cost > 1e-4  # the curve cannot be matched with k held down


def test_evaluation_budget(scene, synthetic):
    r = calibrate(scene, synthetic, FIT, workers=0, max_evaluations=5)
    assert not r.converged
    assert r.evaluations <= 5
    assert "max_evaluations" in r.message
    start = evaluate(scene, {K: OWN[K], D0: OWN[D0]}).curve
    r0 = (force_at(*start, synthetic[0]) - synthetic[1]) / synthetic[1].max()
    assert r.cost < 0.5 * float(r0 @ r0)  # the best values seen, better than the start


def test_parallel_jacobian_gives_the_same_fit(scene, synthetic):
    # a small fit (seven runs from 2 % off), in this process and on two worker processes
    x0 = {K: 1.02 * TRUE[K], D0: 0.98 * TRUE[D0]}
    serial = calibrate(scene, synthetic, FIT, workers=0, x0=x0, max_evaluations=7)
    parallel = calibrate(scene, synthetic, FIT, workers=2, x0=x0, max_evaluations=7)
    assert parallel.evaluations == serial.evaluations <= 7
    for p, v in TRUE.items():
        assert parallel.parameters[p] == pytest.approx(serial.parameters[p], rel=1e-8)
        assert parallel.ci95[p] == pytest.approx(serial.ci95[p], rel=1e-6)
        assert abs(parallel.parameters[p] / v - 1) < 1e-3  # three iterates: near already


# -- bad input -----------------------------------------------------------------

def _raises(message, *args, **kw):
    kw.setdefault("workers", 0)
    with pytest.raises(ValueError, match=message) as err:
        calibrate(*args, **kw)
    assert "\n" not in str(err.value)
    return str(err.value)


def test_bad_bounds(scene, synthetic):
    _raises(f"fit: {K}: lower bound 5000.0 must be below the upper 5000.0", scene, synthetic,
            {K: (5e3, 5e3)})
    _raises(f"fit: {K}: lower bound 6000.0 must be below the upper 5000.0", scene, synthetic,
            {K: (6e3, 5e3)})
    _raises(f"fit: {D0}: bounds must be finite", scene, synthetic, {D0: (0.01, np.inf)})
    _raises(f"fit: {D0}: bounds must be finite", scene, synthetic, {D0: (np.nan, 1.0)})
    _raises(f"fit: {D0}: bounds must be two numbers", scene, synthetic, {D0: (0.1,)})
    _raises("fit: give the fitted values", scene, synthetic, {})


def test_unknown_path_is_named_before_fitting(scene, synthetic):
    msg = _raises(r"fit: interfaces\.0\.law\.kk: the scene refuses it: .*unknown key", scene,
                  synthetic, {K: (300.0, 1e4), "interfaces.0.law.kk": (1.0, 2.0)})
    assert "strip.toml" in msg
    _raises(r"fit: interfaces\.3\.law\.k: the scene refuses it: .*out of range", scene,
            synthetic, {"interfaces.3.law.k": (1.0, 2.0)})
    _raises(r"x0: layers.0.nelems is not a fitted value", scene, synthetic, FIT,
            x0={"layers.0.nelems": 3})


def test_scene_without_a_curve(synthetic):
    data = tomllib.loads(scene_text(1000.0, 0.05))
    data["curve"] = False
    _raises("the scene has no force-displacement curve", data, synthetic, FIT)


def test_measured_outside_the_scenes_range(scene, synthetic):
    u, f = synthetic
    _raises(r"measured: displacements 0 \.\. 0\.3 outside those the scene's curve reaches at "
            r"the start values \(0 \.\. 0\.15\)", scene, (2 * u, f), FIT)


def test_bad_measured_arrays(scene, synthetic, tmp_path):
    u, f = synthetic
    _raises("measured: 4 points; a calibration needs at least 5", scene, (u[:4], f[:4]), FIT)
    _raises("measured: displacement and force must be 1-D arrays of one length", scene,
            (u, f[:-1]), FIT)
    _raises("measured: displacement and force must be finite", scene,
            (u, np.where(u > 0.1, np.nan, f)), FIT)
    _raises("measured curve not found", scene, tmp_path / "none.csv", FIT)
    bad = write_csv(tmp_path / "bad.csv", u, f, header=("displacement", "load"))
    _raises("no 'force' column", scene, bad, FIT)
    _raises("the force is zero everywhere", scene, (u, 0 * f), FIT)


def test_bad_scene_file(tmp_path, synthetic):
    _raises("scene file not found", tmp_path / "none.toml", synthetic, FIT)


# -- scenes given as functions -------------------------------------------------

def _snapping(k, d0, fail_above=np.inf):
    """A curve that snaps back after its peak (a stand-in for a scene)."""
    if d0 > fail_above:
        raise RuntimeError("no convergence")
    s = np.linspace(0.0, 1.0, 201)
    # displacement along the path: up to 0.4, back to 0.3, then on to 1
    u = np.where(s < 0.4, s, np.where(s < 0.5, 0.8 - s, s - 0.2))
    force = k * u * 0.5 * (1 - np.tanh((u - d0) / 0.05))
    force = np.where((s >= 0.4) & (s < 0.5), force * (1 - 2 * (s - 0.4)), force)
    force = np.where(s >= 0.5, 0.8 * force, force)
    return {"curve": (u * 1.0, force)}


def test_snap_back_curve_is_fitted_as_a_displacement_controlled_test():
    measured_u = np.linspace(0.0, 0.8, 41)
    measured_f = force_at(*_snapping(2.0, 0.25)["curve"], measured_u)
    r = calibrate(_snapping, (measured_u, measured_f), {"k": (0.5, 10.0), "d0": (0.1, 0.6)},
                  workers=0, x0={"k": 1.5, "d0": 0.3})
    assert r.converged, r.message
    assert r.parameters["k"] == pytest.approx(2.0, rel=1e-6)
    assert r.parameters["d0"] == pytest.approx(0.25, rel=1e-6)
    assert r.path[0].size == 201  # the whole path, snap-back included


def _breaking(k, d0):
    """A curve that peaks at d0, turns back at 1.04 d0 and drops to zero (a bond breaking)."""
    s = np.linspace(0.0, 1.0, 301)
    a, b = 0.3, 0.4  # the rising branch ends at s = a, the snap-back at s = b
    turn = 1.04 * d0
    u = np.where(s < a, turn * s / a, np.where(s < b, turn - (s - a) / (b - a) * 0.5 * d0,
                                               0.54 * d0 + (s - b) / (1 - b) * (1 - 0.54 * d0)))
    rising = k * d0 * np.sin(0.5 * np.pi * np.minimum(u, 2 * d0) / d0)
    force = np.where(s < a, rising, np.where(s < b, rising * (b - s) / (b - a), 0.0))
    return {"curve": (u, force)}


def test_sudden_drop_moves_continuously_past_measured_points():
    # the computed drop (at 1.04 d0) passes the measured point at 0.26 as d0 goes
    # from 0.245 to 0.255: force_at jumps there by the whole peak, branch_forces does not
    mu = np.linspace(0.02, 0.8, 40)
    mf = force_at(*_breaking(2.0, 0.25)["curve"], mu)
    d0 = np.linspace(0.245, 0.255, 201)
    branch = np.array([branch_forces(*_breaking(2.0, d)["curve"], mu, mf) for d in d0])
    plain = np.array([force_at(*_breaking(2.0, d)["curve"], mu) for d in d0])
    peak = 2.0 * 0.25
    assert np.max(np.abs(np.diff(plain, axis=0))) > 0.5 * peak
    # smooth in d0: a step of 5e-5 in d0 moves the forces by at most a few 1e-4 of the peak
    assert np.max(np.abs(np.diff(branch, axis=0))) < 1e-3 * peak
    # at the measured curve's own values the comparison is exact
    assert branch_forces(*_breaking(2.0, 0.25)["curve"], mu, mf) == pytest.approx(mf, abs=1e-12)


def test_sudden_drop_curve_is_fitted():
    mu = np.linspace(0.02, 0.8, 40)
    mf = force_at(*_breaking(2.0, 0.25)["curve"], mu)
    r = calibrate(_breaking, (mu, mf), {"k": (0.5, 10.0), "d0": (0.1, 0.6)}, workers=0,
                  x0={"k": 1.5, "d0": 0.3}, max_evaluations=40)
    assert r.converged, r.message
    assert r.parameters["k"] == pytest.approx(2.0, rel=1e-6)
    assert r.parameters["d0"] == pytest.approx(0.25, rel=1e-6)


def test_failing_trial_points_are_rejected():
    measured_u = np.linspace(0.0, 0.8, 41)
    measured_f = force_at(*_snapping(2.0, 0.25)["curve"], measured_u)

    def scene(k, d0):
        return _snapping(k, d0, fail_above=0.28)

    # far from the answer: a full step would go into the failing range
    r = calibrate(scene, (measured_u, measured_f), {"k": (0.5, 10.0), "d0": (0.1, 0.6)},
                  workers=0, x0={"k": 8.0, "d0": 0.12})
    assert r.converged, r.message
    assert r.parameters["d0"] == pytest.approx(0.25, rel=1e-5)


def test_function_scene_failing_at_the_start():
    u = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match="no curve at the start values: RuntimeError"):
        calibrate(lambda k, d0: _snapping(k, d0, fail_above=0.0), (u, u), {"k": (1, 2),
                  "d0": (0.1, 0.2)}, workers=0)


# -- the command line ----------------------------------------------------------

def _args(*argv):
    p = argparse.ArgumentParser()
    add_calibrate_arguments(p)
    return p.parse_args([str(a) for a in argv])


def test_cli_fit(tmp_path, synthetic, capsys):
    # the scene's own k close to the true one, its d0 the true one: a short fit of k
    path = tmp_path / "near.toml"
    path.write_text(scene_text(1.01 * TRUE[K], TRUE[D0]))
    measured = write_csv(tmp_path / "m.csv", *synthetic)
    out = tmp_path / "fit"
    code = calibrate_main(_args(path, measured, "--fit", f"{K}=300:1e4", "--workers", 0,
                                "-o", out))
    text = capsys.readouterr().out
    assert code == 0, text
    lines = text.splitlines()
    assert lines[0].startswith("calibrate near.toml: converged after ")
    assert lines[1].startswith(f"  {K} = 1300  (95 %: 1300") and lines[1].endswith(")")
    assert lines[2] == f"results in {out / 'fit.json'}"
    doc = json.loads((out / "fit.json").read_text())
    assert doc["converged"] is True
    assert doc["parameters"][K]["value"] == pytest.approx(TRUE[K], rel=1e-6)
    # the budget ends the fit: exit 1
    code = calibrate_main(_args(path, measured, "--fit", f"{K}=300:1e4", "--workers", 0,
                                "--max-evaluations", 2, "-o", tmp_path / "short"))
    assert code == 1
    assert "not converged after 2 evaluations" in capsys.readouterr().out


@pytest.mark.parametrize("extra, message", [
    ((), "give at least one --fit PATH=LO:HI"),
    (("--fit", "interfaces.0.law.k"), "write PATH=LO:HI"),
    (("--fit", "interfaces.0.law.k=a:b"), "LO and HI must be numbers"),
    (("--fit", "interfaces.0.law.k=2:1"), "lower bound 2.0 must be below the upper 1.0"),
    (("--fit", "interfaces.0.law.q=1:2"), "the scene refuses it"),
    (("--fit", "interfaces.0.law.k=1:2", "--workers", "-1"), "--workers must be >= 0"),
    (("--fit", "interfaces.0.law.k=1:2", "--max-evaluations", "0"),
     "--max-evaluations must be >= 1"),
])
def test_cli_bad_input(scene, synthetic, tmp_path, capsys, extra, message):
    measured = write_csv(tmp_path / "m.csv", *synthetic)
    code = calibrate_main(_args(scene, measured, "--workers", 0, *extra))
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("skfem-reissner calibrate: ") and message in err
    assert err.count("\n") == 1


def test_cli_bad_measured(scene, tmp_path, capsys):
    code = calibrate_main(_args(scene, tmp_path / "none.csv", "--fit", f"{K}=1:2"))
    err = capsys.readouterr().err
    assert code == 2 and "measured curve not found" in err and err.count("\n") == 1


def test_parse_fit():
    assert parse_fit([f"{K}=5e4:5e5", f"{D0} = 0.02:0.12"]) == {K: (5e4, 5e5),
                                                                D0: (0.02, 0.12)}
    with pytest.raises(ValueError, match="given twice"):
        parse_fit([f"{K}=1:2", f"{K}=1:3"])


def test_a_fit_stuck_at_a_kink_is_not_called_converged():
    """The force depends on k through |k - 2| (a kink, as a drop passing a measured
    point makes one): the fit stops at k = 2 with a gradient that does not vanish,
    which is not a minimum of a smooth fit, and says so."""
    u = np.linspace(0.1, 1.0, 10)

    def scene(k, d0):
        return {"curve": (np.linspace(0, 1, 11), np.linspace(0, 1, 11)
                          * (1.0 + abs(k - 2.0) + 0.0 * d0))}

    r = calibrate(scene, (u, 0.9 * u), {"k": (1.0, 3.0), "d0": (0.1, 0.2)}, workers=0,
                  x0={"k": 2.6, "d0": 0.15})
    assert r.parameters["k"] == pytest.approx(2.0, abs=1e-3)
    assert not r.converged and "smoothly" in r.message
