"""Refinement to a tolerance (skfem_reissner.solvers.adaptive): true errors, grading, failures."""

import itertools

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest
from skfem_reissner.interface.laws import Linear
from skfem_reissner.solvers.adaptive import mark_bulk

#: Mattiasson alpha = 3, tip (w/L, u/L): our model's converged value (Richardson of
#: 16384 and 32768 elements, docs/precision.md; within 3.4e-6 of the published table)
MATTIASSON3_TIP = (0.6032534441, 0.2544201846)


def _mattiasson(n, alpha=3.0):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], n), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, -alpha, 0.0])
    return model, beam


def _winkler(n):
    # a point load in the middle of a beam on a foundation: the deflection decays
    # within a few 1/lambda = 1.4 of the load, the beam is 28 long
    L = 20 * np.sqrt(2.0)
    beam = sr.Beam(sr.line_mesh([-L / 2, 0, 0], [L / 2, 0, 0], n),
                   sr.Section(1e6, 1e6, 1e6, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.foundation(beam, Linear(1.0))
    model.fix(beam, n // 2, ["theta^1"])
    model.force(beam, n // 2, [0.0, -0.5, 0.0])
    return model, beam


def test_mattiasson_true_error_below_tol():
    tol = 1e-3
    model, _ = _mattiasson(4)
    result = sr.solve(model, tol=tol)
    ref = result.refinement
    assert ref.rounds >= 1 and ref.estimate <= tol
    assert ref.elements == (result.model.beams[0].nelems,) and ref.elements[0] > 4
    assert ref.scale == pytest.approx(1.0)  # the model size: the beam's length
    beam = result.model.beams[0]
    tip = result.positions(beam)[:, -1]
    w, u = MATTIASSON3_TIP
    true = np.linalg.norm(tip - [1.0 - u, -w, 0.0])  # relative to the size L = 1
    # the reference is good to 1e-9; the estimate is within a factor 2 of the true
    # error (tests/test_error_estimates.py), so below tol but not by more than 10x
    assert true <= tol
    assert true > 0.05 * tol
    # the rounds are recorded, each estimate falling
    est = [h.estimate for h in ref.history]
    assert len(est) == ref.rounds + 1 and est[-1] == ref.estimate
    assert all(b < a for a, b in itertools.pairwise(est))


def test_refined_result_equals_a_direct_solve_on_the_refined_meshes():
    model, _ = _mattiasson(4)
    result = sr.solve(model, tol=3e-3, steps=2)
    direct = sr.solve(result.model, steps=2)
    beam = result.model.beams[0]
    # the same model solved the same way: the same numbers
    np.testing.assert_array_equal(direct.positions(beam), result.positions(beam))
    np.testing.assert_array_equal(direct.load_factors, result.load_factors)
    assert direct.refinement is None


def test_winkler_mesh_is_graded_towards_the_point_load():
    model, _ = _winkler(16)
    result = sr.solve(model, tol=2e-5)
    beam = result.model.beams[0]
    h = beam.geometry.length
    x = 0.5 * (beam.mesh.p[0, beam.mesh.t[0]] + beam.mesh.p[0, beam.mesh.t[1]])
    near, far = h[np.abs(x) < 2.0], h[np.abs(x) > 10.0]
    # far from the load the beam hardly moves: its elements (1.77 at first) are split
    # at most once, those within 2 of the load (about 1.4 / lambda) three times or more
    first = 20 * np.sqrt(2.0) / 16
    assert far.min() > 0.4 * first and far.max() == pytest.approx(first)
    assert near.max() < 0.3 * far.min()
    # the load and the fixed rotation followed the load point (x = 0)
    node = result.model.point_loads[0].node
    assert beam.mesh.p[0, node] == pytest.approx(0.0, abs=1e-12)
    assert result.model.supports[0].node == node
    assert result.refinement.estimate <= 2e-5


def test_bad_tol_is_refused_by_name():
    model, _ = _mattiasson(4)
    for bad in (True, "1e-3", 0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(sr._checks.InputError, match="solve: tol"):
            sr.solve(model, tol=bad)
        with pytest.raises(sr._checks.InputError, match="solve_path: tol"):
            sr.solve_path(model, tol=bad)
        with pytest.raises(sr._checks.InputError, match="ShearTest: tol"):
            ShearTest(tol=bad)
    with pytest.raises(sr._checks.InputError, match="refinement is given without tol"):
        sr.solve(model, refinement=sr.RefinementSettings())
    with pytest.raises(sr._checks.InputTypeError, match="refinement must be a Refinement"):
        sr.solve(model, tol=1e-3, refinement={"max_rounds": 2})
    with pytest.raises(sr._checks.InputError, match="observer cannot be combined with tol"):
        sr.solve(model, tol=1e-3, observer=sr.StepObserver())
    with pytest.raises(sr._checks.InputError, match="fraction"):
        sr.RefinementSettings(fraction=1.5)
    with pytest.raises(sr._checks.InputTypeError, match="max_rounds"):
        sr.RefinementSettings(max_rounds=2.0)


def test_budget_failures_are_named():
    model, _ = _mattiasson(4)
    with pytest.raises(sr.ToleranceNotMet, match=r"tol=1e-06 not met.*max_rounds=1") as err:
        sr.solve(model, tol=1e-6, refinement=sr.RefinementSettings(max_rounds=1))
    # the last result and the rounds run come with it
    assert err.value.refinement.rounds == 1 and err.value.refinement.estimate > 1e-6
    assert err.value.result.model.beams[0].nelems > 4
    with pytest.raises(sr.ToleranceNotMet, match=r"max_elements=10 \(the next round needs"):
        sr.solve(model, tol=1e-6, refinement=sr.RefinementSettings(max_elements=10))


def test_estimate_not_available_is_named():
    model, _ = _mattiasson(1)  # one element: nothing to merge
    with pytest.raises(sr.UnreliableEstimate, match="not available on round 0"):
        sr.solve(model, tol=1e-3)


def test_exact_solution_needs_no_round():
    # constant curvature: exact on one element pair, the estimate is round-off
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, np.pi])
    result = sr.solve(model, tol=1e-10)
    assert result.refinement.rounds == 0 and result.refinement.elements == (2,)
    assert result.model is model


def test_solve_path_with_tol_refines_its_largest_estimate():
    model, _ = _mattiasson(4, alpha=2.0)
    result = sr.solve_path(model, tol=1e-3)
    ref = result.refinement
    assert result.converged and ref.rounds >= 1 and ref.estimate <= 1e-3
    assert len(result.states) - 1 in ref.history[-1].steps
    # the driving estimate is the largest over the driving points
    est = max(float(sr.estimates.estimate_error(result, step=s))
              for s in ref.history[-1].steps)
    assert est == pytest.approx(ref.estimate * ref.scale, rel=1e-12)


def test_bulk_marking():
    eta = np.array([0.1, 4.0, 3.0, 2.0, 1.0])
    # 4 + 3 >= 0.6 * 10.1; 4 alone is not
    assert mark_bulk(eta, 0.6).tolist() == [False, True, True, False, False]
    assert mark_bulk(eta, 1.0).all()
    assert mark_bulk(np.zeros(3), 0.5).all()  # nothing known: everything


SCENE = """
[solver]
steps = 1
{solver}

[output]
folder = "{folder}"
vtk = true

[sections.s]
kind = "stiffness"
EA = 1e9
GA2 = 1e9
GA3 = 1e9
GJ = 1.0
EI2 = 1.0
EI3 = 1.0

[[layers]]
name = "beam"
section = "s"
line = {{ start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }}

[[supports]]
layer = "beam"
at = "start"
type = "clamp"

[[loads]]
layer = "beam"
at = "end"
force = [0, -3.0, 0]

[[recorders]]
name = "points"
kind = "node"
layer = "beam"
at = ["end", 2]
quantity = "displacement"
{extra}
"""


def _scene(tmp_path, solver="tol = 1e-3", extra=""):
    path = tmp_path / "rod.toml"
    path.write_text(SCENE.format(solver=solver, extra=extra,
                                 folder=(tmp_path / "out").as_posix()))
    return path


def test_scene_tol_refines_and_its_outputs_follow(tmp_path):
    from skfem_reissner.runs import read_csv
    from skfem_reissner.scene import load_scene, run_scene

    scene = load_scene(_scene(tmp_path))
    assert scene.solver_options["tol"] == 1e-3
    assert scene.solver_options["refinement"] == sr.RefinementSettings()
    result, files = run_scene(scene.path)
    beam = result.model.beams[0]
    assert result.refinement.rounds >= 1 and result.refinement.estimate <= 1e-3
    assert beam.nelems == result.refinement.elements[0] > 4
    # the same as sr.solve with tol; the recorder's node 2 is still the point x = 0.5
    direct = sr.solve(scene.model, steps=1, tol=1e-3)
    np.testing.assert_array_equal(direct.positions(direct.model.beams[0]),
                                  result.positions(beam))
    _, rows = read_csv(files["points"])
    mid = int(np.flatnonzero(np.isclose(beam.mesh.p[0], 0.5))[0])
    u = result.displacements(beam)
    np.testing.assert_allclose(rows[-1][2:], np.concatenate([u[:, -1], u[:, mid]]),
                               rtol=1e-12)
    assert (files["vtk"] / "rod_000001.vtu").exists() or list(files["vtk"].glob("*.vtu"))


def test_scene_tol_is_refused_when_bad(tmp_path):
    from skfem_reissner.scene import SceneError, load_scene

    for text, key in (("tol = true", "solver.tol"), ('tol = "1e-3"', "solver.tol"),
                      ("tol = 0.0", "solver.tol"), ("tol = -1e-3", "solver.tol"),
                      ("max_rounds = 3", "solver.max_rounds"),
                      ("tol = 1e-3\nmax_rounds = 2.5", "solver.max_rounds"),
                      ("tol = 1e-3\nmax_elements = 0", "solver.max_elements"),
                      ("tol = 1e-3\nfraction = 0.5", "solver.fraction")):
        with pytest.raises(SceneError, match=key.replace(".", r"\.")):
            load_scene(_scene(tmp_path, text))
    element = '[[recorders]]\nkind = "element"\nlayer = "beam"\nat = [0]\nquantity = "moment"'
    with pytest.raises(SceneError, match=r"recorders\[1\]: .*names elements by index"):
        load_scene(_scene(tmp_path, extra=element))
    assert load_scene(_scene(tmp_path, "", element)).solver_options == {"steps": 1}


def test_shear_test_outputs_work_on_refined_meshes(tmp_path):
    from skfem_reissner.apps.shear_test import (
        _monitor,
        build_shear_test,
        shear_test_result,
        write_shear_test,
    )
    from skfem_reissner.runs import read_csv
    from skfem_reissner.solvers.estimates import refine_model

    p = ShearTest(nelems=8, pull=0.2, initial_increment=0.1)  # before the peak: a short path
    model, _, _ = build_shear_test(p)
    lower = model.beams[0]
    x = 0.5 * (lower.mesh.p[0, lower.mesh.t[0]] + lower.mesh.p[0, lower.mesh.t[1]])
    # graded towards the bond ends (x = 25 and 50), as the refinement makes them
    near = np.abs(x - 25.0) < 5.0
    fine = refine_model(model, [near, np.abs(x - 50.0 + 25.0) < 5.0]).model
    fine = refine_model(fine, [np.isin(np.arange(fine.beams[0].nelems), [0]), None]).model
    result = sr.solve_path(fine, initial_increment=p.initial_increment, monitor=_monitor)
    assert result.converged
    out = shear_test_result(p, result, fine.beams[0], fine.beams[1])
    # the clamp force balances the grip, and the overlap ends are the beams' end nodes
    np.testing.assert_allclose(out.force, out.force_grip, rtol=1e-8, atol=1e-6)
    assert fine.beams[0].mesh.p[0, -1] == 50.0 and fine.beams[1].mesh.p[0, 0] == 25.0
    files = write_shear_test(out, tmp_path, vtk=True, plot=False, vtk_steps="last")
    header, rows = read_csv(files["curve"])
    np.testing.assert_allclose([r[header.index("force_clamp")] for r in rows], out.force)
    assert np.isfinite(out.peak_error)
    layers = np.load(files["layers"])
    assert layers["lower_positions"].shape == (len(rows), 3, fine.beams[0].nnodes)
    assert list((tmp_path / "vtk").glob("*.vtu"))


def test_cli_run_reports_the_refinement_and_its_failure(tmp_path, capsys):
    from skfem_reissner.cli import main

    assert main(["run", str(_scene(tmp_path))]) == 0
    assert "refined to tol 0.001 in" in capsys.readouterr().out
    path = _scene(tmp_path, "tol = 1e-6\nmax_rounds = 1")
    assert main(["run", str(path)]) == 1
    err = capsys.readouterr().err
    assert "solver.tol:" in err and "tol=1e-06 not met" in err and "max_rounds=1" in err


def test_marks_on_a_bonded_layer_reach_the_facing_elements_of_the_other():
    # a stiff bond between meshes that do not match locks (refining one layer
    # of the two-layer slip case alone, 64 elements against 32, made its
    # deflection 29 % too small): the marks of one layer are carried to the
    # elements its bond points face, so matching meshes stay matched
    from skfem_reissner.solvers.adaptive import _pairs

    sec = sr.Section(1e4, 1e9, 1e9, 1.0, 1.0, 1.0)
    top = sr.Beam(sr.line_mesh([0, 0, 0.05], [1, 0, 0.05], 8), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -0.05], [1, 0, -0.05], 8), sec)
    model = sr.Model([top, bot])
    model.clamp(bot, "start")
    model.clamp(top, "start")
    model.interface(top, bot, Linear([1e4, 1e9, 1e9]), offset_a=[0, 0, -0.05],
                    offset_b=[0, 0, 0.05])
    model.force(top, "end", [0, 0, -1e-3])
    result = sr.solve(model)
    assert result.converged
    mark = np.zeros(model.nelems, dtype=bool)
    mark[model.element_slice(bot).start + 5] = True  # one element of the lower layer
    top_marks, bot_marks = _pairs(model, result, mark)
    # its merged pair (4, 5) on both layers, and nothing else
    assert np.flatnonzero(bot_marks).tolist() == [4, 5]
    assert np.flatnonzero(top_marks).tolist() == [4, 5]
    refined = sr.estimates.refine_model(model, [top_marks, bot_marks])
    xt, xb = (np.sort(b.mesh.p[0]) for b in refined.beams)
    assert xt.size == xb.size == 11 and np.allclose(xt, xb)
