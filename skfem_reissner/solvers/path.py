"""Arc-length path following (load and displacement control, limit points).

:func:`follow_path` is the generic continuation loop (a problem object
provides the linearisation, the two solves and the update);
:func:`solve_path` runs it on a :class:`~skfem_reissner.Model`.

Three safeguards make a path either right or say why not:

* **Jumps.** A problem may measure how much its state changed in one step
  (``state_change``; for a model: the distance of every interface point
  across its law's transition, in units of the law's width ``w``). A step
  that changes it by more than ``ArcLengthSettings.max_state_change`` is
  cut back; if even the smallest arc length jumps, the run stops with
  ``converged=False`` and says where.
* **Extrema.** Limit points (turns of the load factor) and the extrema of
  a monitored quantity are located between the path points to
  ``locate_tol`` by re-solving from the last point before them with shorter
  arc lengths (safeguarded parabolic search along the path); the located
  points are reported (:class:`LocatedPoint`), the path itself keeps its
  points.
* **Loops.** A path that comes back to one of its earlier points is going
  round a closed loop (it reached it by jumping between branches): the run
  stops with ``converged=False`` and a message instead of stepping on.
"""

from __future__ import annotations

import copy
import logging
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .. import _checks
from .._threads import with_single_threaded_blas
from ..linalg.assembly import SingularMatrixError, block_matvec
from ..model import Model
from .iteration import _accept, _increment, _linearize, _recover, _residual_check
from .newton import (
    Checkpoint,
    StepObserver,
    _histories,
    _newton,
    _resumed_result,
    _stop_message,
    _store,
)
from .result import Result
from .settings import DEFAULT_SETTINGS, NewtonSettings
from .system import DiscreteSystem, MechanismError, _mechanism_message

__all__ = ["ArcLengthSettings", "LocatedPoint", "PathPoint", "follow_path", "solve_path"]

log = logging.getLogger(__name__)

