"""Invariants of the compiled Newton iteration (solver.DiscreteSystem and its glue).

The Newton loop gathers, sums, tests and updates in compiled passes over
arrays laid out once per model and reused between iterations and solves
(``DiscreteSystem._kernel_arrays``, the planned band sweep of ``Assembler``).
These tests hold each pass against the numpy formula it replaced and check
that reused buffers never leak from one model or solve into another.
"""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.beam.geometry import closure_rank_loss
from skfem_reissner.math import rotations as rot
from skfem_reissner.solvers.iteration import _linearize, _recover, _residual_check
from skfem_reissner.solvers.state import State, apply_increment
from skfem_reissner.solvers.system import DiscreteSystem

BEND_SECTION = sr.Section(1e7, 5e6, 5e6, 5e6 / 6, 1e7 / 12, 1e7 / 12)


def _bend(n, force=600.0):
    beam = sr.Beam(sr.arc_mesh(100.0, np.pi / 4, n), BEND_SECTION)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, force])
    return beam, model


def _random_state(comp, rng, scale=1e-2):
    """A state near the initial one: every unknown perturbed, quaternions unit."""
    s = comp.initial
    q = rot.multiply(rot.from_rotation_vector(scale * rng.standard_normal(s.positions.shape)),
                     s.quaternions)
    return State(s.positions + scale * rng.standard_normal(s.positions.shape), q,
                 *(scale * rng.standard_normal(s.strains.shape) for _ in range(4)))


def test_locked_elements_as_closure_rank_loss():
    # |phi| at, near and away from multiples of 2 pi, and zero: the gathered
    # flags are closure_rank_loss's (the same formula, so exactly equal)
    _, model = _bend(6)
    comp = DiscreteSystem(model)
    L = comp.geometry.length
    K0 = comp.geometry.curvature
    turns = np.array([0.0, 1.0, 1.0 + 1e-3, 2.0 - 1e-4, 0.5, 3.0])
    axis = np.array([0.0, 0.6, 0.8])
    kappa = (2 * np.pi * turns / L)[:, None] * axis - K0
    state = State(comp.initial.positions, comp.initial.quaternions, np.zeros((3, 6)),
                  np.ascontiguousarray(kappa.T), np.zeros((3, 6)), np.zeros((3, 6)))
    comp.element_system(state, 0.0)
    locked = comp._kernel_arrays["ends"][8]
    assert locked.tolist() == closure_rank_loss(comp.geometry, kappa).tolist()
    assert locked.tolist() == [False, True, True, True, False, True]


@pytest.mark.parametrize("dlam", [0.0, 0.3])
def test_update_as_apply_increment(dlam):
    # the compiled recovery and update against the numpy formulas of
    # _recover before it was compiled: dy = -(X[:, :, 12] + X[:, :, :12] dx_e)
    # - dlam Z and apply_increment; both sum the same products in other
    # orders, so they agree to a few ulps of the entries (1e-13 relative)
    rng = np.random.default_rng(3)
    beam, model = _bend(5)
    model.distributed_force(beam, [0.0, 1.0, 2.0])
    comp = DiscreteSystem(model)
    state = _random_state(comp, rng)
    lin = _linearize(comp, state, 0.5, load_rates=True)
    dx = 1e-2 * rng.standard_normal(model.ndofs)
    new, (dr, dt) = _recover(comp, state, lin, dx, dlam)
    dy = -(lin.X[:, :, 12] + np.einsum("nij,nj->ni", lin.X[:, :, :12], dx[comp.edofs]))
    dy -= dlam * lin.rate_interior
    ref = apply_increment(state, dx.reshape(-1, 6).T, dy.T)
    for name in State.__dataclass_fields__:
        a, b = getattr(new, name), getattr(ref, name)
        assert a.shape == b.shape
        assert np.allclose(a, b, rtol=1e-13, atol=1e-13 * np.abs(b).max()), name
    d6 = dx.reshape(-1, 6)
    assert (dr, dt) == (np.abs(d6[:, :3]).max(), np.abs(d6[:, 3:]).max())
    # the update writes new arrays: the state it started from is unchanged
    assert new.positions is not state.positions
    assert np.array_equal(state.positions,
                          _recover(comp, state, lin, np.zeros(model.ndofs))[0].positions)


