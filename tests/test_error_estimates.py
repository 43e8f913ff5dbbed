"""Error estimates (skfem_reissner.solvers.estimates): against known errors, maps, laziness."""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.interface.interfaces import Region
from skfem_reissner.interface.laws import Linear
from skfem_reissner.math import rotations as rot
from skfem_reissner.solvers.estimates import (
    EstimateNotAvailable,
    coarsen_model,
    estimate_error,
    refine_model,
)

#: Mattiasson (1981), alpha = P L^2 / EI = 3: tip (w/L, u/L, theta), 5 decimals
MATTIASSON3 = (0.60325, 0.25442, 0.98602)


def _mattiasson(n):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], n), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, -3.0, 0.0])
    return model, beam


@pytest.mark.parametrize("n", [8, 16])
def test_mattiasson_tip_error_within_factor_two(n):
    model, beam = _mattiasson(n)
    result = sr.solve(model)
    est = result.error_estimate
    assert est.available and est.reliable
    w, u, _ = MATTIASSON3
    tip = result.positions(beam)[:, -1]
    true = tip - np.array([1.0 - u, -w, 0.0])
    estimated = est.nodes(beam)[:, -1]
    # the table's 5 decimals (5e-6) are far below the tip errors (1.9e-3, 4.7e-4)
    ratio = np.linalg.norm(estimated) / np.linalg.norm(true)
    assert 0.5 < ratio < 2.0  # the claim of the docs
    # and it is the error vector, not just its size: the corrected tip is 10x closer
    assert np.linalg.norm(tip - estimated - (tip - true)) < 0.1 * np.linalg.norm(true)
    # the tip is the node with the largest error; the rotation estimate matches too
    assert float(est) == pytest.approx(np.linalg.norm(estimated))
    theta = np.linalg.norm(rot.to_rotation_vector(result.quaternions(beam)[:, -1]))
    assert 0.5 < est.node_rotations(beam)[-1] / abs(theta - MATTIASSON3[2]) < 2.0


def test_rollup_is_exact_and_the_estimate_is_round_off():
    # constant curvature: the element is exact on any mesh, coarse or fine
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, np.pi])
    result = sr.solve(model)
    est = result.error_estimate
    assert est.available and est.reliable
    assert float(est) < 1e-13 and est.rotation < 1e-13
    assert np.all(result.element_errors(beam) < 1e-13)


