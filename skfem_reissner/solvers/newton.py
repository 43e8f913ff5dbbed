"""Newton-Raphson with adaptive load control for :class:`~skfem_reissner.Model`.

Each Newton iteration evaluates the element equations, condenses the element
unknowns (strains and end forces), assembles and solves the 6-per-node
system, recovers the element increments and applies the update: positions
and element unknowns additively, quaternions multiplicatively
(:func:`apply_increment`).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, replace

import numpy as np

from .. import _checks
from .._threads import with_single_threaded_blas
from ..linalg.assembly import SingularMatrixError
from ..model import Model
from .iteration import (
    _accept,
    _failure,
    _increment,
    _linearize,
    _no_convergence,
    _recover,
    _residual_check,
)
from .result import Result
from .settings import DEFAULT_SETTINGS, NewtonSettings
from .state import State
from .system import DiscreteSystem, MechanismError, _mechanism_message

__all__ = ["Checkpoint", "NewtonSettings", "StepObserver", "solve"]

log = logging.getLogger(__name__)




def _newton(comp: DiscreteSystem, state: State, lam: float, settings: NewtonSettings,
            lam_from: float | None = None):
    """Newton iterations at a fixed load factor from a state converged at ``lam_from``.

    A step is accepted only after at least one iteration (the load or the
    prescribed motions changed), when the residual is below its tolerance
    (or at the round-off floor, see :func:`_residual_check`), the last
    increment below the increment tolerances and the supports on target.

    Returns (state, iterations, converged, reactions, history, message, mu),
    ``mu`` the end-force corrections of interface elements at the last state.
    A small model of beams alone runs the whole loop compiled
    (:meth:`~skfem_reissner.solvers.iteration._FusedIteration.newton`, the
    same passes and tests in the same order, its failures worded alike).
    """
    fused = comp._fused
    if fused is not None:  # a small model of beams alone: the whole loop compiled
        return fused.newton(state, lam, settings)
    history: list[float] = []
    dprev = None
    lin = None
    for it in range(settings.max_iterations + 1):
        try:
            lin = _linearize(comp, state, lam)
        except (np.linalg.LinAlgError, ArithmeticError) as err:
            # a diverging iterate can make the element equations singular or
            # their arithmetic fail: a failed step (cut back), not a crash
            return state, it, False, None, history, _failure(
                comp, "singular element equations", f"{type(err).__name__}: {err}"), None
        scaled, at_floor, targets, tgt_ok = _residual_check(
            comp, state, lam, lin, settings, lam_from if it == 0 else None)
        history.append(float(scaled))
        if not math.isfinite(scaled):
            return state, it, False, None, history, _failure(
                comp, "non-finite residual", lin.worst), None
        if it > 0 and tgt_ok and _accept(comp, scaled, at_floor, dprev, settings):
            return state, it, True, lin.R, history, "converged", lin.mu
        if it == settings.max_iterations:
            break
        try:
            dx = targets.copy()
            _increment(comp, lin, dx)
        except SingularMatrixError as err:
            return state, it, False, None, history, _failure(
                comp, "singular tangent", str(err)), None
        state, dprev = _recover(comp, state, lin, dx)
    return state, settings.max_iterations, False, None, history, _no_convergence(
        comp, lin, history, dprev, settings), None


def _store(result, comp, state, lam, its, R, hist, mu) -> None:
    """Append a converged step to a result (and report it to ``result.progress``)."""
    result.states.append(state)
    result.load_factors_list.append(lam)
    result.iterations.append(its)
    result.reactions_list.append(R)
    result.residual_history.append(hist)
    result.force_corrections.append(mu)
    result.interface_data.append([itf.data(comp, state) for itf in comp.interfaces])
    if result.observer is not None:
        result.observer.stored(result, len(result.states) - 1)
    if result.progress is not None:
        result.progress(len(result.states) - 1, lam, its)


class StepObserver:
    """Watches a run step by step: streams output, checkpoints, stops on request.

    :func:`solve` and :func:`~skfem_reissner.solve_path` take an observer:
    :meth:`stored` is called after every converged step is appended to the
    result (step 0, the initial state, included), :meth:`completed` once
    the solver is between two steps, with a function that makes a
    :class:`Checkpoint` of the run; if it returns True the run stops there
    (``result.stopped`` True, ``result.converged`` False). The base class
    does nothing; subclass it.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> class StopAfterTwo(sr.StepObserver):
    ...     def completed(self, result, checkpoint):
    ...         return len(result.states) > 2
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.force(beam, "end", [0, 0.1, 0])
    >>> result = sr.solve(model, steps=4, observer=StopAfterTwo())
    >>> result.stopped, result.converged, len(result.states)
    (True, False, 3)
    """

    def stored(self, result: Result, step: int) -> None:
        """A converged step was appended to ``result``."""

    def completed(self, result: Result, checkpoint) -> bool:
        """Between steps: ``checkpoint()`` makes a :class:`Checkpoint`; True stops."""
        return False


@dataclass
class Checkpoint:
    """A run between two steps, to resume from (``resume=`` of the solvers).

    Attributes
    ----------
    solver : str
        ``"newton"`` or ``"path"``.
    nsteps : int
        Stored steps of the result at the checkpoint.
    loop : dict
        The solver's loop variables.
    histories : list
        The interface laws' history arrays.
    elapsed : float
        Solver time up to the checkpoint.
    records : list of dict, optional
        The result's first ``nsteps`` steps (:meth:`Result.step_record`);
        left out when the caller keeps them itself (a log streamed by
        :meth:`StepObserver.stored`) and put back before resuming.
    """

    solver: str
    nsteps: int
    loop: dict
    histories: list
    elapsed: float
    records: list | None = None

    def without_records(self) -> Checkpoint:
        """The same checkpoint without the step records."""
        return replace(self, records=None)


def _histories(comp) -> list:
    return [None if itf.history is None else np.array(itf.history, copy=True)
            for itf in comp.interfaces]


def _resumed_result(model, comp, resume: Checkpoint, solver: str, progress, observer):
    """A result holding the steps of a checkpoint; the interface histories put back."""
    if not isinstance(resume, Checkpoint):
        raise _checks.InputTypeError(
            f"resume must be a Checkpoint, got {type(resume).__name__}")
    if resume.solver != solver:
        raise _checks.InputError(
            f"resume: the checkpoint is of the {resume.solver!r} solver, not {solver!r}")
    if resume.records is None or len(resume.records) != resume.nsteps:
        raise _checks.InputError(
            f"resume: the checkpoint needs its {resume.nsteps} step records, got "
            f"{0 if resume.records is None else len(resume.records)}")
    if len(resume.histories) != len(comp.interfaces):
        raise _checks.InputError(
            f"resume: the checkpoint has {len(resume.histories)} interfaces, the model "
            f"{len(comp.interfaces)}")
    nnodes = sum(b.nnodes for b in model.beams)
    if resume.records[0]["states"].positions.shape[1] != nnodes:
        raise _checks.InputError("resume: the checkpoint is of a different model "
                                 "(its number of nodes differs)")
    result = Result(model, progress=progress, observer=observer)
    result._compiled = comp
    for rec in resume.records:
        result.append_record(rec)
    for itf, h in zip(comp.interfaces, resume.histories):
        itf.history = None if h is None else np.array(h, copy=True)
    return result


def _stop_message(result: Result) -> str:
    lam = result.load_factors_list[-1]
    return (f"stopped on request after step {len(result.states) - 1} "
            f"(load factor {lam:.6g})")


def _solve_arguments(model, steps, settings, max_steps, progress, overrides) -> NewtonSettings:
    """Check the arguments of :func:`solve`; the settings with the overrides."""
    if not isinstance(model, Model):
        raise _checks.InputTypeError(f"solve: model must be a Model, got {type(model).__name__}")
    _checks.integer("solve: steps", steps, minimum=1)
    _checks.integer("solve: max_steps", max_steps, minimum=1)
    _checks.callable_or_none("solve: progress", progress)
    if settings is not None and not isinstance(settings, NewtonSettings):
        raise _checks.InputTypeError(
            f"solve: settings must be a NewtonSettings, got {type(settings).__name__}")
    fields = set(NewtonSettings.__dataclass_fields__)
    unknown = sorted(set(overrides) - fields)
    if unknown:
        raise _checks.InputTypeError(
            f"solve: unknown settings {unknown}; NewtonSettings has {sorted(fields)}")
    base = settings or DEFAULT_SETTINGS
    return replace(base, **overrides) if overrides else base


@with_single_threaded_blas
def solve(
    model: Model,
    steps: int = 1,
    *,
    settings: NewtonSettings | None = None,
    max_steps: int = 1000,
    load_factors=None,
    progress=None,
    observer: StepObserver | None = None,
    resume: Checkpoint | None = None,
    tol: float | None = None,
    refinement=None,
    **overrides,
) -> Result:
    """Solve a model with Newton-Raphson and adaptive load control.

    The load factor runs from 0 to 1; loads and prescribed displacements and
    rotations are scaled by it. The first step is ``1/steps``; a step that
    does not converge is cut back, fast steps let the next one grow.

    Parameters
    ----------
    model : Model
    steps : int
        Number of equal load steps to start with (more are taken if needed).
    settings : NewtonSettings, optional
        Tolerances and step controls; keyword ``overrides`` replace single
        fields (e.g. ``max_iterations=50``).
    max_steps : int
        Upper bound on the number of attempted steps.
    load_factors : sequence of float, optional
        Load factors to visit in turn (default ``[1]``), e.g. ``[0.5, 0, 1]``
        for loading, unloading and reloading; the step size carries over.
    progress : callable, optional
        Called as ``progress(step, load_factor, iterations)`` after every
        converged step (a progress bar, logging).
    observer : StepObserver, optional
        Told of every stored step and asked between steps whether to stop
        (streamed output, checkpoints, interruption).
    resume : Checkpoint, optional
        Continue a run from a checkpoint made by ``observer`` (with its step
        records): the same model and arguments give the same steps as a run
        that was never interrupted.
    tol : float, optional
        Refine the meshes until the estimated position error of the last
        step (:attr:`Result.error_estimate`), relative to the model size
        (the largest extent of the initial node positions), is at most
        ``tol`` and reliable (:mod:`skfem_reissner.solvers.adaptive`); the result is
        on the refined meshes (``result.model``) and ``result.refinement``
        tells the rounds, the elements per beam and the final estimate.
    refinement : RefinementSettings, optional
        The budget (rounds, elements) and marking rule of ``tol``.

    Returns
    -------
    Result
        Every converged step; ``result.converged`` tells whether load factor
        1 was reached and ``result.message`` why the run stopped.

    Raises
    ------
    MechanismError
        If the supports leave a rigid-body mode free.
    ToleranceNotMet, UnreliableEstimate
        With ``tol``: the budget ran out, or the estimate is not available or
        not reliable (:mod:`skfem_reissner.solvers.adaptive`).

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 1), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, 2 * np.pi])
    >>> result = sr.solve(model)
    >>> bool(np.allclose(result.positions(beam)[:, -1], 0, atol=1e-10))
    True
    """
    if tol is not None:  # the refinement loop around this solve
        from .adaptive import solve_refined

        _solve_arguments(model, steps, settings, max_steps, progress, overrides)
        kwargs = dict(steps=steps, settings=settings, max_steps=max_steps,
                      load_factors=load_factors, progress=progress, observer=observer,
                      resume=resume, **overrides)
        return solve_refined(solve, model, tol, refinement, kwargs, "solve",
                             lambda r: (len(r.states) - 1,))
    if refinement is not None:
        raise _checks.InputError("solve: refinement is given without tol")
    settings = _solve_arguments(model, steps, settings, max_steps, progress, overrides)
    if load_factors is None:
        goals = [1.0]
    else:
        if isinstance(load_factors, (str, bytes)) or not hasattr(load_factors, "__iter__"):
            raise _checks.InputTypeError(
                f"solve: load_factors must be a sequence of numbers, got {load_factors!r}")
        goals = [_checks.real(f"solve: load_factors[{i}]", v)
                 for i, v in enumerate(load_factors)]
        if not goals:
            raise _checks.InputError("solve: load_factors is empty")
    if observer is not None and not isinstance(observer, StepObserver):
        raise _checks.InputTypeError(
            f"solve: observer must be a StepObserver, got {type(observer).__name__}")
    t0 = time.perf_counter()
    comp = DiscreteSystem(model)
    state = comp.initial
    msg = _mechanism_message(model, comp)
    if msg:
        raise MechanismError(msg)
    if resume is None:
        fused = comp._fused  # the same passes as _linearize, back to back
        lin0 = _linearize(comp, state, 0.0) if fused is None else fused.linearize(state, 0.0)
        result = Result(model, progress=progress, observer=observer)
        result._compiled = comp
        _store(result, comp, state, 0.0, 0, lin0.R, [], lin0.mu)
        lam = 0.0
        dlam = min(1.0 / steps, settings.max_step)
        attempts = 0
        first_goal = 0
        elapsed0 = 0.0
    else:
        result = _resumed_result(model, comp, resume, "newton", progress, observer)
        loop = resume.loop
        if list(loop["goals"]) != goals:
            raise _checks.InputError(
                f"resume: the checkpoint visits the load factors {loop['goals']}, not {goals}")
        state = result.states[-1]
        lam, dlam = result.load_factors_list[-1], loop["dlam"]
        attempts, first_goal = loop["attempts"], loop["goal"]
        elapsed0 = resume.elapsed

    def checkpoint(goal_index):
        return lambda: Checkpoint(
            "newton", len(result.states),
            {"goals": list(goals), "goal": goal_index, "dlam": dlam, "attempts": attempts},
            _histories(comp), elapsed0 + time.perf_counter() - t0,
            [result.step_record(i) for i in range(len(result.states))])

    result.converged = True
    result.message = "converged"
    for gi in range(first_goal, len(goals)):
        goal = goals[gi]
        direction = 1.0 if goal >= lam else -1.0
        while direction * (goal - lam) > 1e-14:
            attempts += 1
            if attempts > max_steps:
                result.converged = False
                result.message = (f"stopped after {max_steps} attempted steps at load "
                                  f"factor {lam}")
                break
            target = lam + direction * min(dlam, abs(goal - lam))
            new, its, ok, R, hist, msg, mu = _newton(comp, state, target, settings, lam)
            if ok:
                state = new
                lam = target
                for itf in comp.interfaces:
                    itf.update_history(comp, state)
                _store(result, comp, state, lam, its, R, hist, mu)
                log.info("load factor %.6g converged in %d iterations", lam, its)
                if its <= settings.fast_iterations:
                    dlam = min(dlam * settings.grow, settings.max_step)
                done = direction * (goal - lam) <= 1e-14
                if observer is not None and observer.completed(
                        result, checkpoint(gi + 1 if done else gi)):
                    result.converged, result.stopped = False, True
                    result.message = _stop_message(result)
                    break
            else:
                dlam *= settings.cut
                log.info("step to %.6g failed (%s); cutting to %.3g", target, msg, dlam)
                if dlam < settings.min_step:
                    result.converged = False
                    result.message = (
                        f"step to load factor {target:.6g} failed ({msg}) and the step "
                        f"fell below min_step={settings.min_step}"
                    )
                    break
        if not result.converged:
            break
    result.timings["total"] = elapsed0 + time.perf_counter() - t0
    return result


#: Names that ``skfem_reissner.solver`` (the module this one was part of, still
#: importable under that name) held, and the modules they live in now.
_MOVED = {"ArcLengthSettings": ".path", "follow_path": ".path", "solve_path": ".path",
          "load_result": ".result", "apply_increment": ".state", "DOF_NAMES": "..model",
          "DiscreteSystem": ".system"}


def __getattr__(name: str):
    """The names of :data:`_MOVED`, kept importable from here."""
    if name in _MOVED:
        import importlib

        return getattr(importlib.import_module(_MOVED[name], __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