def _reference_maxima(comp, state, lin, targets):
    """The largest entries of _residual_check as numpy computed them."""
    F6, R6, fr = lin.F.reshape(-1, 6), lin.R.reshape(-1, 6), comp.free.reshape(-1, 6)
    Rfree6 = np.where(comp.free, lin.R, 0.0).reshape(-1, 6)
    Lc = comp.geometry.length[:, None]
    t6 = np.abs(targets).reshape(-1, 6)

    def arg(a):
        a = np.abs(a).ravel()
        return float(a.max()), int(np.argmax(a))

    return {
        "scales": [np.abs(F6[:, :3]).max(), np.abs(F6[:, 3:]).max(),
                   np.abs(np.where(fr[:, :3], 0.0, R6[:, :3])).max(),
                   np.abs(np.where(fr[:, 3:], 0.0, R6[:, 3:])).max(),
                   np.abs(state.forces).max(), np.abs(state.moments).max(),
                   t6[:, :3].max(), t6[:, 3:].max()],
        "rows": [arg(Rfree6[:, :3]), arg(Rfree6[:, 3:]), arg(lin.g[:, 12:15] / Lc),
                 arg(lin.g[:, 15:18] / Lc), arg(lin.g[:, 18:21] / Lc), arg(lin.g[:, 21:24])],
    }


def test_residual_norms_as_numpy():
    # every maximum and its index exactly as numpy's max / argmax (the same
    # numbers compared, no arithmetic), with a prescribed displacement and
    # rotation so that reactions and targets are not zero
    rng = np.random.default_rng(5)
    beam, model = _bend(7)
    model.prescribe(beam, "end", displacement=[np.nan, 2.0, np.nan])
    comp = DiscreteSystem(model)
    state = _random_state(comp, rng)
    lin = _linearize(comp, state, 0.4)
    settings = sr.NewtonSettings()
    _, _, targets, _ = _residual_check(comp, state, 0.4, lin, settings, 0.0)
    ref = _reference_maxima(comp, state, lin, targets)
    v, at = comp._kernel_arrays["norms"]
    assert v[[0, 1, 2, 3, 4, 5, 10, 11]].tolist() == ref["scales"]
    assert v[[6, 7, 8, 9, 12, 13]].tolist() == [r[0] for r in ref["rows"]]
    assert at.tolist() == [r[1] for r in ref["rows"]]
    assert ref["scales"][2] > 0 and ref["scales"][6] > 0  # a reaction and a target
    # the worst residual, put into words on demand, names a beam's element or node
    assert "times its tolerance" in lin.worst


def test_residual_norms_nan_propagates():
    _, model = _bend(3)
    comp = DiscreteSystem(model)
    state = comp.initial
    lin = _linearize(comp, state, 0.5)
    lin.R[6 * 2 + 1] = np.nan  # node 2, a free force row: the first part of the test
    scaled, *_ = _residual_check(comp, state, 0.5, lin, sr.NewtonSettings(), 0.0)
    assert np.isnan(scaled)
    assert "force residual at" in lin.worst and "node 2 (r^2)" in lin.worst


def test_buffers_do_not_leak_between_models_and_solves():
    # the kernel buffers and the planned sweep are reused inside a solve;
    # solves of other models in between, and repeated solves, must give
    # bit-identical results
    beam_a, model_a = _bend(4)
    first = sr.solve(model_a, steps=4)
    _, model_b = _bend(9, force=300.0)
    other = sr.solve(model_b, steps=2)
    again = sr.solve(model_a, steps=4)
    assert first.converged and other.converged and again.converged
    assert first.iterations == again.iterations
    for s1, s2 in zip(first.states, again.states):
        for name in State.__dataclass_fields__:
            assert np.array_equal(getattr(s1, name), getattr(s2, name))
    assert np.array_equal(first.reactions_list[-1], again.reactions_list[-1])
    # the stored states are their own arrays, not the iteration's buffers
    ends = first._compiled._kernel_arrays["ends"]
    for st in first.states:
        for name in State.__dataclass_fields__:
            assert not any(np.shares_memory(getattr(st, name), e) for e in ends)
    # Bathe-Bolourchi tip at P = 600 on 4 elements: the coarse mesh's value
    # (about 0.6 % from the converged (47.15, 15.68, 53.47)), as on main
    tip = first.positions(beam_a)[:, -1]
    assert np.allclose(tip, [47.479, 15.791, 52.905], atol=2e-3)


