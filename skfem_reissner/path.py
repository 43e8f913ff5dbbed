"""Arc-length path following (load and displacement control, limit points).

:func:`follow_path` is the generic continuation loop (a problem object
provides the linearisation, the two solves and the update);
:func:`solve_path` runs it on a :class:`~skfem_reissner.Model`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, replace

import numpy as np

from .assembly import SingularMatrixError, block_matvec
from .model import Model
from .solver import (
    MechanismError,
    NewtonSettings,
    Result,
    _accept,
    _Compiled,
    _increment,
    _linearize,
    _mechanism_message,
    _newton,
    _recover,
    _residual_check,
    _store,
)

__all__ = ["ArcLengthSettings", "follow_path", "solve_path"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ArcLengthSettings:
    """Controls of arc-length path following (:func:`solve_path`).

    Attributes
    ----------
    initial_increment : float
        Load-factor increment of the first predictor; it sets the initial arc
        length ``ds`` from the tangent.
    constraint : {"cylindrical", "normal-plane"}
        Crisfield's cylindrical constraint ``|Du|^2 = ds^2`` on the
        translations of all nodes (prescribed ones included), or the
        updated normal plane ``Du . du = 0``.
    target_iterations : int
        The arc length is scaled by ``sqrt(target / iterations)`` (between
        ``1/2`` and ``2``) after each step.
    min_arc_length, max_arc_length : float
        Bounds of ``ds`` relative to the first one.
    max_steps : int
        Converged steps before stopping.
    max_load_factor : float
        The path ends at this load factor (the last step lands on it).
    min_load_factor : float
        The path is abandoned if the load factor falls below this.
    """

    initial_increment: float = 0.05
    constraint: str = "cylindrical"
    target_iterations: int = 5
    min_arc_length: float = 1e-6
    max_arc_length: float = 10.0
    max_steps: int = 1000
    max_load_factor: float = 1.0
    min_load_factor: float = -1.0


class _ModelPath:
    """The path-following problem of a model (see :func:`follow_path`)."""

    def __init__(self, comp: _Compiled, settings: NewtonSettings) -> None:
        self.comp = comp
        self.settings = settings
        self.rates = comp.target_rates()
        self.fast = comp.use_fast_kernel(settings.kernel)

    def converged(self, state, lam, it, dprev):
        """(linearization, converged, message) at a state."""
        comp, settings = self.comp, self.settings
        lin = _linearize(comp, state, lam, self.fast, settings.kernel)
        if it == 0:
            lin.targets = comp.targets(lam, state)
            return lin, False, ""
        scaled, at_floor, lin.targets, tgt_ok = _residual_check(comp, state, lam, lin, settings)
        lin.scaled = scaled
        if not np.isfinite(scaled):
            return lin, None, "non-finite residual"
        return lin, bool(tgt_ok and _accept(comp, scaled, at_floor, dprev, settings)), ""

    def solve_ab(self, state, lin):
        """Increment ``a`` at fixed load factor and ``b`` per unit load factor."""
        comp, rates = self.comp, self.rates
        rhs_b = comp.load_rate(state)
        if np.any(rates):
            for dofs, mats in lin.groups:
                rhs_b -= np.bincount(dofs.ravel(), block_matvec(mats, rates[dofs]).ravel(),
                                     comp.model.ndofs)
        a = lin.targets.copy()
        bf = _increment(comp, lin, a, rhs_b)
        b = rates.copy()
        b[comp.assembler.free_dofs] = bf
        return a, b

    @staticmethod
    def norm_part(v: np.ndarray) -> np.ndarray:
        """The translations of all nodes: the part of an increment the arc length measures."""
        return v.reshape(-1, 6)[:, :3].ravel()

    def update(self, state, lin, dx):
        """Apply a nodal increment (element unknowns recovered)."""
        return _recover(self.comp, state, lin, dx)

    def newton(self, state, lam):
        """Plain Newton solve at a fixed load factor: (state, its, ok, message)."""
        out = _newton(self.comp, state, lam, self.settings)
        return out[0], out[1], out[2], out[5]


def _arc_step(problem, state, lam, ds, direction, max_iterations, constraint):
    """One arc-length step (predictor and corrector) from a converged state.

    Returns (state, lam, iterations, converged, lin, message, Du).
    """
    Du = None
    dprev = None
    for it in range(max_iterations + 1):
        try:
            lin, ok, why = problem.converged(state, lam, it, dprev)
        except (SingularMatrixError, np.linalg.LinAlgError) as err:
            return state, lam, it, False, None, f"singular tangent ({err})", Du
        if ok is None:
            return state, lam, it, False, None, why, Du
        if ok:
            return state, lam, it, True, lin, "converged", Du
        if it == max_iterations:
            break
        try:
            a, b = problem.solve_ab(state, lin)
        except SingularMatrixError as err:
            return state, lam, it, False, None, f"singular tangent ({err})", Du
        if Du is None:
            Du = np.zeros_like(a)
        aT, bT, DuT = problem.norm_part(a), problem.norm_part(b), problem.norm_part(Du)
        if it == 0:
            sgn = 1.0 if direction is None else (np.sign(np.dot(bT, direction)) or 1.0)
            dlam = sgn * ds / max(np.linalg.norm(bT), 1e-300)
        elif constraint == "normal-plane":
            dlam = -np.dot(DuT, aT) / np.dot(DuT, bT)
        else:
            u = DuT + aT
            qa, qb, qc = bT @ bT, 2.0 * bT @ u, u @ u - ds * ds
            disc = qb * qb - 4.0 * qa * qc
            if disc < 0.0:
                return state, lam, it, False, None, "no real root of the constraint", Du
            roots = ((-qb + np.sqrt(disc)) / (2 * qa), (-qb - np.sqrt(disc)) / (2 * qa))
            # the root that does not turn back along the path
            dlam = max(roots, key=lambda r: np.dot(u + r * bT, DuT))
        dx = a + dlam * b
        state, dprev = problem.update(state, lin, dx)
        lam = lam + dlam
        Du = Du + dx
    return state, lam, max_iterations, False, None, (
        f"no convergence in {max_iterations} iterations"), Du


def follow_path(problem, state, arc: ArcLengthSettings, max_iterations: int,
                on_step=None):
    """Arc-length continuation of a problem from a converged state at load factor 0.

    ``problem`` provides ``converged(state, lam, it, dprev)``,
    ``solve_ab(state, lin)``, ``norm_part(v)``, ``update(state, lin, dx)`` and
    ``newton(state, lam)`` (see :class:`_ModelPath`); ``on_step(state, lam,
    iterations, lin)`` is called for every converged point.

    Returns (state, lam, limit_steps, converged, message): ``limit_steps``
    counts converged points (1 = first) after which the load factor turned.
    """
    lin0, _, _ = problem.converged(state, 0.0, 0, None)
    _, b = problem.solve_ab(state, lin0)
    ds0 = arc.initial_increment * np.linalg.norm(problem.norm_part(b))
    if not ds0 > 0:
        raise ValueError("the loads and prescribed motions move nothing: no path to follow")
    ds, lam, direction, dlam_prev = ds0, 0.0, None, None
    limits: list[int] = []
    steps = 0
    while steps < arc.max_steps:
        new, lam_new, its, ok, lin, why, Du = _arc_step(
            problem, state, lam, ds, direction, max_iterations, arc.constraint)
        landed = False
        if ok and Du is not None and np.linalg.norm(problem.norm_part(Du)) > 3.0 * ds:
            ok, why = False, "the corrector left the arc (step longer than 3 ds)"
        if ok and Du is not None and direction is not None and (
                np.dot(problem.norm_part(Du), direction) < 0.0):
            ok, why = False, "the step turned back along the path"
        if ok and lam_new > arc.max_load_factor and dlam_prev is not None and (
                lam_new - lam > 2.0 * abs(dlam_prev)):
            ok, why = False, "overshot the final load factor"
        if ok and lam_new > arc.max_load_factor:
            # land on the final load factor with a plain Newton solve
            new, its, ok, why = problem.newton(state, arc.max_load_factor)
            if ok:
                lam_new, landed = arc.max_load_factor, True
                lin, _, _ = problem.converged(new, lam_new, 0, None)
        if not ok:
            ds *= 0.5
            log.info("arc-length step failed (%s); arc length cut to %.3g", why, ds)
            if ds < arc.min_arc_length * ds0:
                return state, lam, limits, False, (
                    f"arc-length step failed ({why}) and the arc length fell below "
                    f"{arc.min_arc_length:g} of the first")
            continue
        steps += 1
        dlam = lam_new - lam
        if dlam_prev is not None and dlam != 0.0 and np.sign(dlam) != np.sign(dlam_prev):
            limits.append(steps - 1)
        state, lam = new, lam_new
        if on_step is not None:
            on_step(state, lam, its, lin)
        if Du is not None and not landed:
            direction = problem.norm_part(Du)
        dlam_prev = dlam if dlam != 0.0 else dlam_prev
        if lam >= arc.max_load_factor - 1e-14:
            return state, lam, limits, True, "converged"
        if lam < arc.min_load_factor:
            return state, lam, limits, False, f"load factor fell below {arc.min_load_factor}"
        ds = float(np.clip(ds * np.sqrt(arc.target_iterations / max(its, 1)),
                           0.5 * ds, 2.0 * ds))
        ds = float(np.clip(ds, arc.min_arc_length * ds0, arc.max_arc_length * ds0))
    return state, lam, limits, False, f"stopped after {arc.max_steps} steps at load factor {lam:.6g}"


def solve_path(
    model: Model,
    *,
    settings: NewtonSettings | None = None,
    arc: ArcLengthSettings | None = None,
    progress=None,
    **overrides,
) -> Result:
    """Follow the equilibrium path with arc-length continuation.

    The load factor scales the loads and the prescribed displacements and
    rotations, so the same routine does load control and displacement
    control (a prescribed end displacement as the control). Limit points
    (where the load factor turns) are reported in ``result.limit_points``;
    snap-backs are followed.

    Parameters
    ----------
    model : Model
        Without distributed loads (their load-factor derivative acts inside
        the elements and is not part of this routine).
    settings : NewtonSettings, optional
        Tolerances; ``max_iterations`` bounds the corrector.
    arc : ArcLengthSettings, optional
        Path-following controls; keyword ``overrides`` replace fields of
        either settings object.
    progress : callable, optional
        ``progress(step, load_factor, iterations)`` after every converged point.

    Returns
    -------
    Result
        Every converged point of the path; ``converged`` is true when
        ``arc.max_load_factor`` was reached.

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1e3, 1e3, 1e3, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> model.force(beam, "end", [0.0, -2.0, 0.0])
    >>> result = sr.solve_path(model)
    >>> result.converged, float(result.load_factors[-1])
    (True, 1.0)
    """
    settings = settings or NewtonSettings()
    arc = arc or ArcLengthSettings()
    fields_n = set(NewtonSettings.__dataclass_fields__)
    fields_a = set(ArcLengthSettings.__dataclass_fields__)
    unknown = set(overrides) - fields_n - fields_a
    if unknown:
        raise TypeError(f"unknown settings: {sorted(unknown)}")
    settings = replace(settings, **{k: v for k, v in overrides.items() if k in fields_n})
    arc = replace(arc, **{k: v for k, v in overrides.items() if k in fields_a})
    if arc.constraint not in ("cylindrical", "normal-plane"):
        raise ValueError(f"constraint must be 'cylindrical' or 'normal-plane', got {arc.constraint!r}")
    t0 = time.perf_counter()
    comp = _Compiled(model)
    if comp.dl_elem.size:
        raise ValueError("solve_path does not take distributed loads; use solve()")
    msg = _mechanism_message(model, comp)
    if msg:
        raise MechanismError(msg)
    state = comp.initial
    lin0 = _linearize(comp, state, 0.0, False)
    result = Result(model, progress=progress)
    result._compiled = comp
    _store(result, comp, state, 0.0, 0, lin0.R, [], lin0.mu)

    def on_step(state, lam, its, lin):
        for itf in comp.interfaces:
            itf.update_history(comp, state)
        _store(result, comp, state, lam, its, lin.R, [getattr(lin, "scaled", 0.0)], lin.mu)

    _, _, limits, ok, message = follow_path(
        _ModelPath(comp, settings), state, arc, settings.max_iterations, on_step)
    result.limit_points = limits
    result.converged = ok
    result.message = message
    result.timings["total"] = time.perf_counter() - t0
    return result
