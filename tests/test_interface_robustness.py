"""Floating-point trouble in the interface passes is a failed iteration, not a crash.

A diverging Newton iterate can make the interface arithmetic fail (a closure
mismatch of half a turn divides by zero in the end-force correction, a law
overflows). The compiled passes compute with numpy's error model and report
a non-finite result as a :class:`FloatingPointError`, which the solver takes
as a failed iteration: it cuts the load step, as it does for the numpy path.
"""

import numpy as np
import pytest
from numpy_interfaces import contribute as numpy_contribute

import skfem_reissner as sr
from skfem_reissner.interface import interfaces
from skfem_reissner.interface.laws import Linear


def _pair(law=None, n=4):
    sec = sr.Section(50, 40, 30, 5, 4, 3)
    a = sr.Beam(sr.line_mesh([0, 0.05, 0], [1, 0.05, 0], n), sec)
    b = sr.Beam(sr.line_mesh([0, -0.05, 0], [1, -0.05, 0], n), sec)
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.clamp(b, "start")
    model.interface(a, b, law or Linear([3.0, 5.0, 7.0]), offset_a=[-0.05, 0],
                    offset_b=[0.05, 0])
    return model


def _contribute(model, state):
    from skfem_reissner.solvers.system import DiscreteSystem

    comp = DiscreteSystem(model)
    _, K, _, X = comp.element_system(comp.initial, 1.0)
    return comp.interfaces[0].contribute(comp, state, X, None, K.copy())


def _initial(model):
    from skfem_reissner.solvers.system import DiscreteSystem

    s = DiscreteSystem(model).initial
    return type(s)(*(np.array(v, copy=True) for v in (s.positions, s.quaternions, s.strains,
                                                       s.curvatures, s.forces, s.moments)))


def test_kinematics_pass_reports_non_finite_state():
    model = _pair()
    state = _initial(model)
    state.strains[:, 1] = np.nan
    with pytest.raises(FloatingPointError, match="point kinematics"):
        _contribute(model, state)


def test_element_pass_reports_division_by_zero():
    """A half-turn closure mismatch (scalar part exactly 0) divides by zero in
    the closed-form inverse of the end-force solve: inf / nan, reported."""
    model = _pair()
    state = _initial(model)
    # straight elements along x: identity frames, zero curvature; node 1 of
    # layer A turned by pi about x makes element 0 mismatch by exactly half a turn
    assert np.allclose(state.quaternions[:, 1], [1, 0, 0, 0])
    state.quaternions[:, 1] = [0.0, 1.0, 0.0, 0.0]
    with pytest.raises(FloatingPointError, match="end-force"):
        _contribute(model, state)


class _Overflowing:
    """A linear law whose stiffness overflows (inf) beyond a gap of 1e-3."""

    def __init__(self, k):
        self.base = Linear(k)

    def traction(self, gap, history=None):
        t, dt = self.base.traction(gap, history)
        big = np.linalg.norm(gap, axis=1) > 1e-3
        return t, np.where(big[:, None, None], np.inf, dt)

    def initial_history(self, npoints):
        return None

    def updated_history(self, gap, history):
        return None


def test_pair_pass_reports_non_finite_law_tangent():
    model = _pair(_Overflowing([3.0, 5.0, 7.0]))
    state = _initial(model)
    state.positions[2, 5:] += 0.01  # layer B moved: gaps of 0.01
    with pytest.raises(FloatingPointError, match="pair"):
        _contribute(model, state)


def _issue_pair():
    # a stiff y-stacked pair under a large z load (deflection ~0.47 L): the
    # first full step diverges through a half-turn closure mismatch
    sec = sr.Section(8.0, 800.0, 800.0, 3.2e-4, 8e-4 / 3, 3.2e-3 / 3)
    a = sr.Beam(sr.line_mesh((0, 0.02, 0), (1, 0.02, 0), 32), sec)
    b = sr.Beam(sr.line_mesh((0, -0.02, 0), (1, -0.02, 0), 32), sec)
    m = sr.Model([a, b])
    m.clamp(a, "start")
    m.clamp(b, "start")
    m.interface(a, b, Linear(8e8), offset_a=[-0.02, 0], offset_b=[0.02, 0])
    m.force(a, "end", [0, 0, 5e-4])
    m.force(b, "end", [0, 0, 5e-4])
    return m, a


@pytest.mark.parametrize("compiled", [True, False])
def test_diverging_iterate_cuts_the_step(compiled, monkeypatch):
    if not compiled:  # the numpy oracle of the interface passes in their place
        monkeypatch.setattr(interfaces.CompiledInterface, "contribute", numpy_contribute)
    model, a = _issue_pair()
    result = sr.solve(model)
    assert result.converged
    assert len(result.load_factors) > 1  # the full step was cut back
    # the tip deflection of the pair (the same with either path)
    assert result.displacements(a)[2, -1] == pytest.approx(0.474929949, rel=1e-6)
