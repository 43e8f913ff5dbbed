"""Settings of Newton's method (:class:`NewtonSettings`)."""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass

from .. import _checks

__all__ = ["NewtonSettings"]


@dataclass(frozen=True)
class NewtonSettings:
    """Controls of the Newton iteration and the adaptive load stepping.

    Attributes
    ----------
    force_tol, moment_tol : float
        Residual forces / moments (at free dofs, and in the constitutive
        rows of the elements) relative to the force and moment scale of the
        current state: the largest external load, support reaction or stress
        resultant, with the moment scale at least the force scale times the
        model size. No stiffness enters the scales, so the test does not
        depend on the units or on stiffness ratios.
    displacement_tol : float
        Position increment, relative to the model size (largest extent);
        also the closure mismatch of an element, relative to its length.
    rotation_tol : float
        Spin increment and closure rotation mismatch (radians). The four
        tolerances are at least the smallest normal double (2.2e-308);
        below about 1e-16 a step converges at the round-off level of its
        terms (see ``iteration._residual_check``).
    max_iterations : int
        Iterations before a step counts as diverged.
    fast_iterations : int
        A step that converges in at most this many iterations lets the next
        step grow by ``grow``.
    grow, cut : float
        Step growth and cut-back factors.
    min_step : float
        Smallest load-factor step before giving up.
    max_step : float
        Largest load-factor step.
    kernel : str
        ``"auto"`` or ``"numba"``: the compiled element kernel
        (:mod:`skfem_reissner.beam.element`), which takes every model. The
        numpy element kernel has left the solver: ``"numpy"`` is still
        accepted, with a :class:`FutureWarning` saying that the compiled
        kernel runs (it will be refused in a later version).
    """

    force_tol: float = 1e-10
    moment_tol: float = 1e-10
    displacement_tol: float = 1e-10
    rotation_tol: float = 1e-10
    max_iterations: int = 25
    fast_iterations: int = 4
    grow: float = 1.5
    cut: float = 0.5
    min_step: float = 1e-8
    max_step: float = 1.0
    kernel: str = "auto"

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        for name in ("force_tol", "moment_tol", "displacement_tol", "rotation_tol"):
            tol = _checks.real(f"NewtonSettings: {name}", getattr(self, name), positive=True)
            if tol < sys.float_info.min:  # a subnormal: the scaled residuals overflow
                raise _checks.InputError(
                    f"NewtonSettings: {name} must be at least {sys.float_info.min:.3g} (the "
                    f"smallest normal double; below about 1e-16 the solver converges to "
                    f"round-off already), got {tol!r}")
            put(name, tol)
        put("max_iterations", _checks.integer("NewtonSettings: max_iterations",
                                              self.max_iterations, minimum=1))
        put("fast_iterations", _checks.integer("NewtonSettings: fast_iterations",
                                               self.fast_iterations, minimum=0))
        put("grow", _checks.real("NewtonSettings: grow", self.grow, minimum=1.0))
        cut = _checks.real("NewtonSettings: cut", self.cut)
        if not 0.0 < cut < 1.0:
            raise _checks.InputError(f"NewtonSettings: cut must lie in (0, 1), got {cut!r}")
        put("cut", cut)
        put("min_step", _checks.real("NewtonSettings: min_step", self.min_step, positive=True))
        put("max_step", _checks.real("NewtonSettings: max_step", self.max_step, positive=True))
        if self.min_step > self.max_step:
            raise _checks.InputError(
                f"NewtonSettings: min_step ({self.min_step}) must not exceed max_step "
                f"({self.max_step})")
        _checks.choice("NewtonSettings: kernel", self.kernel, ("auto", "numpy", "numba"))
        if self.kernel == "numpy":
            warnings.warn(
                "NewtonSettings: kernel='numpy' is deprecated: the numpy element kernel has "
                "left the solver and the compiled kernel runs (the same equations); drop the "
                "argument", FutureWarning, stacklevel=3)


#: The settings of a solve that is given none (frozen: one instance serves every
#: such solve, path and estimate).
DEFAULT_SETTINGS = NewtonSettings()
