"""Refinement to a tolerance: solve, estimate, refine where the indicators are largest.

``sr.solve(model, tol=...)`` and ``sr.solve_path(model, tol=...)`` run the
loop of :func:`refine_to_tolerance`:

1. solve the model;
2. estimate the discretisation error (:func:`~skfem_reissner.solvers.estimates.estimate_error`,
   the coarsened-mesh comparison);
3. stop when the estimate, relative to the model size, is at most ``tol``
   and reliable (observed order near 2);
4. otherwise mark elements by bulk (Doerfler) marking on the local
   indicators: the fewest elements, largest indicator first, whose
   indicators sum to a share ``theta`` of the total, completed to the
   pairs of elements that the estimate merges; split them in two
   (:func:`~skfem_reissner.solvers.estimates.refine_model`: supports, loads,
   regions and interfaces follow, new nodes lie on the exact curve) and go
   to 1.

The indicator of an element is its local error (of order ``h^3``); the
position error at a node gathers the local errors of the elements between
it and the supports, so the marked set is chosen from the indicators' sum.
A split element's two halves carry a quarter of its local error
(``2 (h/2)^3 = h^3 / 4``), so splitting a share ``theta`` leaves
``1 - 3 theta / 4`` of the sum: ``theta`` is the share that would bring the
estimate down to ``0.7 tol`` in one round, at least
:attr:`RefinementSettings.fraction` and at most 0.95 (far from ``tol``
nearly every element that carries error is split, close to it only the
worst).
The meshes it makes are graded towards what the indicators see: load
points, supports, bond ends, delamination fronts, the adhesive's process
zone; elements under constant strain (which the element reproduces exactly)
are left alone.

Each round solves the refined model from scratch (the load stepping or the
path from the unloaded state); the result is therefore the same as a direct
solve on the final meshes.

Failures are named: :class:`ToleranceNotMet` when the round or element
budget (:class:`RefinementSettings`) runs out first, and
:class:`UnreliableEstimate` when the estimate is not available or stays
unreliable; both carry the last result and the rounds run.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import _checks
from ..model import Model

__all__ = [
    "Refinement",
    "RefinementError",
    "RefinementRound",
    "RefinementSettings",
    "ToleranceNotMet",
    "UnreliableEstimate",
    "bulk_share",
    "carry_recorder",
    "check_tol",
    "mark_bulk",
    "node_map",
    "refine_to_tolerance",
]


log = logging.getLogger(__name__)


def check_tol(name: str, tol: object) -> float:
    """A tolerance: a finite real number ``> 0`` (not a bool, a string or NaN).

    Examples
    --------
    >>> check_tol("solve: tol", 1e-4)
    0.0001
    >>> check_tol("solve: tol", True)
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputTypeError: solve: tol must be a positive finite number, got True (a bool)
    """
    return _checks.real(name, tol, positive=True)


@dataclass(frozen=True)
class RefinementSettings:
    """Budget and marking rule of the refinement to a tolerance.

    Attributes
    ----------
    max_rounds : int
        Refinements of the meshes at most (so at most ``max_rounds + 1``
        solves).
    max_elements : int
        Elements of the whole model at most; a round that would exceed it
        is not run.
    fraction : float
        Bulk (Doerfler) marking: the marked elements carry at least this
        fraction of the summed indicators (0 < fraction <= 1; more when the
        estimate is far above ``tol``, see :mod:`skfem_reissner.solvers.adaptive`).

    Examples
    --------
    >>> RefinementSettings(max_rounds=4).max_elements
    20000
    >>> RefinementSettings(fraction=0)
    Traceback (most recent call last):
    ...
    skfem_reissner._checks.InputError: RefinementSettings: fraction must be a real number in (0, 1], got 0
    """

    max_rounds: int = 10
    max_elements: int = 20_000
    fraction: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "max_rounds", _checks.integer(
            "RefinementSettings: max_rounds", self.max_rounds, minimum=0))
        object.__setattr__(self, "max_elements", _checks.integer(
            "RefinementSettings: max_elements", self.max_elements, minimum=1))
        f = self.fraction
        if isinstance(f, (bool, np.bool_)) or not _checks.is_real(f) or not 0.0 < float(f) <= 1.0:
            raise _checks.InputError(
                f"RefinementSettings: fraction must be a real number in (0, 1], got {f!r}")
        object.__setattr__(self, "fraction", float(f))


@dataclass
class RefinementRound:
    """One solve of the refinement loop.

    Attributes
    ----------
    elements : tuple of int
        Elements per beam (in the order of the model's beams).
    estimate : float
        The estimate relative to its scale (what ``tol`` bounds); NaN when
        not available.
    reliable : bool
    steps : tuple of int
        The steps whose estimates drove the round.
    time : float
        Seconds: the solve and the estimate.
    reading : float
        The value estimated, where it is one number (the shear test's peak
        force); NaN otherwise.
    """

    elements: tuple
    estimate: float
    reliable: bool
    steps: tuple
    time: float
    reading: float = float("nan")


@dataclass
class Refinement:
    """How a result was refined to its tolerance (``result.refinement``).

    Attributes
    ----------
    tol : float
    scale : float
        What the estimate is relative to (the model size for positions: the
        largest extent of the initial node positions; the peak force for the
        shear test).
    quantity : str
        What was estimated.
    rounds : int
        Refinements of the meshes run (0: the first meshes met ``tol``).
    elements : tuple of int
        Elements per beam of the final meshes.
    estimate : float
        The final estimate relative to ``scale`` (at most ``tol``).
    history : list of RefinementRound
        Every solve, first to last.
    time : float
        Seconds over all rounds.
    model : Model or None
        The final model, where the caller asked to keep it (the result's
        ``model`` is the same).
    """

    tol: float
    scale: float
    quantity: str
    rounds: int
    elements: tuple
    estimate: float
    history: list = field(default_factory=list)
    time: float = 0.0
    model: Model | None = field(default=None, repr=False)

    def __str__(self) -> str:
        return (f"refined to tol {self.tol:.3g} in {self.rounds} rounds: estimate "
                f"{self.estimate:.3g} of the {self.quantity} scale {self.scale:.4g}, "
                f"elements per beam {list(self.elements)}")


class RefinementError(RuntimeError):
    """The refinement loop stopped before meeting its tolerance.

    Attributes
    ----------
    result : object
        The last result (on the last meshes solved).
    refinement : Refinement
        The rounds run (``estimate`` is the last one, above ``tol`` or not
        reliable).
    """

    def __init__(self, message: str, result=None, refinement: Refinement | None = None) -> None:
        super().__init__(message)
        self.result = result
        self.refinement = refinement


class ToleranceNotMet(RefinementError):
    """The round or element budget ran out before the estimate fell below ``tol``."""


class UnreliableEstimate(RefinementError):
    """The estimate is not available, or not reliable on the last meshes."""


def bulk_share(value: float, tol: float, minimum: float) -> float:
    """The share of the summed indicators to mark (see the module docstring).

    Examples
    --------
    >>> round(bulk_share(2e-4, 1e-4, 0.5), 3), bulk_share(1e-3, 1e-4, 0.5)
    (0.867, 0.95)
    >>> round(bulk_share(1.2e-4, 1e-4, 0.5), 3)
    0.556
    """
    need = 1.0 - 0.7 * tol / value  # the share of the sum to remove
    return float(min(max(need / 0.75, minimum), max(0.95, minimum)))


def mark_bulk(indicators: np.ndarray, fraction: float) -> np.ndarray:
    """Bulk (Doerfler) marking: the fewest elements whose indicators sum to ``fraction``
    of the total, largest first; NaN indicators (unknown) count as the largest.

    Examples
    --------
    >>> mark_bulk(np.array([1.0, 8.0, 1.0, 2.0]), 0.5).tolist()
    [False, True, False, False]
    >>> mark_bulk(np.array([1.0, np.nan, 1.0, 2.0]), 0.5).tolist()
    [False, True, False, True]
    """
    eta = np.asarray(indicators, dtype=float).copy()
    finite = np.isfinite(eta)
    top = float(eta[finite].max()) if finite.any() else 1.0
    eta[~finite] = top if top > 0 else 1.0
    eta = np.abs(eta)
    total = float(eta.sum())
    mask = np.zeros(eta.size, dtype=bool)
    if total <= 0.0:
        mask[:] = True
        return mask
    order = np.argsort(-eta, kind="stable")
    csum = np.cumsum(eta[order])
    count = int(np.searchsorted(csum, fraction * total * (1.0 - 1e-12))) + 1
    mask[order[:min(count, eta.size)]] = True
    return mask


@dataclass
class Measure:
    """What a refinement round reads from a result (see :func:`refine_to_tolerance`).

    Attributes
    ----------
    value : float
        The estimate relative to ``scale`` (NaN: not available).
    reliable : bool
    indicators : ndarray
        Per element of the model (global numbering), a length.
    steps : tuple of int
    reason : str
        Why the estimate is not available or not reliable ("" otherwise).
    reading : float
        The value estimated, where it is one number (NaN otherwise).
    """

    value: float
    reliable: bool
    indicators: np.ndarray
    steps: tuple
    reason: str = ""
    reading: float = float("nan")


def position_measure(result, steps: Sequence[int], size: float) -> Measure:
    """The largest position estimate over ``steps`` relative to ``size``; the
    indicators are the largest over the steps, element by element."""
    from .estimates import estimate_error

    value, reliable, reasons = 0.0, True, []
    eta = np.zeros(result.model.nelems)
    for s in steps:
        est = estimate_error(result, step=s)
        if not est.available:
            return Measure(float("nan"), False, eta, tuple(steps),
                           f"step {s}: {est.reason}")
        value = max(value, est.position / size)
        if not est.reliable:
            reliable = False
            order = est.observed_order
            reasons.append(f"step {s}: observed order "
                           + ("unknown" if order is None else f"{order:.2g}") + ", expected 2")
        eta = np.fmax(eta, est._elements)
    return Measure(value, reliable, eta, tuple(steps), "; ".join(reasons))


def path_steps(result) -> tuple:
    """The path points whose estimates drive the refinement of a path.

    The last point, the point of the largest displacement, and the points
    either side of every located limit point and monitored extremum.
    """
    n = len(result.states)
    p0 = result.states[0].positions
    disp = [float(np.abs(st.positions - p0).max()) for st in result.states]
    steps = {n - 1, int(np.argmax(disp))}
    for loc in list(getattr(result, "located_limits", [])) + list(
            getattr(result, "located_extrema", [])):
        steps.update(k for k in (loc.after_step, loc.after_step + 1) if 0 < k < n)
    steps.discard(0)
    return tuple(sorted(steps)) or (n - 1,)


def _pairs(model: Model, result, mark: np.ndarray) -> list:
    """The marks per beam, completed to the pairs that the estimate merges
    and to the facing elements of bonded layers.

    Where one element of a merged pair is marked its partner is too: the
    pair is split into four, which the next estimate's coarsening merges
    back two by two, so that on the graded mesh every coarse element is
    still exactly twice its fine ones (the ``2^p - 1`` of the estimate
    holds); a pair split on one side only would be merged across the size
    jump.

    Where an element of a layer bonded to another is marked, the elements
    of the other layer that its bond points face are too (and the other way
    round), so that layers whose meshes match stay matched: a stiff bond
    between meshes that do not match locks (refining one layer of the
    two-layer slip case alone, 64 elements against 32, made its deflection
    29 % too small).
    """
    from .estimates import coarsen_model

    comp = getattr(result, "_compiled", None)
    coarse = coarsen_model(model, comp)
    facing = []
    for itf in getattr(comp, "interfaces", ()) or ():
        eb = getattr(itf, "elem_b", None)
        if eb is not None and not getattr(itf, "foundation", False):
            facing.append((np.asarray(itf.elem_a), np.asarray(eb)))
    marked = np.array(mark, dtype=bool)
    for _ in range(model.nelems + 1):  # to a fixed point (each pass only adds marks)
        before = marked.copy()
        for bi, beam in enumerate(model.beams):
            sl = model.element_slice(beam)
            em = coarse.element_map[bi]
            marked[sl] = np.isin(em, em[marked[sl]])
        for ea, eb in facing:
            hit = marked[ea] | marked[eb]
            marked[ea[hit]] = True
            marked[eb[hit]] = True
        if np.array_equal(marked, before):
            break
    return [marked[model.element_slice(beam)] for beam in model.beams]


def _relative(scale: float) -> str:
    return f"relative to {scale:.4g}" if np.isfinite(scale) else "relative"


def refine_to_tolerance(model: Model, run: Callable, measure: Callable, tol: float,
                        settings: RefinementSettings | None = None, *, scale: float,
                        quantity: str, where: str, on_round: Callable | None = None,
                        keep_model: bool = False):
    """The refinement loop (see the module docstring).

    Parameters
    ----------
    model : Model
        The first meshes.
    run : callable
        ``run(model) -> result``: solves a model.
    measure : callable
        ``measure(result) -> Measure``.
    tol : float
    settings : RefinementSettings, optional
    scale : float
        What the estimate is relative to (for the messages and the record).
    quantity : str
        What is estimated (for the messages).
    where : str
        The caller's name (for the messages), e.g. ``"solve"``.
    on_round : callable, optional
        ``on_round(refined)`` after every refinement, with the
        :class:`~skfem_reissner.solvers.estimates.RefinedModel` (the caller maps its
        own references to beams).
    keep_model : bool
        Store the final model in the record (``Refinement.model``), for a
        caller that solves it once more (a result that ``run`` stopped
        early counts as solved: the caller asked for the stop).

    Returns
    -------
    (result, Refinement)

    Raises
    ------
    ToleranceNotMet, UnreliableEstimate
    """
    from .estimates import refine_model

    settings = settings or RefinementSettings()
    t_start = time.perf_counter()
    history: list[RefinementRound] = []
    rounds = 0
    while True:
        t0 = time.perf_counter()
        result = run(model)
        elements = tuple(b.nelems for b in model.beams)

        def record(m=None, rounds=rounds, elements=elements, model=model):
            return Refinement(tol, scale, quantity, rounds, elements,
                              float("nan") if m is None else m.value, history,
                              time.perf_counter() - t_start, model if keep_model else None)

        if not (result.converged or result.stopped):
            raise RefinementError(
                f"{where}: tol={tol:g}: the solve on round {rounds} (elements per beam "
                f"{list(elements)}) did not converge: {result.message}", result, record())
        m = measure(result)
        history.append(RefinementRound(elements, m.value, m.reliable, m.steps,
                                       time.perf_counter() - t0, m.reading))
        log.info("%s: round %d, elements per beam %s: estimate %.3g (%s), tol %.3g, %.2f s",
                 where, rounds, list(elements), m.value,
                 "reliable" if m.reliable else "not reliable", tol, history[-1].time)
        if not np.isfinite(m.value):
            raise UnreliableEstimate(
                f"{where}: tol={tol:g}: the error estimate is not available on round {rounds} "
                f"(elements per beam {list(elements)}): {m.reason}; give the beams at least "
                "two elements between the nodes where supports, loads and interface ends "
                "sit, or solve without tol", result, record(m))
        if m.value <= tol and m.reliable:
            return result, record(m)
        nelems = model.nelems
        mark = mark_bulk(m.indicators, bulk_share(m.value, tol, settings.fraction))
        more = int(sum(p.sum() for p in _pairs(model, result, mark)))
        if rounds >= settings.max_rounds or nelems + more > settings.max_elements:
            budget = (f"max_rounds={settings.max_rounds} refinements"
                      if rounds >= settings.max_rounds else
                      f"max_elements={settings.max_elements} (the next round needs "
                      f"{nelems + more})")
            if m.value <= tol:
                raise UnreliableEstimate(
                    f"{where}: tol={tol:g}: the estimate {m.value:.3g} of the {quantity} "
                    f"({_relative(scale)}) is below tol but not reliable ({m.reason}) "
                    f"after {rounds} refinements, elements per beam {list(elements)}, and "
                    f"the budget {budget} is used up; raise the budget (refinement="
                    "RefinementSettings(...)) or start from finer meshes; an estimate at "
                    "the level of the Newton tolerances needs tighter ones",
                    result, record(m))
            raise ToleranceNotMet(
                f"{where}: tol={tol:g} not met: the estimate of the {quantity} is "
                f"{m.value:.3g} ({_relative(scale)}) after {rounds} refinements, "
                f"elements per beam {list(elements)}, and the budget {budget} is used up; "
                "raise it (refinement=RefinementSettings(...)), loosen tol or start from "
                "finer meshes", result, record(m))
        refined = refine_model(model, _pairs(model, result, mark))
        if on_round is not None:
            on_round(refined)
        model = refined.model
        rounds += 1


def _solve_size(model: Model) -> float:
    """The model size: the largest extent of the initial node positions (the length
    scale of the solver's tolerances and of the estimates)."""
    from .system import DiscreteSystem

    return float(DiscreteSystem(model).size)


def node_map(old_beam, new_beam) -> np.ndarray:
    """The node of ``new_beam`` at every node of ``old_beam`` (refinement copies the
    old nodes' positions exactly; the new beam's chain holds them in order)."""
    from ..mesh.meshes import chain_nodes

    old_chain, new_chain = chain_nodes(old_beam.mesh), chain_nodes(new_beam.mesh)
    where = {tuple(new_beam.mesh.p[:, k]): k for k in new_chain}
    out = np.full(old_beam.nnodes, -1, dtype=np.int64)
    for k in old_chain:
        out[k] = where.get(tuple(old_beam.mesh.p[:, k]), -1)
    if np.any(out < 0):
        raise _checks.InputError(
            f"{old_beam.label()}: the refined beam does not hold every node of the original")
    return out


def carry_recorder(rec, old: Model, new: Model):
    """A recorder of ``old`` on the refined model ``new`` (the same beams in order, the
    same points: node indices mapped by :func:`node_map`).

    Recorders of nodes, reactions, the curve and the steps are carried; those
    that name elements or bond points by index are refused (their indices
    change when the meshes are refined).
    """
    import copy

    from ..post.recorders import ElementRecorder, InterfaceRecorder, StepsRecorder

    if isinstance(rec, StepsRecorder):
        return StepsRecorder(new, rec.name)
    if isinstance(rec, ElementRecorder) or (isinstance(rec, InterfaceRecorder)
                                            and list(rec.points)):
        what = "elements" if isinstance(rec, ElementRecorder) else "bond points"
        raise _checks.InputError(
            f"recorder {rec.name!r} names {what} by index, which refinement renumbers; "
            "record nodes, reactions or an interface summary instead")
    out = copy.copy(rec)
    if hasattr(rec, "model"):
        out.model = new
    beam = getattr(rec, "beam", None)
    if beam is not None:
        new_beam = new.beams[old.beams.index(beam)]
        nmap = node_map(beam, new_beam)
        out.beam = new_beam
        if hasattr(rec, "nodes"):
            out.nodes = [int(nmap[n]) for n in rec.nodes]
        if hasattr(rec, "node"):
            out.node = int(nmap[rec.node])
    return out


def solve_refined(solver: Callable, model: Model, tol: object, refinement, kwargs: dict,
                  where: str, steps: Callable):
    """``solve`` / ``solve_path`` with ``tol``: the refinement loop around the solver.

    ``steps(result)`` gives the steps whose estimates drive the rounds; the
    result gains ``refinement`` (a :class:`Refinement`).
    """
    tol = check_tol(f"{where}: tol", tol)
    if refinement is not None and not isinstance(refinement, RefinementSettings):
        raise _checks.InputTypeError(
            f"{where}: refinement must be a RefinementSettings, got "
            f"{type(refinement).__name__}")
    for key in ("observer", "resume"):
        if kwargs.get(key) is not None:
            raise _checks.InputError(
                f"{where}: {key} cannot be combined with tol (the meshes change between "
                "the rounds); refine first, then solve the refined model "
                "(result.model) with it")
    if not isinstance(model, Model):
        raise _checks.InputTypeError(
            f"{where}: model must be a Model, got {type(model).__name__}")
    size = _solve_size(model)
    result, record = refine_to_tolerance(
        model, lambda m: solver(m, **kwargs),
        lambda r: position_measure(r, steps(r), size), tol, refinement,
        scale=size, quantity="node positions", where=where)
    result.refinement = record
    return result