def test_indicators_largest_where_the_curvature_varies_most():
    # cantilever under a uniform load: the curvature changes fastest at the clamp
    # and not at all at the free end
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 16), sr.Section(1e6, 1e6, 1e6, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.distributed_force(beam, [0.0, -3.0, 0.0])
    result = sr.solve(model)
    ind = result.element_errors(beam)
    kappa = result.states[-1].curvatures[2]
    slope = np.abs(np.diff(kappa))
    assert np.argmax(ind) in (0, 1) and np.argmax(slope) == 0
    assert ind[-1] < 0.1 * ind[0]
    # the pair of fine elements shares one value; ordered as the curvature slope
    assert np.all(ind[0::2] == ind[1::2])
    assert np.all(np.diff(ind[0::2]) < 0)


def test_coarsening_keeps_supports_loads_and_region_ends():
    sec = sr.Section(1e4, 1e4, 1e4, 1, 1, 1)
    a = sr.Beam(sr.line_mesh([0, 0, 0], [10, 0, 0], 10), sec, name="a")
    b = sr.Beam(sr.line_mesh([0, 0, 1], [10, 0, 1], 10), sec, name="b")
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.pin(b, "start")
    model.force(a, 5, [0, 1e-3, 0])
    model.prescribe(b, "end", displacement=[0.1, None, None])
    model.distributed_force(b, [0, -1e-3, 0], elements=[0, 1, 2])
    model.interface(a, b, Linear(1.0), offset_a=[0, 0, 0.5], offset_b=[0, 0, -0.5],
                    region=Region(intervals=((2.0, 8.0),)))
    coarse = coarsen_model(model)
    # a: ends, load at 5, region ends 2 and 8, then every other node between
    assert coarse.kept[0].tolist() == [0, 2, 4, 5, 7, 8, 10]
    # b: ends, the load's end at 3, bond points from 2 to 8
    assert coarse.kept[1].tolist() == [0, 2, 3, 5, 7, 8, 10]
    cm = coarse.model
    assert [s.node for s in cm.supports] == [0, 0, 6]
    assert cm.supports[2].displacement[0] == 0.1 and cm.supports[2].beam is cm.beams[1]
    assert cm.point_loads[0].node == coarse.node_map[0][5] == 3
    assert cm.distributed_loads[0].elements.tolist() == [0, 1]  # elements 0-1 and 2
    assert coarse.element_map[0].tolist() == [0, 0, 1, 1, 2, 3, 3, 4, 5, 5]
    # the fine elements' ends in their coarse element
    assert coarse.element_xi[0][:, :2].tolist() == [[0.0, 0.5], [0.5, 1.0]]
    spec = cm.interfaces[0]
    assert spec.beam_a is cm.beams[0] and spec.beam_b is cm.beams[1]
    assert spec.region == model.interfaces[0].region
    assert cm.beams[0].name == "a" and cm.beams[0].length == pytest.approx(10.0)
    # its bond covers the same length
    from skfem_reissner.solvers.system import DiscreteSystem

    assert DiscreteSystem(cm).interfaces[0].weight.sum() == pytest.approx(6.0)


def test_coarsening_of_an_arc_keeps_the_exact_curve():
    beam = sr.Beam(sr.arc_mesh(3.0, np.pi / 2, 4), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    coarse = coarsen_model(model)
    # two elements of a quarter arc: the length is the arc's (the chord would be shorter)
    assert coarse.beams[0].nelems == 2
    assert coarse.beams[0].length == pytest.approx(3.0 * np.pi / 2, rel=1e-12)


def test_estimate_is_lazy_and_kept():
    model, _beam = _mattiasson(8)
    result = sr.solve(model)
    assert "_error_estimate" not in result.__dict__  # the solve did not form it
    est = result.error_estimate
    assert result.error_estimate is est
    assert est.iterations <= 3  # Newton from the fine state: one or two iterations


def test_reaction_error_of_a_propped_cantilever():
    # statically indeterminate: the reactions depend on the discretisation
    def solve(n):
        beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], n), sr.Section(1e6, 1e6, 1e6, 1, 1, 1))
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.fix(beam, "end", ["r^1", "r^2", "r^3", "theta^1"])
        model.force(beam, n // 2, [0.0, -20.0, 0.0])
        return sr.solve(model), beam

    fine, beam_fine = solve(256)
    finer, beam_ref = solve(512)
    ref = finer.reaction(beam_ref, "end") + (finer.reaction(beam_ref, "end")
                                             - fine.reaction(beam_fine, "end")) / 3
    result, beam = solve(16)
    true = result.reaction(beam, "end") - ref
    estimated = result.error_estimate.reaction(beam, "end")
    # the reference (Richardson of 256 and 512 elements) is good to ~1e-8 of the force,
    # far below the 16-element errors
    assert 0.5 < estimated[1] / true[1] < 2.0
    assert np.all(estimated[[3, 4]] == 0.0)  # not held: no reaction, no error


def test_foundation_traction_error():
    # Winkler foundation under a point load (the case of the precision sweeps)
    def solve(n):
        lam = 1 / np.sqrt(2.0)
        L = 20 / lam
        beam = sr.Beam(sr.line_mesh([-L / 2, 0, 0], [L / 2, 0, 0], n),
                       sr.Section(1e6, 1e6, 1e6, 1.0, 1.0, 1.0))
        model = sr.Model([beam])
        model.foundation(beam, Linear(1.0))
        model.fix(beam, n // 2, ["theta^1"])
        model.force(beam, n // 2, [0.0, -1e-4, 0.0])
        return sr.solve(model), beam

    ref, _ = solve(1024)
    result, _beam = solve(64)
    est = result.error_estimate
    data = result.interface(0)
    s = data["arclength"]
    t_ref = np.interp(s, ref.interface(0)["arclength"], ref.interface(0)["traction"][1])
    true = data["traction"][1] - t_ref
    estimated = est.interface(0)["traction"][1]
    k = np.argmax(np.abs(true))  # next to the load
    # the reference's own error (1/256 of the 64-element one) and its interpolation
    # between its points (spacing 1/16 of ours) stay below 1 % of the compared errors
    assert 0.5 < estimated[k] / true[k] < 2.0
    assert est.interface(0)["gap"].shape == data["gap"].shape


def test_not_available_cases_are_named():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 1), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.1, 0.0])
    result = sr.solve(model)
    est = result.error_estimate
    assert not est.available and "no element can be merged" in est.reason
    assert np.isnan(float(est))
    with pytest.raises(EstimateNotAvailable, match="no element can be merged"):
        result.element_errors(beam)
    with pytest.raises(EstimateNotAvailable, match="not available"):
        est.reaction(beam, "start")