def test_planned_sweep_reads_the_current_values():
    # Assembler.solve plans the sweep for the kernel's buffer once; refilled
    # with other values, the same array must give the new solution
    from skfem_reissner.linalg.assembly import Assembler

    _, model = _bend(6)
    comp = DiscreteSystem(model)
    K = comp.element_system(comp.initial, 0.0)[1]
    asm = comp.assembler
    rhs = np.linspace(1.0, 2.0, asm.nfree)
    x1 = asm.solve(K, rhs)
    assert asm._plan_kept[0] is K
    K *= 2.0
    x2 = asm.solve(K, rhs)
    fresh = Assembler([comp.edofs], model.ndofs, comp.free)
    x3 = fresh.solve(K.copy(), rhs)  # another array: the plan is not used
    # the same LU on values scaled by 2: halved to round-off (1e-12 relative,
    # the condition number of the bend's tangent is about 1e4)
    assert np.allclose(x2, 0.5 * x1, rtol=1e-12, atol=0.0)
    assert np.array_equal(x2, x3)


@pytest.mark.parametrize("max_iterations", [25, 2])
def test_fused_iteration_as_general_path(max_iterations):
    # a small model of beams alone runs the Newton loop of a load step compiled
    # whole (_FusedIteration.newton): the passes of the general path in the
    # same order, so iterates, histories and messages are the same to the
    # bit, converged (25) or not (2 iterations for the whole load in one step)
    from skfem_reissner.solvers.newton import _newton

    _, model = _bend(5)
    model.distributed_force(model.beams[0], [0.0, 0.0, 1.0])
    fused, general = DiscreteSystem(model), DiscreteSystem(model)
    general.__dict__["_fused"] = None  # the cached property, switched off
    assert fused._fused is not None
    settings = sr.NewtonSettings(max_iterations=max_iterations)
    a = _newton(fused, fused.initial, 1.0, settings, 0.0)
    b = _newton(general, general.initial, 1.0, settings, 0.0)
    assert a[1:3] == b[1:3] and a[4:6] == b[4:6]  # iterations, converged, history, message
    assert a[2] == (max_iterations == 25)
    if not a[2]:
        assert a[5].startswith("no convergence in 2 iterations; largest residual: ")
    for name in State.__dataclass_fields__:
        assert np.array_equal(getattr(a[0], name), getattr(b[0], name))
    if a[2]:
        assert np.array_equal(a[3], b[3])  # reactions


def test_fused_iteration_only_where_it_applies():
    # prescribed motions, follower loads or 256 elements and more take the general path
    _, model = _bend(4)
    assert DiscreteSystem(model)._fused is not None
    _, prescribed = _bend(4)
    prescribed.prescribe(prescribed.beams[0], "end", displacement=[np.nan, 1.0, np.nan])
    assert DiscreteSystem(prescribed)._fused is None
    _, follower = _bend(4)
    follower.force(follower.beams[0], "end", [0.0, 1.0, 0.0], follower=True)
    assert DiscreteSystem(follower)._fused is None
    _, large = _bend(256)
    assert DiscreteSystem(large)._fused is None


