"""Hard paths: jumps across a sharp law, located peaks and limit points, loops.

Issue 14, items 4-6: a path follower that is right or says why.
"""

import time

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from test_path import SnapBackTruss

import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest, build_shear_test, run_shear_test
from skfem_reissner.solvers.path import ArcLengthSettings, follow_path

# a short bonded patch (1 mm, two elements) between compliant adherends
# (0.5 mm, E = 2e4) with a sharp adhesive (w = 1e-3 d0): the bond fails from
# its ends in a few jumps and the path snaps back from the peak to an imposed
# displacement near d0
SHARP = ShearTest(overlap=1.0, thickness=0.5, E=2e4, w=5e-5, nelems=100, pull=3.0)


def _sharp_path(**arc):
    model, lower, _upper = build_shear_test(SHARP)
    r = sr.solve_path(model, initial_increment=SHARP.initial_increment,
                      max_arc_length=SHARP.max_arc_length, max_steps=SHARP.max_steps,
                      monitor=lambda pt: -pt.reaction(lower, "start")[0], **arc)
    force = np.array([-r.reaction(lower, "start", s)[0] for s in range(len(r.load_factors))])
    return r, force


def test_sharp_law_jump_is_cut_back_and_the_path_followed():
    # without the bound on the state change (the follower as it was) a step
    # leaves the path after the peak: the imposed displacement runs down to
    # -1 on a branch that never comes back
    r, force = _sharp_path(max_state_change=np.inf)
    assert not r.converged and "fell below" in r.message
    assert len(r.limit_points) == 1
    # with it: peak, snap-back to an imposed displacement near d0, return
    r, force = _sharp_path()
    assert r.converged, r.message
    # the peak first, the last turning point the return once the bond is gone
    assert len(r.limit_points) >= 2 and r.located_limits[0].kind == "maximum"
    u_min = r.located_limits[-1].load_factor * SHARP.pull
    assert r.located_limits[-1].kind == "minimum" and 0.0 < u_min < 2 * SHARP.d0
    assert abs(force[-1]) < 1e-8 * force.max()
    peak = max(loc.value for loc in r.located_extrema if loc.kind == "maximum")
    # the located peak is above every path point and below the uniform-shear
    # bound k L (d_p - w/2): the shear lag loads the bond ends first (about 11 %
    # below it on two elements, 18 % on four)
    assert peak >= force.max()
    law_peak = sr.laws.TanhAdhesive(SHARP.k, SHARP.d0, SHARP.w).peak()[1]
    assert 0.7 < peak / (SHARP.k * SHARP.overlap * law_peak) < 0.95


class SteppedTruss(SnapBackTruss):
    """The truss with a state variable that steps when the apex passes v = 0.3
    (a discontinuity no step can resolve), measured by ``state_change``."""

    def state_change(self, old, new):
        flip = (old[0] < 0.3) != (new[0] < 0.3)
        return (10.0 if flip else 0.0), "the apex flag"


def test_jump_that_cannot_be_resolved_is_reported():
    arc = ArcLengthSettings(initial_increment=0.02, max_steps=2000, max_arc_length=2.0)
    _, _, _, ok, msg = follow_path(SteppedTruss(), np.zeros(1), arc, 25)
    assert not ok
    assert msg.startswith("the path jumps at load factor")
    assert "the apex flag" in msg and "refine the mesh" in msg
    # without the hook the same path is followed to the end
    _, _, _, ok, msg = follow_path(SnapBackTruss(), np.zeros(1), arc, 25)
    assert ok, msg