class _ListHistory(Linear):
    """A linear law that keeps a history the estimate cannot interpolate."""

    def initial_history(self, npoints):
        return [None] * npoints

    def updated_history(self, gap, history):
        return history


def test_history_that_cannot_be_carried_is_not_estimated():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
    model = sr.Model([beam])
    model.foundation(beam, _ListHistory(1.0))
    model.fix(beam, 4, ["theta^1"])
    model.force(beam, 4, [0.0, -1e-3, 0.0])
    est = estimate_error(sr.solve(model))
    assert not est.available and "history" in est.reason


def test_estimate_of_an_earlier_step_and_bad_step():
    model, _beam = _mattiasson(8)
    result = sr.solve(model, steps=2)
    half = estimate_error(result, step=1)
    assert half.step == 1 and half.load_factor == 0.5
    assert 0.0 < half.position < result.error_estimate.position
    with pytest.raises(IndexError, match="step"):
        estimate_error(result, step=5)


def test_refinement_carries_the_model_and_stays_on_the_helix():
    sec = sr.Section(1e4, 1e4, 1e4, 1, 1, 1)
    helix = sr.Beam(sr.helix_mesh(1.0, 0.5, 1.0, 4), sec, name="h")
    model = sr.Model([helix])
    model.clamp(helix, "start")
    model.force(helix, 2, [0, 0, -1e-3])
    model.distributed_force(helix, [0, 0, -1e-3], elements=[3])
    model.foundation(helix, Linear(1.0), region=(0.0, 1.0))
    fine = refine_model(model, {helix: [0, 3]}).model
    beam = fine.beams[0]
    assert beam.nelems == 6 and beam.name == "h"
    # new nodes on the helix: radius 1 about the z axis, and the same length
    assert np.allclose(np.hypot(*beam.mesh.p[:2]), 1.0, atol=1e-12)
    assert beam.length == pytest.approx(helix.length, rel=1e-12)
    assert fine.point_loads[0].node == 3  # node 2 moved up by the split of element 0
    assert fine.distributed_loads[0].elements.tolist() == [4, 5]
    assert fine.supports[0].node == 0 and fine.interfaces[0].beam_a is beam
    # refining and coarsening back gives the original nodes
    bare = sr.Model([helix])
    bare.clamp(helix, "start")
    back = coarsen_model(refine_model(bare, [np.ones(4, dtype=bool)]).model)
    assert np.allclose(back.beams[0].mesh.p, helix.mesh.p, atol=1e-12)