def test_compiled_newton_loop_is_the_pass_by_pass_loop():
    # the whole Newton loop of a load step in one compiled call
    # (_FusedIteration.newton, passes._beam_newton) gives the iterates of the
    # pass-by-pass loop to the bit: the same passes, tests and order
    from skfem_reissner.solvers.newton import _newton

    _, model = _bend(5)
    model.distributed_force(model.beams[0], [0.0, 0.0, 1.0])
    fused, general = DiscreteSystem(model), DiscreteSystem(model)
    general.__dict__["_fused"] = None
    settings = sr.NewtonSettings()
    state, lam_from = fused.initial, 0.0
    for lam in (0.4, 0.8, 1.0):
        a = fused._fused.newton(state, lam, settings)
        b = _newton(general, state, lam, settings, lam_from)
        assert a is not None and a[2] and b[2]
        assert a[1] == b[1] >= 2 and a[4] == b[4] and a[5] == b[5] == "converged"
        assert np.array_equal(a[3], b[3])
        for name in State.__dataclass_fields__:
            assert np.array_equal(getattr(a[0], name), getattr(b[0], name))
        state, lam_from = a[0], lam


@pytest.mark.parametrize("where, words", [
    ("strain", "moment residual at beam node 2 (theta^1)"),
    ("position", "element position closure residual at beam element 1 (component 2)")])
def test_compiled_newton_loop_words_a_non_finite_residual_as_the_general_loop(where, words):
    # a NaN in the state: the compiled loop stops at once, with the general
    # loop's iterations, history and words, which name the residual the NaN
    # reached first (not one whose scale it made NaN): a strain of element 2
    # reaches the moment rows of its end node 2, a position of node 2 the
    # closure of element 1, which ends there
    from skfem_reissner.solvers.newton import _newton

    _, model = _bend(4)
    fused, general = DiscreteSystem(model), DiscreteSystem(model)
    general.__dict__["_fused"] = None
    s = fused.initial
    bad = State(s.positions.copy(), s.quaternions, s.strains.copy(), s.curvatures,
                s.forces, s.moments)
    (bad.strains if where == "strain" else bad.positions)[1, 2] = np.nan
    a = _newton(fused, bad, 0.5, sr.NewtonSettings(), 0.0)
    b = _newton(general, bad, 0.5, sr.NewtonSettings(), 0.0)
    assert not a[2] and a[1] == b[1] == 0 and a[5] == b[5]
    assert np.isnan(a[4]).tolist() == np.isnan(b[4]).tolist() == [True]  # the history
    assert a[5].startswith(f"non-finite residual ({words}, nan times its tolerance)")


def test_compiled_newton_loop_words_a_zero_pivot():
    # the sweep's zero pivot (its info) comes back in the general loop's words,
    # "singular tangent (zero pivot at free dof i)", with the history so far:
    # here the sweep is given zero blocks in place of the element kernel's
    _, model = _bend(3)
    comp = DiscreteSystem(model)
    fused = comp._fused
    head, tail = fused.sweep
    K = fused.outputs[1]
    assert head[5][0] is K  # the planned sweep reads the element kernel's blocks
    fused.sweep = (head[:5] + ((np.zeros_like(K),),) + head[6:], tail)
    out = fused.newton(comp.initial, 0.5, sr.NewtonSettings())
    assert not out[2] and out[1] == 0 and len(out[4]) == 1
    assert out[5].startswith("singular tangent (zero pivot at free dof 0)")
    fused.sweep = (head, tail)
    assert fused.newton(comp.initial, 0.5, sr.NewtonSettings())[2]


