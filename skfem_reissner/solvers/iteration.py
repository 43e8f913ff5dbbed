"""One Newton iteration: linearisation, residual check, increment and
recovery (their compiled passes are in :mod:`~skfem_reissner.solvers.passes`),
and the fused iteration of small models of beams alone."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..beam import element as element_kernels
from ..linalg.assembly import block_matvec
from ..math import kernels as math_kernels
from . import passes
from .state import State

if TYPE_CHECKING:
    from .settings import NewtonSettings
    from .system import DiscreteSystem


class _FusedIteration:
    """The Newton loop of a load step of a small model of beams alone, compiled
    whole, on the arrays of its discrete system laid out once.

    :meth:`newton` runs the loop of ``newton._newton`` for one load step in one
    compiled call (``passes._beam_newton``): per iteration ``passes._gather_ends``,
    the element loop, ``_beam_residual`` and the convergence test
    (``passes._residual_test``, ``passes._accepted``: the functions the
    general path calls too), then the right-hand side, the planned band sweep
    and ``passes._update_state``; the general path's passes in its order on the same
    arrays, so the iterates are those of the general path to the bit, without
    the Python work between the passes (most of the iteration of a model of a
    few elements). A failure is worded from the status the loop returns, as
    ``newton._newton`` words it. :meth:`linearize` is :func:`_linearize` with the
    norms of :func:`_residual_check` (the first linearisation of a solve). See
    :attr:`DiscreteSystem._fused` for the models it takes.
    """

    def __init__(self, comp: DiscreteSystem) -> None:
        self.comp = comp
        ka = comp._kernel_arrays
        nd, n = comp.model.ndofs, comp.model.nelems
        g, K, f, X = self.outputs = comp._kernel_outputs(False)
        self.plan = comp.assembler._planned_sweep(K)
        if self.plan is None:
            return
        self.sweep = self.plan.arguments
        head, tail = self.sweep
        # _sweep_back's arguments: k, n, n, (rhs), W, nw, U, uptr, uext
        self.back = ((head[10], head[11], head[12]), tail[1:6])
        L, K0 = ka["static"][0], ka["static"][1]
        self.gather = (comp.ea, comp.eb, L, K0, ka["lock_band"], *ka["ends"])
        self.loop = (*ka["static"], *ka["ends"], ka["compliance"], g, K, f, X, *ka["tables"],
                     ka["global"], *ka["loads"])
        self.loop_tail = (False, ka["no_rate"], ka["no_rate"], 0, n)
        self.residual = (np.ascontiguousarray(comp.F_dead), ka["dofs"], g, ka["free"])
        self.zero_targets = np.zeros(nd)
        self.norms = ka["norms"]
        self.fd = np.ascontiguousarray(comp.assembler.free_dofs, dtype=np.int64)
        self.rhs, self.dx = np.empty(nd), np.empty(nd)
        self.xt = np.empty((1, self.fd.size))
        self.update = (ka["dofs"], ka["no_rates"], math_kernels._COEF, math_kernels._XS)
        self.F = np.empty(nd)

    def newton(self, state: State, lam: float, settings: NewtonSettings):
        """The Newton loop of ``newton._newton`` for one load step in one compiled
        call (``passes._beam_newton``), with its outcome: ``(state, iterations,
        converged, reactions, history, message, mu)``, the failures worded as
        ``newton._newton`` words them."""
        comp = self.comp
        ka = comp._kernel_arrays
        nd = comp.model.ndofs
        R = np.empty(nd)
        history = np.empty(settings.max_iterations + 1)
        test = (*comp._test_scales, settings.force_tol, settings.moment_tol,
                settings.displacement_tol, settings.rotation_tol, comp.coordinate_scale,
                comp.shortest_element)
        head, tail = self.sweep
        sizes, ring = self.back
        try:
            status, its, dr, dt, info, worst, arrays = passes._beam_newton(
                _state_arrays(state), self.gather, self.loop, self.loop_tail,
                (*self.residual, self.zero_targets), self.F, R, ka["norms"], ka["parts"],
                head, self.xt, tail, sizes, ring, self.fd, self.rhs, self.dx, self.update,
                float(lam), test, settings.max_iterations, history)
        except ZeroDivisionError as err:  # as DiscreteSystem.element_system reports it
            err = np.linalg.LinAlgError(f"singular element equations ({err})")
            return state, 0, False, None, [], _failure(
                comp, "singular element equations", f"{type(err).__name__}: {err}"), None
        hist = history[:its + 1].tolist()
        if status == 0:
            return State(*arrays), its, True, R, hist, "converged", None
        last = State(*arrays)
        lin = _Linearization(*self.outputs, self.F, R, [(comp.edofs, self.outputs[1])],
                             np.zeros(nd), None, comp=comp, norms_ready=True)
        lin.worst_at = (_KINDS[worst], int(ka["norms"][1][worst]), float(ka["parts"][worst]))
        if status == 1:
            message = _failure(comp, "non-finite residual", lin.worst)
        elif status == 2:
            if info < 0:  # pragma: no cover - argument error
                raise ValueError(f"band sweep argument {-info} invalid")
            message = _failure(comp, "singular tangent", f"zero pivot at free dof {info - 1}")
        elif status == 3:
            message = _failure(comp, "singular tangent", "non-finite solution")
        else:
            message = _no_convergence(comp, lin, hist, (dr, dt), settings)
        return last, its, False, None, hist, message, None

    def linearize(self, state: State, lam: float) -> _Linearization:
        """:func:`_linearize` at ``state`` and the norms of :func:`_residual_check`."""
        comp = self.comp
        nd = comp.model.ndofs
        arrays = _state_arrays(state)
        lam = float(lam)
        passes._gather_ends(*arrays, *self.gather)
        try:
            element_kernels._element_loop(*self.loop, lam, *self.loop_tail)
        except ZeroDivisionError as err:  # as in DiscreteSystem.element_system
            raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
        F, R = np.empty(nd), np.empty(nd)
        passes._beam_residual(lam, *self.residual, arrays[4], arrays[5],
                                    self.loop[0], self.zero_targets, F, R, *self.norms)
        g, K, f, X = self.outputs
        return _Linearization(g, K, f, X, F, R, [(comp.edofs, K)], np.zeros(nd), None,
                              comp=comp, norms_ready=True)


@dataclass
class _Linearization:
    """Everything a Newton step needs at one state (targets and scaled
    residual are attached by the path follower)."""

    g: np.ndarray
    K: np.ndarray
    f: np.ndarray
    X: np.ndarray
    F: np.ndarray
    R: np.ndarray
    groups: list
    const: np.ndarray
    mu: np.ndarray | None
    #: the largest residual as (kind, index, ratio) of
    #: :meth:`DiscreteSystem.describe_residual`, put into words when asked (:attr:`worst`)
    worst_at: tuple | None = None
    #: with distributed loads on a path: the condensed element residuals'
    #: derivative with respect to the load factor, (nelems, 12), and the
    #: element unknowns' increment per unit load factor at fixed nodes, (nelems, 12)
    rate_nodal: np.ndarray | None = None
    rate_interior: np.ndarray | None = None
    comp: Any = field(default=None, repr=False)
    #: the norms of the residual check are in ``comp._kernel_arrays["norms"]``
    #: already (:class:`_FusedIteration`)
    norms_ready: bool = False

    @property
    def worst(self) -> str:
        """The largest residual in words (empty before the residual check)."""
        if self.worst_at is None or self.comp is None:
            return ""
        return self.comp.describe_residual(*self.worst_at)


def _linearize(comp: DiscreteSystem, state: State, lam: float,
               load_rates: bool = False) -> _Linearization:
    """Element equations, condensation, loads and interfaces at a state.

    ``load_rates`` (path following of a model with distributed loads) adds
    the condensed load-factor derivatives ``rate_nodal`` and ``rate_interior``.
    """
    load_rates = load_rates and comp.dl_elem.size > 0
    rate_nodal = rate_interior = None
    # the interfaces form the closure blocks they need themselves (J = None)
    J = None
    if load_rates:
        # the rate condensed in the same solve: dg_x/dlam - J_xy J_yy^-1
        # dg_y/dlam and J_yy^-1 dg_y/dlam
        g, K, f, X, rate_nodal, rate_interior = comp.element_system(state, lam, rate=True)
    else:
        g, K, f, X = comp.element_system(state, lam)
    if comp.beams_only:  # dead loads only: what load_vector and interface_terms give
        F = lam * comp.F_dead
        R = comp.nodal_residual(g, F)
        return _Linearization(g, K, f, X, F, R, [(comp.edofs, K)], np.zeros(F.shape[0]),
                              None, rate_nodal=rate_nodal, rate_interior=rate_interior,
                              comp=comp)
    F = comp.load_vector(lam, state)
    R = comp.nodal_residual(g, F)
    groups, const, mu = comp.interface_terms(state, X, J, K, R)
    if comp.follower_nodes.size:
        groups.insert(1, (comp.follower_dofs, comp.follower_tangent(state, lam)))
    if comp.form_loads:
        groups += comp.form_load_groups(state, lam)
    return _Linearization(g, K, f, X, F, R, groups, const, mu,
                          rate_nodal=rate_nodal, rate_interior=rate_interior, comp=comp)


#: The kinds of the six scaled residuals of ``passes._residual_test``, in its order.
_KINDS = ("force", "moment", "element force", "element moment", "element position closure",
          "element rotation closure")


def _residual_check(comp: DiscreteSystem, state: State, lam: float, lin: _Linearization,
                    settings: NewtonSettings, lam_state: float | None = None):
    """Scaled residual, whether it is at the round-off floor, and the targets.

    Every residual is measured in its own units against a scale of the
    problem in the same units, so that the test does not depend on the
    units, the stiffness ratios or the anisotropy of the sections:

    * nodal forces at free dofs and the element's constitutive force rows
      against the force scale ``F_s``: the largest external force, support
      reaction or element end force (the stress resultants, which the mixed
      element carries as unknowns);
    * nodal moments and the constitutive moment rows against the moment
      scale ``M_s`` (external moments, reaction moments, end moments), with
      ``M_s >= F_s * size`` and ``F_s >= M_s / size`` (a force at the lever
      of the model's size);
    * the closure conditions as strains (position mismatch over the element
      length) against ``displacement_tol`` and as angles against
      ``rotation_tol``.

    No stiffness enters a scale: a stiff component cannot widen the
    tolerance of a compliant one. ``at_floor`` is true when every residual
    is below the larger of its tolerance and the round-off level of the
    terms it sums (``passes.ROUNDOFF`` times the magnitudes: the scales, the
    penalty forces ``k |x|`` of stiff interfaces, the coordinates), which
    only matters for tolerances near machine precision or for very stiff
    interfaces. The worst residual is described in ``lin.worst``.

    Parameters
    ----------
    lam_state : float, optional
        Load factor at which ``state`` converged: the prescribed rotations'
        increments are then continued along their path (see
        :meth:`DiscreteSystem.targets`).

    Returns (scaled, at_floor, targets, tgt_ok).
    """
    g, F, R, groups = lin.g, lin.F, lin.R, lin.groups
    targets = comp.targets(lam, state, lam_state)
    ka = comp._kernel_arrays
    v, at = ka["norms"]
    if not lin.norms_ready:
        # one compiled pass for every largest entry (passes._residual_norms)
        passes._residual_norms(
            np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(R, dtype=float),
            ka["free"], np.ascontiguousarray(state.forces, dtype=float),
            np.ascontiguousarray(state.moments, dtype=float), g, ka["static"][0],
            np.ascontiguousarray(targets, dtype=float), v, at)
    parts = ka["parts"]
    test = (float(lam), *comp._test_scales, settings.force_tol, settings.moment_tol,
            settings.displacement_tol, settings.rotation_tol)
    xmax, Lmin = comp.coordinate_scale, comp.shortest_element
    scaled, at_floor, tgt_ok, worst = passes._residual_test(v, *test, 0.0, xmax, Lmin, parts)
    if len(groups) > 1 and scaled > 1.0 and math.isfinite(scaled):
        # penalty-like interfaces add k |x| (x the coordinates) to the round-off
        kitf = 0.0
        for dofs, mat in groups[1:]:
            d = np.abs(mat.diagonal(axis1=1, axis2=2))
            trans = (dofs % 6) < 3
            if trans.shape == d.shape:
                kitf = max(kitf, float(d[trans].max(initial=0.0)))
        if kitf > 0.0:
            scaled, at_floor, tgt_ok, worst = passes._residual_test(v, *test, kitf, xmax, Lmin,
                                                                    parts)
    lin.worst_at = (_KINDS[worst], int(at[worst]), float(parts[worst]))
    lin.comp = comp
    return float(scaled), bool(at_floor), targets, bool(tgt_ok)


def _accept(comp: DiscreteSystem, scaled: float, at_floor: bool, dprev,
            settings: NewtonSettings) -> bool:
    """Whether an iterate (after at least one iteration, supports on target) converged.

    Equilibrium decides together with the last increment: the scaled
    residual (:func:`_residual_check`) at most 1, or at the round-off floor,
    with a last increment below the increment tolerances; or the increment
    itself at round-off (no iteration can improve the state: Newton's
    increment is ``K^-1 R``, so an increment this small bounds the error of
    the nodal unknowns by the precision they are stored to, whatever the
    residual's scale). A small residual alone is not enough: at a singular
    point (a bifurcation, a beam closed into full loops with its end rotation
    prescribed) every state of a whole family is an equilibrium, and the
    increments along it, round-off amplified by the condition number, tell
    the iteration has not settled on one. One compiled test
    (``passes._accepted``), the one of the compiled Newton loop.
    """
    if dprev is None:
        return False
    return bool(passes._accepted(float(scaled), bool(at_floor), float(dprev[0]),
                                 float(dprev[1]), settings.displacement_tol,
                                 settings.rotation_tol, comp.size, comp.coordinate_scale))


def _increment(comp: DiscreteSystem, lin: _Linearization, dx: np.ndarray,
               extra_rhs: np.ndarray | None = None):
    """Solve the condensed system for the free dofs, ``dx`` holding the
    prescribed increments on entry (full vector, modified in place).

    With ``extra_rhs`` (ndofs,) a second right-hand side is solved with the
    same factorisation and its free-dof solution returned (arc length).
    """
    nd = comp.model.ndofs
    ka = comp._kernel_arrays
    rhs = np.negative(lin.R)
    if comp.interfaces:
        rhs -= lin.const
    passes._scatter_rows(rhs, ka["dofs"], lin.g, lin.f, True)
    if dx.any():
        for dofs, mats in lin.groups:
            rhs -= np.bincount(dofs.ravel(), block_matvec(mats, dx[dofs]).ravel(), nd)
    mats = [m for _, m in lin.groups]
    fd = comp.assembler.free_dofs
    b = rhs[fd] if extra_rhs is None else np.stack([rhs[fd], extra_rhs[fd]], axis=1)
    x = comp.assembler.solve(mats if len(mats) > 1 else mats[0], b)
    if extra_rhs is None:
        dx[fd] = x
        return None
    dx[fd] = x[:, 0]
    return x[:, 1]


_FLOAT64 = np.dtype(np.float64)


def _state_arrays(state: State) -> tuple:
    """The arrays of a state as the compiled passes take them (writable C-ordered
    float64; those of the solver's states already are, and are passed as they are)."""
    out = (state.positions, state.quaternions, state.strains, state.curvatures,
           state.forces, state.moments)
    for a in out:
        if type(a) is not np.ndarray or a.dtype is not _FLOAT64:
            break
        flags = a.flags
        if not (flags.c_contiguous and flags.writeable):
            break
    else:
        return out
    return tuple(np.array(a, dtype=float, order="C") for a in out)


def _recover(comp: DiscreteSystem, state: State, lin: _Linearization, dx: np.ndarray,
             dlam: float = 0.0):
    """Element increments from the nodal ones (and the load factor's step
    ``dlam`` where the element unknowns depend on it) and the updated state."""
    ka = comp._kernel_arrays
    rate = lin.rate_interior if dlam and lin.rate_interior is not None else ka["no_rates"]
    new = tuple(np.empty(a.shape) for a in (
        state.positions, state.quaternions, state.strains, state.curvatures, state.forces,
        state.moments))
    c = np.ascontiguousarray
    # one compiled pass: dy = -(X[:, :, 12] + X[:, :, :12] dx[dofs]) - dlam rate and
    # the update of apply_increment (quaternions multiplicatively)
    dr, dt = passes._update_state(
        *_state_arrays(state), c(dx, dtype=float), lin.X, ka["dofs"], c(rate, dtype=float),
        float(dlam), math_kernels._COEF, math_kernels._XS, *new)
    return State(*new), (dr, dt)


def _no_convergence(comp: DiscreteSystem, lin, history: list[float], dprev,
                    settings: NewtonSettings) -> str:
    """Why a Newton solve did not converge, and what to look at."""
    msg = f"no convergence in {settings.max_iterations} iterations"
    if history and dprev is not None and min(history[-3:]) <= 1.0:
        return msg + (
            f": the residual is within its tolerance ({history[-1]:.2g} of it) but the "
            f"increments do not settle (last {dprev[0]:.2g} in position, {dprev[1]:.2g} in "
            f"rotation): the tangent is singular or nearly so here (a bifurcation, or a beam "
            f"closed into full loops with its end rotation prescribed, where the equilibrium "
            f"is not unique)")
    if lin is not None and lin.worst:
        msg += f"; largest residual: {lin.worst}"
    return msg + comp.conditioning_hint()


def _failure(comp: DiscreteSystem, what: str, detail: str) -> str:
    """The words of a failed Newton step, ``what (detail)``, and the conditioning
    hint of :meth:`DiscreteSystem.conditioning_hint` (both Newton loops word
    their failures with it)."""
    return f"{what} ({detail})" + comp.conditioning_hint()