def test_shear_test_peak_located_to_the_converged_path():
    # default controls against a path five times finer, up to past the peak
    # (its own located peak; its largest sampled point is below it by the
    # sampling error). At the default 100 elements: benchmarks/bench_path.py
    coarse = run_shear_test(ShearTest(nelems=24))
    assert coarse.result.converged and coarse.peak_located
    fine = run_shear_test(ShearTest(nelems=24, initial_increment=0.004, max_arc_length=1.0,
                                    max_steps=300))
    ref = fine.peak[0]
    assert fine.force.max() <= ref * (1 + 1e-12)
    assert fine.force.max() == pytest.approx(ref, rel=1e-3)
    assert coarse.peak[0] == pytest.approx(ref, rel=1e-6)
    # the sampled path peak alone is far off (the path is only sampled)
    assert abs(coarse.force.max() / ref - 1) > 1e-5
    # the limit points keep their public form (step indices) and each one is
    # located next to its step (the bound on the state change lets the path
    # show the points of the bond breaking one by one: more than two)
    r = coarse.result
    assert len(r.limit_points) >= 2 and len(r.located_limits) == len(r.limit_points)
    for step, loc in zip(r.limit_points, r.located_limits):
        assert abs(loc.after_step - step) <= 1


N_ARCH = 20


def _arch(control=None):
    """Shallow clamped arch (R = 100, 0.4 rad, section 1 x 1) under a
    central point load; or with the central deflection prescribed."""
    mesh = sr.arc_mesh(radius=100.0, angle=0.4, nelems=N_ARCH)
    beam = sr.Beam(mesh, sr.Section.rectangle(width=1.0, height=1.0, E=1e4, nu=0.3))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.clamp(beam, "end")
    if control is None:
        model.force(beam, N_ARCH // 2, [0.0, 10.0, 0.0])
    else:
        model.prescribe(beam, N_ARCH // 2, displacement=[None, control, None])
    return model, beam


def test_arch_limit_load_located_to_the_discrete_limit():
    model, beam = _arch()
    r = sr.solve_path(model, initial_increment=0.05, max_steps=400)
    assert r.converged, r.message
    assert len(r.limit_points) == 2
    top = r.located_limits[0]
    assert top.kind == "maximum" and top.located
    # the limit point is a maximum of the load along the path: with the
    # central deflection prescribed (no limit point there) the reaction is
    # maximised over the deflection by Brent's method
    v_top = top.point.displacements(beam)[1, N_ARCH // 2]

    def load(v):
        m, b = _arch(v)
        out = sr.solve(m, steps=4)
        assert out.converged, out.message
        return out.reaction(b, N_ARCH // 2)[1] / 10.0

    ref = minimize_scalar(lambda v: -load(v), bracket=(0.9 * v_top, v_top, 1.1 * v_top),
                          tol=1e-10)
    assert top.load_factor == pytest.approx(-ref.fun, rel=1e-6)
    assert top.load_factor >= r.load_factors[: top.after_step + 2].max()


def test_truss_limit_points_located_against_the_closed_form():
    truss = SnapBackTruss()
    located = []
    arc = ArcLengthSettings(initial_increment=0.02, max_steps=2000, max_arc_length=2.0)
    _, _, limits, ok, msg = follow_path(truss, np.zeros(1), arc, 25, on_located=located.append)
    assert ok, msg
    assert len(limits) == 2 and [loc.kind for loc in located] == ["maximum", "minimum"]

    def U(v):
        return v + truss.P(v) / truss.ks

    vs = np.linspace(0, 2 * truss.h, 20001)
    turn = np.flatnonzero(np.diff(np.sign(np.diff(U(vs)))))
    for t, loc in zip(turn, located):
        sign = 1.0 if loc.kind == "maximum" else -1.0
        ref = minimize_scalar(lambda v, s=sign: -s * U(v), bracket=(vs[t - 10], vs[t], vs[t + 10]),
                              tol=1e-12)
        assert loc.located
        assert loc.load_factor * truss.U1 == pytest.approx(U(ref.x), rel=1e-8)


def test_coarse_shear_test_stops_on_its_loop_with_a_message():
    # 12 elements per beam: bond points that break and rebond one by one;
    # the follower switches branches and comes back to an earlier limit point
    t0 = time.perf_counter()
    out = run_shear_test(ShearTest(nelems=12))
    elapsed = time.perf_counter() - t0
    r = out.result
    assert not r.converged
    assert "loop" in r.message and "refine the mesh" in r.message
    assert len(r.load_factors) < 600
    # bounded: the stop comes at step ~300 instead of 3000 steps without end
    assert elapsed < 600
