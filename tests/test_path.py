"""Arc-length path following: a snap-back with a closed-form path, and beams."""

import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner.solvers.path import ArcLengthSettings, follow_path


class SnapBackTruss:
    """Von Mises truss (two bars, apex height h, half span a) pushed down
    through a soft series spring whose far end is the control (U = lam * U1).

    Equilibrium of the apex (v downwards): P(v) = k_s (U - v) with
    P(v) = -2 N (h - v) / l, N = EA (l / L0 - 1), l = sqrt(a^2 + (h - v)^2).
    The path U(v) = v + P(v) / k_s turns back (snap-back) for a soft spring.
    """

    def __init__(self, EA=1.0, a=1.0, h=0.5, ks=0.02, U1=4.0):
        self.EA, self.a, self.h, self.ks, self.U1 = EA, a, h, ks, U1
        self.L0 = np.hypot(a, h)

    def P(self, v):
        length = np.hypot(self.a, self.h - v)
        return -2.0 * self.EA * (length / self.L0 - 1.0) * (self.h - v) / length

    def dP(self, v, eps=1e-7):
        return (self.P(v + eps) - self.P(v - eps)) / (2 * eps)

    def residual(self, v, lam):
        return self.P(v) - self.ks * (lam * self.U1 - v)

    # -- protocol of follow_path --
    def converged(self, state, lam, it, dprev):
        r = self.residual(state[0], lam)
        ok = it > 0 and abs(r) < 1e-12 and dprev is not None and dprev < 1e-12
        return {"r": r}, ok, ""

    def solve_ab(self, state, lin):
        k = self.dP(state[0]) + self.ks
        return np.array([-lin["r"] / k, 0.0]), np.array([self.ks * self.U1 / k, self.U1])

    def norm_part(self, v):
        return v

    def update(self, state, lin, dx):
        return state + dx[:1], abs(dx[0])

    def newton(self, state, lam, lam_from=None):
        v = state.copy()
        for it in range(50):
            r = self.residual(v[0], lam)
            if abs(r) < 1e-13:
                return v, it, True, "converged"
            v[0] -= r / (self.dP(v[0]) + self.ks)
        return v, 50, False, "no convergence"


@pytest.mark.parametrize("constraint", ["cylindrical", "normal-plane"])
def test_arc_length_follows_closed_form_snap_back(constraint):
    truss = SnapBackTruss()
    points = []

    def record(state, lam, its, lin):
        points.append((state[0], lam))

    arc = ArcLengthSettings(initial_increment=0.02, constraint=constraint, max_steps=2000,
                            max_arc_length=2.0)
    _state, lam, limits, ok, msg = follow_path(truss, np.zeros(1), arc, 25, record)
    assert ok, msg
    v, lam = np.array(points).T
    # every point lies on the closed-form path U(v) = v + P(v)/k_s
    U = lam * truss.U1
    assert np.abs(U - (v + truss.P(v) / truss.ks)).max() < 1e-10
    # the path is followed through the snap-back: the control displacement
    # decreases over a stretch, while the apex keeps going down
    assert np.any(np.diff(lam) < 0)
    assert np.all(np.diff(v) > 0)
    assert v[-1] > 2 * truss.h  # snapped through
    assert len(limits) == 2  # a maximum and a minimum of U
    # the closed form's turning points of U(v)
    vs = np.linspace(0, 2 * truss.h, 200001)
    Uc = vs + truss.P(vs) / truss.ks
    turn = np.flatnonzero(np.diff(np.sign(np.diff(Uc))))
    # the computed turning point is the path point nearest to it (steps ~ ds)
    assert U[limits[0]] == pytest.approx(Uc[turn[0]], abs=0.1)
    assert U[limits[1]] == pytest.approx(Uc[turn[1]], abs=0.1)


def test_solve_path_load_control_matches_newton():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 16), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, -3.0, 0.0])
    path = sr.solve_path(model, initial_increment=0.1)
    assert path.converged and path.load_factors[-1] == 1.0
    assert np.all(np.diff(path.load_factors) > 0) and not path.limit_points
    direct = sr.solve(model)
    assert np.abs(path.positions(beam) - direct.positions(beam)).max() < 1e-10


def test_solve_path_displacement_control_reaction():
    L, EI = 1.0, 2.0
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [L, 0, 0], 32), sr.Section(1e6, 1e6, 1e6, 1, EI, EI))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.prescribe(beam, "end", displacement=[None, 1e-5, None])
    path = sr.solve_path(model, initial_increment=0.25)
    assert path.converged
    for step in range(1, len(path.load_factors)):
        lam = path.load_factors[step]
        assert path.displacements(beam, step)[1, -1] == pytest.approx(lam * 1e-5, rel=1e-9)
        assert path.reaction(beam, "end", step)[1] == pytest.approx(
            3 * EI * lam * 1e-5 / L**3, rel=2e-3)


def test_solve_path_rejects_bad_input():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    with pytest.raises(ValueError, match="nothing"):
        sr.solve_path(model)
    model.force(beam, "end", [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="constraint"):
        sr.solve_path(model, constraint="sphere")
    with pytest.raises(TypeError, match="unknown settings"):
        sr.solve_path(model, arclength=1.0)


def test_progress_is_reported_for_every_step():
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, -3.0, 0.0])
    seen = []
    result = sr.solve(model, steps=3, progress=lambda *a: seen.append(a))
    assert [s[0] for s in seen] == list(range(len(result.load_factors)))
    assert seen[-1][1] == 1.0


def _arch(lam=1.0, n=16):
    """A shallow pinned arch (radius 10, opening 0.4 rad, rise 0.2) under its own
    weight and a point load at the crown, both scaled by ``lam``."""
    a = 0.2
    mesh = sr.arc_mesh(10.0, 2 * a, n, tangent=(np.cos(a), np.sin(a), 0), normal=(0, 0, -1))
    beam = sr.Beam(mesh, sr.Section(1e4, 1e4, 1e4, 50.0, 100.0, 100.0))
    model = sr.Model([beam])
    model.pin(beam, "start")
    model.pin(beam, "end")
    model.fix(beam, "start", [3, 4])
    model.distributed_force(beam, [0.0, -5.0 * lam, 0.0])
    model.force(beam, n // 2, [0.0, -20.0 * lam, 0.0])
    return model, beam


def test_arc_length_with_distributed_loads_through_a_snap_through():
    model, _ = _arch()
    r = sr.solve_path(model, max_load_factor=3.0)
    assert r.converged, r.message
    lam = np.asarray(r.load_factors)
    # the load factor turns at the snap-through and then rises to the end
    assert len(r.located_limits) >= 1 and np.any(np.diff(lam) < 0)
    assert lam[-1] == pytest.approx(3.0)
    assert 0.4 < r.located_limits[0].load_factor < 0.6
    # the load factor's derivative of the self-weight enters the predictor and the
    # corrector (through the condensation): a few corrector iterations per point
    assert max(r.iterations[1:]) <= 5
    # every point is the equilibrium that load control reaches at its load factor
    # (before the limit on the primary branch, at the end on the snapped-through one)
    for i in (5, 10, len(r.states) - 1):
        ref_model, ref_beam = _arch(float(lam[i]))
        ref = sr.solve(ref_model)
        assert ref.converged
        assert np.abs(ref.positions(ref_beam) - r.states[i].positions).max() < 1e-9