# half width, in units of w, of the window of a tanh law's transition in
# which the state-change measure counts distance changes (s = 0.9975 .. 0.0025)
_TRANSITION_HALF_WIDTH = 3.0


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
    max_state_change : float
        Largest change of the problem's state-change measure in one step
        (problems without the ``state_change`` hook have none). For a model:
        the largest change, over the interface points, of the distance
        between the paired points inside the law's transition
        ``d0 +- 3 w``, in units of ``w`` (tanh laws; other laws are not
        measured). A step above it is cut back: a sharp law otherwise lets
        a step jump from the bonded branch onto the debonded one. ``inf``
        switches the check off.
    locate : bool
        Locate limit points and the extrema of the monitored quantity
        between the path points (:class:`LocatedPoint`).
    locate_tol : float
        Relative accuracy of a located extremum's value (against the
        largest magnitude of the quantity along the path so far).
    locate_trials : int
        Largest number of re-solves per located extremum.
    detect_loops : bool
        Stop when the path comes back to one of its earlier points.
    """

    initial_increment: float = 0.05
    constraint: str = "cylindrical"
    target_iterations: int = 5
    min_arc_length: float = 1e-6
    max_arc_length: float = 10.0
    max_steps: int = 1000
    max_load_factor: float = 1.0
    min_load_factor: float = -1.0
    max_state_change: float = 1.0
    locate: bool = True
    locate_tol: float = 1e-9
    locate_trials: int = 40
    detect_loops: bool = True

    def __post_init__(self) -> None:
        def put(name, value):
            object.__setattr__(self, name, value)

        def real(name, **kw):
            put(name, _checks.real(f"ArcLengthSettings: {name}", getattr(self, name), **kw))

        def integer(name, **kw):
            put(name, _checks.integer(f"ArcLengthSettings: {name}", getattr(self, name), **kw))

        fields = type(self).__dataclass_fields__
        real("initial_increment", positive=True)
        _checks.choice("ArcLengthSettings: constraint", self.constraint,
                       ("cylindrical", "normal-plane"))
        integer("target_iterations", minimum=1)
        real("min_arc_length", positive=True)
        real("max_arc_length", positive=True)
        if not self.min_arc_length <= self.max_arc_length:
            raise _checks.InputError(
                "ArcLengthSettings: min_arc_length <= max_arc_length must hold (bounds "
                f"relative to the first arc length), got {self.min_arc_length} and "
                f"{self.max_arc_length}")
        integer("max_steps", minimum=1)
        real("max_load_factor", positive=True)
        real("min_load_factor", finite=False)
        if not self.min_load_factor < self.max_load_factor:
            raise _checks.InputError(
                f"ArcLengthSettings: min_load_factor ({self.min_load_factor}) must be smaller "
                f"than max_load_factor ({self.max_load_factor})")
        if "max_state_change" in fields:
            real("max_state_change", positive=True, finite=False)
        for name in ("locate", "detect_loops"):
            if name in fields:
                put(name, _checks.boolean(f"ArcLengthSettings: {name}", getattr(self, name)))
        if "locate_tol" in fields:
            real("locate_tol", positive=True)
        if "locate_trials" in fields:
            integer("locate_trials", minimum=1)


@dataclass
class PathPoint:
    """A converged point of a model's path (what a ``monitor`` sees).

    Attributes
    ----------
    model : Model
    state : State
    load_factor : float
    reactions : ndarray, shape (ndofs,)
        Nodal residual at the state: the support reactions at supported dofs.
    initial : State
        The initial state (for displacements).
    """

    model: Model
    state: Any
    load_factor: float
    reactions: np.ndarray
    initial: Any = field(repr=False, default=None)

    def reaction(self, beam, where) -> np.ndarray:
        """Support reaction (force, moment; global basis) at a node, (6,)."""
        node = self.model.global_node(beam, where)
        return self.reactions[6 * node : 6 * node + 6].copy()

    def positions(self, beam) -> np.ndarray:
        """Node positions of a beam, (3, nnodes)."""
        return self.state.positions[:, self.model.node_slice(beam)]

    def displacements(self, beam) -> np.ndarray:
        """Node displacements from the initial state, (3, nnodes)."""
        ns = self.model.node_slice(beam)
        return self.state.positions[:, ns] - self.initial.positions[:, ns]


@dataclass
class LocatedPoint:
    """An extremum located between two path points.

    Attributes
    ----------
    quantity : {"load factor", "monitor"}
        What has the extremum: the load factor (a limit point) or the
        monitored quantity.
    kind : {"maximum", "minimum"}
    value : float
        The quantity at the located point.
    load_factor : float
    arclength : float
        Path parameter: the summed chord lengths (translations, as the arc
        length measures them) from the start.
    after_step : int
        The stored path point just before it.
    located : bool
        True if the value is within ``locate_tol`` of the extremum (the
        safeguarded parabola through the closest samples agrees); false if
        the search stopped first (see ``message``), the value is then the
        best one found.
    uncertainty : float
        Estimated distance of ``value`` from the extremum (relative to the
        quantity's scale along the path).
    trials : int
        Re-solves spent.
    message : str
    monitor : float or None
        The monitored quantity at the located point (when there is one).
    state : object
        The state at the located point.
    point : PathPoint or None
        The same as a :class:`PathPoint` (models only: reactions and
        positions at the located point).
    """

    quantity: str
    kind: str
    value: float
    load_factor: float
    arclength: float
    after_step: int
    located: bool
    uncertainty: float
    trials: int
    message: str
    monitor: float | None = None
    state: Any = field(repr=False, default=None)
    point: PathPoint | None = field(repr=False, default=None)
    lin: Any = field(repr=False, default=None)


def _law_scales(law) -> tuple[float, float] | None:
    """``(d0, w)`` of a law with a transition (tanh laws, also wrapped), or None.

    A law may offer them itself as ``length_scales() -> (d0, w)``.
    """
    own = getattr(law, "length_scales", None)
    if callable(own):
        return own()
    d0, w = getattr(law, "d0", None), getattr(law, "w", None)
    if d0 is not None and w is not None:
        return float(d0), float(w)
    inner = getattr(law, "law", None)
    return None if inner is None else _law_scales(inner)


class _ModelPath:
    """The path-following problem of a model (see :func:`follow_path`)."""

    def __init__(self, comp: DiscreteSystem, settings: NewtonSettings) -> None:
        self.comp = comp
        self.settings = settings
        self.rates = comp.target_rates()
        self._scales = [_law_scales(itf.law) for itf in comp.interfaces]
        self._measured: list = []  # (state, scaled distances) of the last two states

    def converged(self, state, lam, it, dprev):
        """(linearization, converged, message) at a state."""
        comp, settings = self.comp, self.settings
        lin = _linearize(comp, state, lam, load_rates=True)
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
        if lin.rate_nodal is not None:
            # distributed loads act inside the elements: their condensed rate
            rhs_b -= np.bincount(comp.edofs.ravel(), lin.rate_nodal.ravel(), comp.model.ndofs)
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

    def update_with_load(self, state, lin, dx, dlam):
        """Apply a nodal increment with the load factor's step ``dlam``: the
        element unknowns follow both (distributed loads act inside the elements)."""
        return _recover(self.comp, state, lin, dx, dlam)

    def newton(self, state, lam, lam_from=None):
        """Plain Newton solve at a fixed load factor from a state converged at
        ``lam_from`` (prescribed rotations continue along their path):
        (state, its, ok, message)."""
        out = _newton(self.comp, state, lam, self.settings, lam_from)
        return out[0], out[1], out[2], out[5]

    # -- optional hooks of follow_path ----------------------------------------
    def _scaled_distances(self, state) -> list:
        for st, x in self._measured:
            if st is state:
                return x
        out = []
        for itf, sc in zip(self.comp.interfaces, self._scales):
            if sc is None:
                out.append(None)
                continue
            d0, w = sc
            gap = itf.gaps(self.comp, state)[0]
            d = np.sqrt(np.einsum("ni,ni->n", gap, gap))
            h = _TRANSITION_HALF_WIDTH
            out.append(np.clip((d - d0) / w, -h, h))
        self._measured = [*self._measured[-1:], (state, out)]
        return out

    def state_change(self, old, new) -> tuple[float, str]:
        """Largest change of an interface point's distance across its law's
        transition (``d0 +- 3 w``) in units of ``w``, and where it is."""
        if not any(sc is not None for sc in self._scales):
            return 0.0, ""
        worst, where = 0.0, ""
        for i, (xo, xn) in enumerate(zip(self._scaled_distances(old),
                                         self._scaled_distances(new))):
            if xo is None:
                continue
            dx = np.abs(xn - xo)
            j = int(np.argmax(dx))
            if dx[j] > worst:
                itf = self.comp.interfaces[i]
                worst = float(dx[j])
                where = (f"interface {i} ({itf.spec.name or 'unnamed'}) at arc length "
                         f"{itf.arclength[j]:.6g} of layer A, "
                         f"{int(np.count_nonzero(dx > 1.0))} points beyond w")
        return worst, where

    def save(self):
        """The interfaces' law histories (restored before re-solving from a point)."""
        return _histories(self.comp)

    def restore(self, token) -> None:
        """Put back histories saved by :meth:`save`."""
        for itf, h in zip(self.comp.interfaces, token):
            itf.history = None if h is None else np.array(h, copy=True)


def _arc_step(problem, state, lam, ds, direction, max_iterations, constraint):
    """One arc-length step (predictor and corrector) from a converged state.

    Returns (state, lam, iterations, converged, lin, message, Du).
    """
    Du = None
    dprev = None
    for it in range(max_iterations + 1):
        try:
            lin, ok, why = problem.converged(state, lam, it, dprev)
        except (SingularMatrixError, np.linalg.LinAlgError, ArithmeticError) as err:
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
        if hasattr(problem, "update_with_load"):
            state, dprev = problem.update_with_load(state, lin, dx, dlam)
        else:
            state, dprev = problem.update(state, lin, dx)
        lam = lam + dlam
        Du = Du + dx
    return state, lam, max_iterations, False, None, (
        f"no convergence in {max_iterations} iterations"), Du


@dataclass
class _Point:
    """A stored path point, as the extremum search needs it."""

    index: int
    s: float
    lam: float
    state: Any
    lin: Any
    monitor: float | None
    token: Any
    chord: np.ndarray | None  # translations from the previous point to this one


def _parabola(a, b, c):
    """Vertex (x, f) of the parabola through three (x, f) samples, or None."""
    (xa, fa), (xb, fb), (xc, fc) = a, b, c
    den = (xb - xa) * (fb - fc) - (xb - xc) * (fb - fa)
    if den == 0.0:
        return None
    num = (xb - xa) ** 2 * (fb - fc) - (xb - xc) ** 2 * (fb - fa)
    x = xb - 0.5 * num / den
    # value of the interpolating parabola at its vertex
    d1 = (fb - fa) / (xb - xa)
    d2 = (fc - fb) / (xc - xb)
    curv = (d2 - d1) / (xc - xa)
    if curv >= 0.0:
        return None
    f = fb + d1 * (x - xb) + curv * (x - xa) * (x - xb)
    return x, f


_GOLD = 0.3819660112501051


def _locate(problem, pts, quantity, kind, value_of, scale, arc, max_iterations, restore):
    """Locate an extremum of ``value_of`` bracketed by three path points.

    ``pts`` are the last three stored points, the middle one the best: the
    extremum lies between the first and the last. Each trial re-solves an
    arc-length step from the stored point before the trial parameter, of
    chord length up to it (the histories of the interface laws put back to
    that point), so the path points are left as they are.
    """
    sign = 1.0 if kind == "maximum" else -1.0
    p0, p1, p2 = pts
    leave = {p0.index: p1.chord, p1.index: p2.chord}
    # samples: (s, signed value, state, lam, lin)
    samples = [(p.s, sign * value_of(p.state, p.lam, p.lin), p.state, p.lam, p.lin)
               for p in pts]
    tol = arc.locate_tol * scale
    located, uncertainty, message = False, np.inf, ""
    trials, golden_next = 0, False
    last_width = np.inf
    while True:
        samples.sort(key=lambda t: t[0])
        i = max(range(len(samples)), key=lambda k: samples[k][1])
        if i == 0 or i == len(samples) - 1:
            message = "the best sample reached the end of the bracket"
            break
        a, b, c = samples[i - 1], samples[i], samples[i + 1]
        vert = _parabola(a[:2], b[:2], c[:2])
        spread = b[1] - min(a[1], c[1])
        if vert is not None:
            uncertainty = max(vert[1] - b[1], 0.0)
            if uncertainty <= tol and spread <= 1e4 * tol:
                located = True
                break
        width = c[0] - a[0]
        if width <= 1e-14 * max(abs(b[0]), 1.0):
            located = spread <= 1e4 * tol
            message = "" if located else "the bracket shrank to round-off"
            break
        if trials >= arc.locate_trials:
            message = f"not located to {arc.locate_tol:g} in {trials} re-solves"
            break
        # safeguarded parabolic step (golden section when it does not shrink
        # the bracket fast enough or falls outside it)
        x = None if (vert is None or golden_next) else vert[0]
        if x is not None and not (a[0] < x < c[0]):
            x = None
        if x is not None:
            gap = 1e-3 * width
            x = min(max(x, a[0] + gap), c[0] - gap)
            if abs(x - b[0]) < gap:
                x = b[0] + (gap if c[0] - b[0] > b[0] - a[0] else -gap)
        if x is None:
            x = (b[0] + _GOLD * (c[0] - b[0]) if c[0] - b[0] > b[0] - a[0]
                 else b[0] - _GOLD * (b[0] - a[0]))
        golden_next = width > 0.6 * last_width
        last_width = width
        for _retry in range(4):
            base = p1 if x > p1.s else p0
            if restore is not None:
                restore(base.token)
            direction = leave[base.index]
            new, lam, _its, ok, lin, why, Du = _arc_step(
                problem, base.state, base.lam, x - base.s, direction, max_iterations,
                arc.constraint)
            trials += 1
            if ok and Du is not None and np.dot(problem.norm_part(Du), direction) <= 0.0:
                ok, why = False, "it turned back"
            if ok:
                break
            # a trial the corrector cannot reach: halfway back to the best sample
            x = 0.5 * (x + b[0])
        if not ok:
            message = f"a re-solve failed ({why})"
            break
        s = base.s + float(np.linalg.norm(problem.norm_part(Du)))
        if not (samples[0][0] < s < samples[-1][0]) or any(
                abs(s - q[0]) <= 1e-15 * max(abs(s), 1.0) for q in samples):
            # the chord does not parametrise the path here: stop with the best
            message = "the path parameter of a re-solve fell outside the bracket"
            break
        samples.append((s, sign * value_of(new, lam, lin), new, lam, lin))
    samples.sort(key=lambda t: t[0])
    best = max(samples, key=lambda t: t[1])
    after = p0.index if best[0] < p1.s else (p1.index if best[0] < p2.s else p2.index)
    if not located and not message:
        message = f"not located to {arc.locate_tol:g}"
    return LocatedPoint(
        quantity=quantity, kind=kind, value=sign * best[1], load_factor=float(best[3]),
        arclength=float(best[0]), after_step=after, located=located,
        uncertainty=float(uncertainty / scale) if np.isfinite(uncertainty) else np.inf,
        trials=trials, message=message or "located", state=best[2], lin=best[4])


@dataclass
class _Walk:
    """Everything the continuation loop carries from one path point to the next.

    It is what a checkpoint stores (:meth:`snapshot`): a walk resumed from
    its snapshot takes the same steps as one that was never interrupted.
    """

    state: Any
    lam: float
    ds0: float
    ds: float
    direction: np.ndarray | None = None
    dlam_prev: float | None = None
    limits: list = field(default_factory=list)
    steps: int = 0
    pts: list = field(default_factory=list)
    scale_lam: float = 0.0
    scale_mon: float = 0.0
    u_path: Any = None
    jumps: int = 0
    last_jump: str = ""
    seen_limits: list = field(default_factory=list)

    def snapshot(self) -> _Walk:
        """A picklable copy: the stored points keep of their linearisation only
        the nodal residual ``R`` (all that the extremum search reads from it)."""
        pts = [replace(p, lin=None if p.lin is None else _ResidualOnly(p.lin.R))
               for p in self.pts]
        return replace(self, pts=pts, limits=list(self.limits),
                       seen_limits=list(self.seen_limits), u_path=copy.deepcopy(self.u_path))


@dataclass
class _ResidualOnly:
    """The part of a linearisation kept for a stored path point."""

    R: np.ndarray


#: Message of :func:`follow_path` when ``after_step`` asked it to stop.
STOPPED = "stopped on request"


def follow_path(problem, state, arc: ArcLengthSettings, max_iterations: int,
                on_step=None, monitor=None, on_located=None, *, after_step=None,
                resume: _Walk | None = None):
    """Arc-length continuation of a problem from a converged state at load factor 0.

    Parameters
    ----------
    problem : object
        Provides ``converged(state, lam, it, dprev)``, ``solve_ab(state,
        lin)``, ``norm_part(v)``, ``update(state, lin, dx)`` and
        ``newton(state, lam, lam_from)`` (see :class:`_ModelPath`). Optional hooks:
        ``update_with_load(state, lin, dx, dlam)``, used instead of ``update``
        (unknowns that are not in ``dx`` but move with the load factor),
        ``state_change(old, new) -> float or (float, str)`` (a measure of
        how much the state changed in one step, bounded by
        ``arc.max_state_change``; the string says where), ``save() ->
        token`` and ``restore(token)`` (history variables committed by
        ``on_step``, put back before the extremum search re-solves from an
        earlier point).
    state : object
        Converged state at load factor 0.
    arc : ArcLengthSettings
    max_iterations : int
        Corrector iterations per step.
    on_step : callable, optional
        ``on_step(state, lam, iterations, lin)`` for every converged point.
    monitor : callable, optional
        ``monitor(state, lam, lin) -> float``, a quantity whose extrema along
        the path are located (as the load factor's are: its limit points).
    on_located : callable, optional
        ``on_located(point)`` with a :class:`LocatedPoint` for every located
        extremum, in path order.
    after_step : callable, optional
        ``after_step(walk) -> bool`` once a point is complete (its extrema
        located, the next arc length chosen): ``walk.snapshot()`` is a
        checkpoint to resume from; returning True stops the walk (message
        :data:`STOPPED`).
    resume : _Walk, optional
        A snapshot taken by ``after_step``: the walk continues from it
        (``state`` is then ignored; the problem's histories are put back).

    Returns
    -------
    tuple
        ``(state, lam, limit_steps, converged, message)``: ``limit_steps``
        counts converged points (1 = first) after which the load factor
        turned; ``converged`` is true when ``arc.max_load_factor`` was
        reached without a jump that could not be resolved.
    """
    change = getattr(problem, "state_change", None)
    if not np.isfinite(arc.max_state_change):
        change = None
    save = getattr(problem, "save", None)
    restore = getattr(problem, "restore", None)
    if resume is None:
        lin0, _, _ = problem.converged(state, 0.0, 0, None)
        _, b = problem.solve_ab(state, lin0)
        ds0 = arc.initial_increment * np.linalg.norm(problem.norm_part(b))
        if not ds0 > 0:
            raise ValueError("the loads and prescribed motions move nothing: no path to follow")
        mon0 = None if monitor is None else monitor(state, 0.0, lin0)
        w = _Walk(state=state, lam=0.0, ds0=ds0, ds=ds0,
                  pts=[_Point(0, 0.0, 0.0, state, lin0, mon0,
                              save() if save is not None else None, None)],
                  scale_mon=0.0 if monitor is None else abs(mon0),
                  u_path=(_PathTrace(np.zeros_like(problem.norm_part(b)))
                          if arc.detect_loops else None))
    else:
        w = resume.snapshot()
        if restore is not None and w.pts[-1].token is not None:
            restore(w.pts[-1].token)
    ds0 = w.ds0
    while w.steps < arc.max_steps:
        state, lam, ds, direction, dlam_prev = w.state, w.lam, w.ds, w.direction, w.dlam_prev
        new, lam_new, its, ok, lin, why, Du = _arc_step(
            problem, state, lam, ds, direction, max_iterations, arc.constraint)
        landed = False
        jump = ""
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
            new, its, ok, why = problem.newton(state, arc.max_load_factor, lam)
            if ok:
                lam_new, landed = arc.max_load_factor, True
                lin, _, _ = problem.converged(new, lam_new, 0, None)
        measure = 0.0
        if ok and change is not None:
            out = change(state, new)
            measure, where = out if isinstance(out, tuple) else (out, "")
            if measure > arc.max_state_change:
                ok = False
                jump = (f"the state changed by {measure:.3g} in one step (at most "
                        f"{arc.max_state_change:g}" + (f"; {where}" if where else "") + ")")
                why = jump
        if not ok:
            factor = 0.5
            if jump:
                w.jumps += 1
                w.last_jump = jump
                factor = float(np.clip(0.8 * arc.max_state_change / measure, 0.1, 0.5))
            w.ds = ds = ds * factor
            log.info("arc-length step failed (%s); arc length cut to %.3g", why, ds)
            if ds < arc.min_arc_length * ds0:
                if w.last_jump:
                    why = f"{why}; before it, {w.last_jump}" if not jump else jump
                    return state, lam, w.limits, False, (
                        f"the path jumps at load factor {lam:.6g}: {why} even with the arc "
                        f"length cut below {arc.min_arc_length:g} of the first, so the "
                        f"equilibrium path is not continuous at this resolution (a point "
                        f"snaps through its law's transition); refine the mesh where the "
                        f"state jumps (near the bond ends), widen the law's transition w or "
                        f"lower min_arc_length")
                return state, lam, w.limits, False, (
                    f"arc-length step failed ({why}) and the arc length fell below "
                    f"{arc.min_arc_length:g} of the first")
            continue
        w.steps += 1
        steps = w.steps
        w.last_jump = ""
        dlam = lam_new - lam
        if dlam_prev is not None and dlam != 0.0 and np.sign(dlam) != np.sign(dlam_prev):
            w.limits.append(steps - 1)
        state, lam = new, lam_new
        w.state, w.lam = state, lam
        if on_step is not None:
            on_step(state, lam, its, lin)
        chord = problem.norm_part(Du) if Du is not None else None
        pts = w.pts
        s = pts[-1].s + (float(np.linalg.norm(chord)) if chord is not None else 0.0)
        point = _Point(steps, s, lam, state, lin,
                       None if monitor is None else monitor(state, lam, lin),
                       save() if save is not None else None, chord)
        pts = w.pts = [*pts[-2:], point]
        w.scale_lam = max(w.scale_lam, abs(lam))
        if monitor is not None:
            w.scale_mon = max(w.scale_mon, abs(point.monitor))
        if arc.locate and len(pts) == 3 and not landed and all(
                p.chord is not None for p in pts[1:]):
            found = _locate_extrema(problem, pts, monitor, w.scale_lam, w.scale_mon, arc,
                                    max_iterations, restore, on_located)
            repeat = _repeated_limit(found, w.seen_limits, monitor, w.scale_lam, w.scale_mon)
            if repeat is not None:
                return state, lam, w.limits, False, (
                    f"the path repeats its limit point after step {repeat[0]} at step "
                    f"{repeat[1]} (load factor {repeat[2]:.9g}"
                    + ("" if monitor is None else " and the monitored value")
                    + f" equal; {len(w.limits)} limit points so far): the follower "
                    f"is going round a loop of equilibria (or its mirror image under a "
                    f"symmetry of the model), which it can only have reached by jumping or "
                    f"switching between branches (at a bifurcation or where a coarse mesh "
                    f"lets points snap one by one); refine the mesh where the state jumps "
                    f"(near the bond ends), lower max_arc_length or max_state_change")
        if Du is not None and not landed:
            w.direction = problem.norm_part(Du)
        if w.u_path is not None and chord is not None:
            u = w.u_path.last + chord
            back = w.u_path.loop_back(u, chord)
            w.u_path.append(u)
            if back is not None:
                return state, lam, w.limits, False, (
                    f"the path came back to its point of step {back} at step {steps} "
                    f"(load factor {lam:.6g}, {len(w.limits)} limit points so far): the "
                    f"follower is going round a closed loop of equilibria, which it can only "
                    f"have reached by jumping or switching between branches (at a "
                    f"bifurcation or where a coarse mesh lets points snap one by one); "
                    f"refine the mesh where the state jumps (near the bond ends), lower "
                    f"max_arc_length or max_state_change")
        w.dlam_prev = dlam if dlam != 0.0 else dlam_prev
        if lam >= arc.max_load_factor - 1e-14:
            return state, lam, w.limits, True, "converged"
        if lam < arc.min_load_factor:
            return state, lam, w.limits, False, f"load factor fell below {arc.min_load_factor}"
        grow = np.sqrt(arc.target_iterations / max(its, 1))
        if measure > 0.0:
            # the next step should keep the state change within its bound
            grow = min(grow, max(0.9 * arc.max_state_change / measure, 0.5))
        ds = float(np.clip(ds * grow, 0.5 * ds, 2.0 * ds))
        w.ds = float(np.clip(ds, arc.min_arc_length * ds0, arc.max_arc_length * ds0))
        if after_step is not None and after_step(w):
            return state, lam, w.limits, False, STOPPED
    return w.state, w.lam, w.limits, False, (
        f"stopped after {arc.max_steps} steps at load factor {w.lam:.6g}")


class _PathTrace:
    """The path's points in the measured unknowns, for :meth:`loop_back`.

    Points, the chords between them and their squared lengths live in
    arrays that grow by doubling, so that each step costs one pass over the
    earlier segments (no copy of the whole path per step).
    """

    def __init__(self, start: np.ndarray) -> None:
        self._points = np.empty((16, start.size))
        self._seg = np.empty((16, start.size))
        self._ll = np.empty(16)
        self._points[0] = start
        self.n = 1

    @property
    def last(self) -> np.ndarray:
        return self._points[self.n - 1]

    def append(self, u: np.ndarray) -> None:
        if self.n == self._points.shape[0]:
            grow = lambda a: np.concatenate([a, np.empty_like(a)])
            self._points, self._seg, self._ll = grow(self._points), grow(self._seg), \
                grow(self._ll)
        seg = u - self._points[self.n - 1]
        self._seg[self.n - 1] = seg
        self._ll[self.n - 1] = seg @ seg
        self._points[self.n] = u
        self.n += 1

    def loop_back(self, u: np.ndarray, chord: np.ndarray) -> int | None:
        """An earlier path segment (not the last few) that the step to ``u`` runs along.

        The new point lies within a tenth of the step of an old segment (the
        chords between stored points) and the step runs in the same direction
        as that segment: the path is retracing itself.
        """
        step = float(np.linalg.norm(chord))
        if self.n < 10 or step == 0.0:
            return None
        m = self.n - 6  # segments between the points before the last five
        seg, ll = self._seg[:m], self._ll[:m]
        rel = u - self._points[:m]
        t = np.clip(np.einsum("ij,ij->i", rel, seg)
                    / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
        dist = np.linalg.norm(rel - t[:, None] * seg, axis=1)
        near = np.flatnonzero(dist < 0.1 * step)
        if near.size == 0:
            return None
        cos = seg[near] @ chord / (np.sqrt(ll[near]) * step + 1e-300)
        same = near[cos > 0.9]
        return int(same[0]) if same.size else None


def _locate_extrema(problem, pts, monitor, scale_lam, scale_mon, arc, max_iterations,
                    restore, on_located):
    """Locate the extrema of the load factor and the monitor bracketed by ``pts``."""
    checks = [("load factor", [p.lam for p in pts], lambda st, lam, lin: lam, scale_lam)]
    if monitor is not None:
        checks.append(("monitor", [p.monitor for p in pts], monitor, scale_mon))
    found = []
    for quantity, v, fn, scale in checks:
        d1, d2 = v[1] - v[0], v[2] - v[1]
        if d1 * d2 >= 0.0:
            continue
        kind = "maximum" if d1 > 0 else "minimum"
        loc = _locate(problem, pts, quantity, kind, fn, max(scale, 1e-300), arc,
                      max_iterations, restore)
        if monitor is not None:
            loc.monitor = float(monitor(loc.state, loc.load_factor, loc.lin))
        found.append(loc)
        log.info("%s %s located: %.12g at step %d+ (%s, %d re-solves)", quantity, kind,
                 loc.value, loc.after_step, loc.message, loc.trials)
        if on_located is not None:
            on_located(loc)
    if found and restore is not None:
        restore(pts[-1].token)
    return found


def _repeated_limit(found, seen, monitor, scale_lam, scale_mon):
    """(earlier step, step, load factor) if a located limit point repeats an earlier one.

    Equal load factor (to 1e-8 of its scale) and monitored value (to 1e-4:
    it is not stationary there, so it is located less closely) at two limit
    points of the same kind: the path is at the same point again or at its
    mirror image, and from there it can only repeat itself.
    """
    for loc in found:
        if loc.quantity != "load factor" or not loc.located:
            continue
        m = loc.monitor
        for kind, lam, mon, after in seen:
            if (kind == loc.kind and after < loc.after_step - 3
                    and abs(lam - loc.load_factor) <= 1e-8 * max(scale_lam, 1e-300)
                    and (m is None or abs(m - mon) <= 1e-4 * max(scale_mon, 1e-300))):
                return after, loc.after_step, loc.load_factor
        seen.append((loc.kind, loc.load_factor, m, loc.after_step))
    return None


@with_single_threaded_blas
def solve_path(
    model: Model,
    *,
    settings: NewtonSettings | None = None,
    arc: ArcLengthSettings | None = None,
    progress=None,
    monitor=None,
    observer: StepObserver | None = None,
    resume: Checkpoint | None = None,
    tol: float | None = None,
    refinement=None,
    **overrides,
) -> Result:
    """Follow the equilibrium path with arc-length continuation.

    The load factor scales the loads and the prescribed displacements and
    rotations, so the same routine does load control and displacement
    control (a prescribed end displacement as the control). Limit points
    (where the load factor turns) are reported in ``result.limit_points``
    and located between the path points in ``result.located_limits``;
    snap-backs are followed. Steps that would jump across an interface
    law's transition are cut back (``max_state_change``).

    Parameters
    ----------
    model : Model
        Distributed loads (:meth:`Model.distributed_force`, ``distributed_moment``) scale with the
        load factor like the point loads; their load-factor derivative acts
        inside the elements and enters the path through the condensation
        (the element equations are then evaluated with numpy).
    settings : NewtonSettings, optional
        Tolerances; ``max_iterations`` bounds the corrector.
    arc : ArcLengthSettings, optional
        Path-following controls; keyword ``overrides`` replace fields of
        either settings object.
    progress : callable, optional
        ``progress(step, load_factor, iterations)`` after every converged point.
    monitor : callable, optional
        ``monitor(point) -> float`` of a :class:`PathPoint` (e.g. a reaction:
        ``lambda p: p.reaction(beam, "start")[0]``); its extrema along the
        path are located in ``result.located_extrema``.
    observer : StepObserver, optional
        Told of every stored point and asked between points whether to stop
        (streamed output, checkpoints, interruption).
    resume : Checkpoint, optional
        Continue a path from a checkpoint made by ``observer`` (with its step
        records): the same model and arguments give the same points, located
        extrema and limit points as a run that was never interrupted.
    tol : float, optional
        Refine the meshes until the largest estimated position error over
        the driving path points, relative to the model size (the largest
        extent of the initial node positions), is at most ``tol`` and
        reliable (:mod:`skfem_reissner.solvers.adaptive`). The driving points are
        the last one, the one of the largest displacement and those either
        side of every located limit point and monitored extremum: a path's
        largest discretisation error sits where it is deformed most, and
        its limit points and extrema are what it is followed for; the last
        point alone may be an unloaded state that every mesh gets right.
        Each round follows the path from the start on the refined meshes.
    refinement : RefinementSettings, optional
        The budget (rounds, elements) and marking rule of ``tol``.

    Returns
    -------
    Result
        Every converged point of the path; ``converged`` is true when
        ``arc.max_load_factor`` was reached; ``message`` says why not
        (a jump that could not be resolved, a closed loop, a failed step).
        Two attributes are added: ``located_limits`` (list of
        :class:`LocatedPoint`, the limit points located to ``locate_tol``)
        and ``located_extrema`` (the monitor's extrema).

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1e3, 1e3, 1e3, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> model.force(beam, "end", [0.0, -2.0, 0.0])
    >>> result = sr.solve_path(model)
    >>> result.converged, float(result.load_factors[-1]), result.located_limits
    (True, 1.0, [])
    """
    if tol is not None:  # the refinement loop around this path
        from .adaptive import path_steps, solve_refined

        kwargs = dict(settings=settings, arc=arc, progress=progress, monitor=monitor,
                      observer=observer, resume=resume, **overrides)
        return solve_refined(solve_path, model, tol, refinement, kwargs, "solve_path",
                             path_steps)
    if refinement is not None:
        raise _checks.InputError("solve_path: refinement is given without tol")
    if not isinstance(model, Model):
        raise _checks.InputTypeError(
            f"solve_path: model must be a Model, got {type(model).__name__}")
    if settings is not None and not isinstance(settings, NewtonSettings):
        raise _checks.InputTypeError(
            f"solve_path: settings must be a NewtonSettings, got {type(settings).__name__}")
    if arc is not None and not isinstance(arc, ArcLengthSettings):
        raise _checks.InputTypeError(
            f"solve_path: arc must be an ArcLengthSettings, got {type(arc).__name__}")
    _checks.callable_or_none("solve_path: progress", progress)
    settings = settings or DEFAULT_SETTINGS
    arc = arc or ArcLengthSettings()
    fields_n = set(NewtonSettings.__dataclass_fields__)
    fields_a = set(ArcLengthSettings.__dataclass_fields__)
    unknown = set(overrides) - fields_n - fields_a
    if unknown:
        raise _checks.InputTypeError(
            f"solve_path: unknown settings: {sorted(unknown)}; NewtonSettings has "
            f"{sorted(fields_n)}, ArcLengthSettings {sorted(fields_a)}")
    settings = replace(settings, **{k: v for k, v in overrides.items() if k in fields_n})
    arc = replace(arc, **{k: v for k, v in overrides.items() if k in fields_a})
    if arc.constraint not in ("cylindrical", "normal-plane"):
        raise ValueError(f"constraint must be 'cylindrical' or 'normal-plane', got {arc.constraint!r}")
    if not arc.max_state_change > 0:
        raise ValueError(f"max_state_change must be positive, got {arc.max_state_change}")
    t0 = time.perf_counter()
    comp = DiscreteSystem(model)
    msg = _mechanism_message(model, comp)
    if msg:
        raise MechanismError(msg)
    if observer is not None and not isinstance(observer, StepObserver):
        raise _checks.InputTypeError(
            f"solve_path: observer must be a StepObserver, got {type(observer).__name__}")
    state = comp.initial
    located_limits: list[LocatedPoint] = []
    located_extrema: list[LocatedPoint] = []
    walk = None
    elapsed0 = 0.0
    if resume is None:
        lin0 = _linearize(comp, state, 0.0)
        result = Result(model, progress=progress, observer=observer)
        result._compiled = comp
        _store(result, comp, state, 0.0, 0, lin0.R, [], lin0.mu)
    else:
        result = _resumed_result(model, comp, resume, "path", progress, observer)
        walk = resume.loop["walk"]
        if resume.loop["arc"] != arc:
            raise _checks.InputError(
                "resume: the checkpoint was made with other path-following settings "
                f"({resume.loop['arc']})")
        elapsed0 = resume.elapsed

    def on_step(state, lam, its, lin):
        log.info("path point %d: load factor %.6g converged in %d iterations",
                 len(result.states), lam, its)
        for itf in comp.interfaces:
            itf.update_history(comp, state)
        _store(result, comp, state, lam, its, lin.R, [getattr(lin, "scaled", 0.0)], lin.mu)

    def point(state, lam, lin):
        return PathPoint(model, state, float(lam), lin.R, comp.initial)

    def on_located(loc: LocatedPoint):
        loc.point = point(loc.state, loc.load_factor, loc.lin)
        loc.lin = None  # the linearisation holds the tangent: not kept
        (located_limits if loc.quantity == "load factor" else located_extrema).append(loc)

    if resume is not None:
        for kind, target in (("limits", located_limits), ("extrema", located_extrema)):
            for loc, reactions in resume.loop[kind]:
                loc = replace(loc)
                loc.point = point(loc.state, loc.load_factor, _ResidualOnly(reactions))
                target.append(loc)

    def after_step(w: _Walk) -> bool:
        if observer is None:
            return False

        def checkpoint() -> Checkpoint:
            located = {kind: [(replace(loc, point=None), loc.point.reactions) for loc in locs]
                       for kind, locs in (("limits", located_limits),
                                          ("extrema", located_extrema))}
            return Checkpoint(
                "path", len(result.states), {"walk": w.snapshot(), "arc": arc, **located},
                _histories(comp),
                elapsed0 + time.perf_counter() - t0,
                [result.step_record(i) for i in range(len(result.states))])

        return bool(observer.completed(result, checkpoint))

    mon = None if monitor is None else (lambda st, lam, lin: float(monitor(point(st, lam, lin))))
    _, _, limits, ok, message = follow_path(
        _ModelPath(comp, settings), state, arc, settings.max_iterations, on_step,
        monitor=mon, on_located=on_located, after_step=after_step, resume=walk)
    result.limit_points = limits
    result.located_limits = located_limits
    result.located_extrema = located_extrema
    result.converged = ok
    result.message = message
    if message == STOPPED:
        result.stopped = True
        result.message = _stop_message(result)
    result.timings["total"] = elapsed0 + time.perf_counter() - t0
    return result