def test_outputs_carry_the_estimate(tmp_path):
    from skfem_reissner.post.recorders import error_estimate_rows
    from skfem_reissner.post.vtk import centerline_mesh

    model, beam = _mattiasson(8)
    result = sr.solve(model)
    # the VTK cell data appear once the estimate is formed, never forming it
    assert "error_indicator" not in centerline_mesh(result, beam).cell_data
    assert "_error_estimate" not in result.__dict__
    header, rows = error_estimate_rows(result)
    assert header[-1] == "estimated_error"
    cells = centerline_mesh(result, beam).cell_data["error_indicator"][0]
    assert np.array_equal(cells, result.element_errors(beam))
    values = {(r[0], r[2], r[3]): r[4] for r in rows}
    assert values[("position", "", "")] == float(result.error_estimate)
    assert values[("element_indicator", 3, "")] == result.element_errors(beam)[3]
    assert values[("reaction_force_global", 0, 2)] == result.error_estimate.reaction(
        beam, "start")[1]
    # not at another step
    assert "error_indicator" not in centerline_mesh(result, beam, step=0).cell_data


def test_damage_history_is_carried_to_the_coarse_points():
    # a damage foundation loaded into its softening range, then partly unloaded: the
    # coarse solve needs the fine points' largest distances (carried along the bond)
    from skfem_reissner.interface.laws import TanhDamage

    def solve(n):
        beam = sr.Beam(sr.line_mesh([-5, 0, 0], [5, 0, 0], n),
                       sr.Section(1e6, 1e6, 1e6, 1, 1, 1))
        model = sr.Model([beam])
        model.foundation(beam, TanhDamage(1.0, 0.3, 0.1))
        model.fix(beam, n // 2, ["theta^1"])
        model.force(beam, n // 2, [0, -0.6, 0])
        return sr.solve(model, steps=4, load_factors=[1.0, 0.3]), beam

    ref, beam_ref = solve(128)  # its error: 1/16 of the 32-element one
    assert ref.interface(0)["history"].max() > 0.2  # damaged (bond factor below 0.9)
    result, beam = solve(32)
    est = result.error_estimate
    assert est.available
    true = result.displacements(beam)[1, 16] - ref.displacements(beam_ref)[1, 64]
    # the estimate keeps the fine history, so it misses the history's own
    # discretisation error: 0.62 of the (reference-limited) true error here
    assert 0.5 < est.nodes(beam)[1, 16] / true < 2.0


def test_form_loads_follow_the_coarse_and_refined_models():
    # a scikit-fem form is written for any basis: the coarse and refined models
    # carry the same form on their own beams (without it the coarse model would
    # be unloaded and the estimate a third of the whole deflection)
    from skfem import LinearForm

    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.load(beam, LinearForm(lambda v, w: -2.0 * v[1]))
    coarse = coarsen_model(model)
    assert [fl.beam for fl in coarse.model.form_loads] == [coarse.beams[0]]
    refined = refine_model(model, {beam: [0]})
    assert [fl.beam for fl in refined.model.form_loads] == [refined.beams[0]]
    result = sr.solve(model, steps=2)
    tip = abs(result.displacements(beam)[1, -1])
    assert tip > 0.1  # a large deflection (q L^3 / EI = 2)
    # second order on 8 elements: a few 1e-3 of the tip at most
    assert float(result.error_estimate) < 1e-2 * tip


def test_coarse_and_refined_path_meshes_keep_one_reference_per_node():
    # path_mesh carries one reference direction per node (the frames' G3):
    # the coarse and refined meshes carry theirs at their own nodes
    mesh = sr.path_mesh([("line", {"length": 1.0}, 4),
                         ("arc", {"radius": 1.0, "angle": np.pi / 2}, 4)])
    beam = sr.Beam(mesh, sr.Section(1e3, 1e3, 1e3, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    coarse = coarsen_model(model).beams[0]
    refined = refine_model(model, {beam: np.arange(beam.nelems)}).beams[0]
    for new in (coarse, refined):
        cg = new.mesh.curve_geometry
        assert cg.reference.shape == (3, new.nnodes)
        g3 = rot.to_matrix(new.frames)[:, 2]  # (3, 3, nnodes): the third column
        np.testing.assert_allclose(cg.reference, g3, atol=1e-12)