@pytest.mark.parametrize("where", [0, 6, 8, 9, 12, 13])
def test_residual_test_propagates_nan_from_any_part(where):
    # a NaN in any largest entry (scale or residual) makes the scaled
    # residual NaN, whatever the order of the parts (no finite maximum that
    # skipped it)
    from skfem_reissner.solvers import passes

    v = np.full(14, 1e-3)
    v[where] = np.nan
    parts = np.empty(6)
    scaled, at_floor, _, worst = passes._residual_test(
        v, 1.0, 0.0, 0.0, 1.0, 1e-10, 1e-10, 1e-10, 1e-10, 0.0, 1.0, 0.1, parts)
    assert np.isnan(scaled) and not at_floor
    # a NaN residual is the worst part (where the NaN is), a NaN scale the first
    assert worst == {0: 0, 6: 0, 8: 2, 9: 3, 12: 4, 13: 5}[where]
    v[where] = 1e-3
    v[8] = 2e-3  # the element force rows: twice the nodal force rows
    scaled, at_floor, _, worst = passes._residual_test(
        v, 1.0, 0.0, 0.0, 1.0, 1e-10, 1e-10, 1e-10, 1e-10, 0.0, 1.0, 0.1, parts)
    # force scale 1e-3 (the loads, reactions and end forces): the element force
    # part is 2e-3 / (1e-10 * 1e-3), the largest, ahead of the nodal one (1e10)
    assert worst == 2 and scaled == parts[2] == pytest.approx(2e10)
    assert parts[0] == pytest.approx(1e10) and parts[4] == pytest.approx(1e7)
    assert not at_floor  # far above the round-off of these magnitudes


def test_a_clamp_on_every_beam_holds_every_rigid_mode():
    # the mechanism check's shortcut (a node with all six dofs held on every
    # beam) agrees with its rank test: the support rows then have full rank
    from skfem_reissner.solvers.system import _mechanism_message, _rigid_modes

    _, model = _bend(3)
    other = sr.Beam(sr.line_mesh([0, 1, 0], [1, 1, 0], 2), BEND_SECTION)
    model = sr.Model([model.beams[0], other])
    model.clamp(model.beams[0], "start")
    model.clamp(other, "end")
    comp = DiscreteSystem(model)
    C = _rigid_modes(model, comp)[0]
    assert np.linalg.matrix_rank(C) == 12
    assert _mechanism_message(model, comp) == ""
    model2 = sr.Model([model.beams[0], other])
    model2.clamp(model2.beams[0], "start")
    model2.fix(other, "end", ["r^1", "r^2", "r^3", "theta^1", "theta^2"])
    assert "rotation about axis" in _mechanism_message(model2, DiscreteSystem(model2))


@pytest.mark.parametrize("lam_state", [None, 0.3])
def test_a_held_rotation_targets_the_initial_frame(lam_state):
    # a prescribed rotation of zero (a held rotation) aims at the initial frame
    # at every load factor: the shortcut of DiscreteSystem.targets gives the
    # general path's formula, exp(lam 0) o q0 and the shortest rotation to it
    _, model = _bend(4)
    beam = model.beams[0]
    model.prescribe(beam, "end", rotation=[0.0, 0.0, 0.0])
    comp = DiscreteSystem(model)
    state = _random_state(comp, np.random.default_rng(3), scale=0.3)
    node = comp.rot_nodes[0][0]
    d = comp.targets(0.7, state, lam_state)
    q0, q = comp.initial.quaternions[:, node], state.quaternions[:, node]
    qt = rot.multiply(rot.from_rotation_vector(np.zeros(3)), q0)
    expected = rot.to_rotation_vector(rot.multiply(qt, rot.conjugate(q)), shortest=True)
    assert np.allclose(d[6 * node + 3:6 * node + 6], expected, rtol=0, atol=1e-15)
    assert np.linalg.norm(expected) > 0.1  # the random state is off the target


@pytest.mark.parametrize("loaded", [True, False])
def test_tolerances_far_below_double_precision_converge_to_round_off(loaded):
    # tolerance times a scale may underflow (1e-300 of a model without loads):
    # the test takes the smallest normal double instead of dividing 0 by 0, and
    # the step converges at the round-off floor; subnormal tolerances, whose
    # scaled residuals overflow, are refused by name
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    if loaded:
        model.force(beam, "end", [0.0, 0.1, 0.0])
    tight = {name: 1e-300 for name in ("force_tol", "moment_tol", "displacement_tol",
                                       "rotation_tol")}
    r = sr.solve(model, **tight)
    assert r.converged, r.message
    ref = sr.solve(model)
    assert np.allclose(r.positions(beam), ref.positions(beam), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r"force_tol must be at least 2\.23e-308.*1e-320"):
        sr.NewtonSettings(force_tol=1e-320)
