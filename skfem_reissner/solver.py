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
import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks, fast_kernels
from . import rotations as rot
from ._threads import with_single_threaded_blas
from .assembly import Assembler, SingularMatrixError, block_matvec
from .model import DOF_NAMES, Beam, Model, Where

__all__ = ["Checkpoint", "MechanismError", "NewtonSettings", "Result", "State", "StepObserver",
           "apply_increment", "load_result", "solve"]

log = logging.getLogger(__name__)

_GAUSS = {n: np.polynomial.legendre.leggauss(n) for n in range(1, 9)}


class MechanismError(RuntimeError):
    """The supports leave rigid-body modes free."""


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
        Spin increment and closure rotation mismatch (radians).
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
        (:mod:`skfem_reissner.fast_kernels`), which takes every model. The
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
            put(name, _checks.real(f"NewtonSettings: {name}", getattr(self, name), positive=True))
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


@dataclass(frozen=True)
class State:
    """A (converged) state of the model; component-first arrays.

    Attributes
    ----------
    positions : ndarray, shape (3, nnodes)
    quaternions : ndarray, shape (4, nnodes)
    strains : ndarray, shape (3, nelems)
        Translational strain (material basis).
    curvatures : ndarray, shape (3, nelems)
        Curvature change (material basis).
    forces, moments : ndarray, shape (3, nelems)
        Force and moment at end b of each element (global basis).
    """

    positions: np.ndarray
    quaternions: np.ndarray
    strains: np.ndarray
    curvatures: np.ndarray
    forces: np.ndarray
    moments: np.ndarray


def apply_increment(state: State, dx: np.ndarray, dy: np.ndarray) -> State:
    """The one place where a Newton increment is applied.

    Positions and element unknowns are updated additively; quaternions
    multiplicatively with the spatial spin, ``q <- exp(dtheta/2) o q``, and
    renormalised.

    Parameters
    ----------
    state : State
    dx : ndarray, shape (6, nnodes)
        ``[dr; dtheta]`` per node (global basis).
    dy : ndarray, shape (12, nelems)
        ``[dGamma; dkappa; dN; dM]`` per element.

    Returns
    -------
    State

    Examples
    --------
    >>> import numpy as np
    >>> s = State(np.zeros((3, 1)), np.array([[1.0], [0], [0], [0]]),
    ...           *(np.zeros((3, 0)) for _ in range(4)))
    >>> dx = np.array([[0.0], [0], [0], [0], [0], [np.pi]])
    >>> np.round(apply_increment(s, dx, np.zeros((12, 0))).quaternions[:, 0], 12).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    q = rot.multiply(rot.from_rotation_vector(dx[3:]), state.quaternions)
    q = q / np.linalg.norm(q, axis=0)
    return State(
        state.positions + dx[:3],
        q,
        state.strains + dy[0:3],
        state.curvatures + dy[3:6],
        state.forces + dy[6:9],
        state.moments + dy[9:12],
    )


@dataclass
class Result:
    """Converged steps of a solution.

    Attributes
    ----------
    model : Model
    states : list of State
        Every converged step, starting with the initial state (load factor 0).
    load_factors : ndarray
    iterations : list of int
        Newton iterations of each step (0 for the initial state).
    converged : bool
        True if the final load factor was reached.
    message : str
        Why the run stopped.
    residual_history : list of list of float
        Scaled residual norm at each iteration of each step.
    refinement : Refinement or None
        With ``solve(..., tol=...)``: how the meshes were refined
        (:class:`~skfem_reissner.adaptive.Refinement`: rounds, elements per
        beam, the final estimate).
    """

    model: Model
    states: list[State] = field(default_factory=list)
    load_factors_list: list[float] = field(default_factory=list)
    iterations: list[int] = field(default_factory=list)
    reactions_list: list[np.ndarray] = field(default_factory=list)
    converged: bool = False
    message: str = ""
    residual_history: list[list[float]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    force_corrections: list[np.ndarray | None] = field(default_factory=list)
    limit_points: list[int] = field(default_factory=list)
    progress: Any = field(default=None, repr=False)
    interface_data: list[list[dict[str, np.ndarray]]] = field(default_factory=list)
    stopped: bool = False
    observer: Any = field(default=None, repr=False)
    refinement: Any = None

    _RECORD = ("states", "load_factors_list", "iterations", "reactions_list",
               "residual_history", "force_corrections", "interface_data")

    def step_record(self, step: int) -> dict[str, Any]:
        """Everything stored for one step, as a picklable dict (for checkpoints).

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
        >>> model = sr.Model([beam]); model.clamp(beam, "start")
        >>> model.force(beam, "end", [0, 0.1, 0])
        >>> result = sr.solve(model)
        >>> other = sr.Result(model)
        >>> for step in range(len(result.states)):
        ...     other.append_record(result.step_record(step))
        >>> bool((other.positions(beam) == result.positions(beam)).all())
        True
        """
        return {name: getattr(self, name)[step] for name in self._RECORD}

    def append_record(self, record: dict[str, Any]) -> None:
        """Append a step given by :meth:`step_record`."""
        for name in self._RECORD:
            getattr(self, name).append(record[name])

    def __getstate__(self) -> dict:
        # callbacks and the compiled system stay behind (they are rebuilt or
        # belong to the run); the model travels with its beams
        state = self.__dict__.copy()
        state.pop("_compiled", None)
        state.pop("_error_estimate", None)
        state["progress"] = None
        state["observer"] = None
        return state

    _STATE_FIELDS = ("positions", "quaternions", "strains", "curvatures", "forces", "moments")

    def save(self, path: str | Path) -> Path:
        """Write the result to an ``.npz`` file (:func:`load_result` reads it).

        The steps are arrays (``positions`` (nsteps, 3, nnodes), ...,
        ``load_factors``, ``iterations``, ``reactions``, the interface data as
        ``interface<i>_<key>``); the model and the rest (messages, located
        points) are stored pickled inside the file, so load only files you
        trust.

        Examples
        --------
        >>> import tempfile, pathlib, skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
        >>> model = sr.Model([beam]); model.clamp(beam, "start")
        >>> model.force(beam, "end", [0, 0.1, 0])
        >>> result = sr.solve(model)
        >>> with tempfile.TemporaryDirectory() as tmp:
        ...     path = result.save(pathlib.Path(tmp) / "result.npz")
        ...     again = sr.load_result(path)
        >>> bool((again.positions(again.model.beams[0]) == result.positions(beam)).all())
        True
        """
        import pickle

        path = Path(path)
        arrays: dict[str, np.ndarray] = {}
        n = len(self.states)
        for name in self._STATE_FIELDS:
            arrays[name] = np.array([getattr(st, name) for st in self.states])
        arrays["load_factors"] = np.asarray(self.load_factors_list, dtype=float)
        arrays["iterations"] = np.asarray(self.iterations, dtype=np.int64)
        arrays["reactions"] = np.array(self.reactions_list)
        nitf = len(self.interface_data[0]) if n else 0
        for i in range(nitf):
            for key in self.interface_data[0][i]:
                arrays[f"interface{i}_{key}"] = np.array([d[i][key] for d in self.interface_data])
        rest = {k: v for k, v in self.__getstate__().items()
                if k not in ("states", "load_factors_list", "iterations", "reactions_list",
                             "interface_data")}
        rest["_interface_keys"] = [list(self.interface_data[0][i]) for i in range(nitf)]
        arrays["_rest"] = np.frombuffer(pickle.dumps(rest, protocol=pickle.HIGHEST_PROTOCOL),
                                        dtype=np.uint8)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path


    @property
    def error_estimate(self):
        """Estimated discretisation error of the last step (computed when first asked).

        An :class:`~skfem_reissner.estimates.ErrorEstimate`: ``float()`` of it
        is the largest estimated position error over the nodes (a length);
        it also gives the error per node, per beam, per element
        (:meth:`element_errors`), of the reactions and of the interface gaps
        and tractions. The model is solved once more on meshes with pairs of
        elements merged, starting from this solution
        (:func:`~skfem_reissner.estimates.estimate_error`); a solve that
        never asks does not pay for it, and the estimate is kept once
        formed.

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8),
        ...                sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
        >>> model = sr.Model([beam]); model.clamp(beam, "start")
        >>> model.force(beam, "end", [0, 1, 0])
        >>> result = sr.solve(model)
        >>> 1e-4 < float(result.error_estimate) < 1e-2
        True
        """
        est = self.__dict__.get("_error_estimate")
        if est is None or est.step != len(self.states) - 1:
            from .estimates import estimate_error

            est = estimate_error(self)
            self._error_estimate = est
        return est

    def element_errors(self, beam: Beam) -> np.ndarray:
        """Local error indicator of every element of a beam (a length), (nelems,).

        See :attr:`error_estimate`; raises
        :class:`~skfem_reissner.estimates.EstimateNotAvailable` when the
        estimate is not available.
        """
        return self.error_estimate.elements(beam)

    def strain_energy(self, step: int = -1) -> float:
        """Stored energy of the beams and of the interfaces with a potential.

        ``sum L/2 (Gamma . C_N Gamma + kappa . C_M kappa)`` over the
        elements plus ``sum w E(Delta)`` over the interface points whose law
        has an ``energy`` method (for the others the interface energy is not
        defined and a ValueError is raised).
        """
        s = self.states[step]
        comp = self._compiled
        L = comp.geometry.length
        e = 0.5 * L * (np.einsum("in,nij,jn->n", s.strains, comp.C_N, s.strains)
                       + np.einsum("in,nij,jn->n", s.curvatures, comp.C_M, s.curvatures))
        total = float(e.sum())
        for i, itf in enumerate(comp.interfaces):
            energy = getattr(itf.law, "energy", None)
            if energy is None:
                raise ValueError(f"the law of interface {i} has no energy")
            data = self.interface_data[step][i]
            total += float(np.sum(itf.weight * energy(data["gap"].T, data.get("history"))))
        return total

    def interface(self, index: int = 0, step: int = -1) -> dict[str, np.ndarray]:
        """Points, gaps and tractions of an interface at a step.

        Returns
        -------
        dict
            ``points_a`` / ``points_b`` (3, npoints) current point positions
            (global), ``gap`` (3, npoints) and ``traction`` (3, npoints) in the
            interface's basis (global or interface frame of layer A; traction
            per unit length acting on layer A), ``arclength`` (npoints,) of
            the points along layer A, and ``history`` for laws with memory.
        """
        return self.interface_data[step][index]

    @property
    def load_factors(self) -> np.ndarray:
        """Load factor of every stored step, (nsteps,)."""
        return np.asarray(self.load_factors_list)

    def _state(self, step: int) -> State:
        return self.states[step]

    def positions(self, beam: Beam, step: int = -1) -> np.ndarray:
        """Node positions of a beam, (3, nnodes)."""
        return self._state(step).positions[:, self.model.node_slice(beam)]

    def displacements(self, beam: Beam, step: int = -1) -> np.ndarray:
        """Node displacements from the initial state, (3, nnodes)."""
        return self.positions(beam, step) - self.positions(beam, 0)

    def quaternions(self, beam: Beam, step: int = -1) -> np.ndarray:
        """Node quaternions of a beam, (4, nnodes)."""
        return self._state(step).quaternions[:, self.model.node_slice(beam)]

    def dofs(self, beam: Beam, step: int = -1) -> np.ndarray:
        """The solution of a beam as a vector in the numbering of its scikit-fem basis.

        Entry ``6 * i + k`` is dof ``k`` of node ``i`` of
        :func:`skfem_reissner.beam_basis` ``(beam.mesh)``: the position
        ``r^1 r^2 r^3`` (global basis) and the rotation vector ``theta^1
        theta^2 theta^3`` (global basis) of the node's rotation from its
        initial frame, ``q = exp(theta / 2) o q0``. The rotation vector is
        continued along the stored steps (the equivalent vector closest to
        the previous step's), so it grows past pi for a beam that turns
        further. ``result.dofs(beam) - result.dofs(beam, 0)`` holds the
        displacements and the rotation vectors; ``basis.interpolate`` of
        either interpolates them along the elements.

        Parameters
        ----------
        beam : Beam
        step : int
            Stored step (default the last).

        Returns
        -------
        ndarray, shape (6 * nnodes,)

        Examples
        --------
        >>> import numpy as np, skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
        >>> model = sr.Model([beam]); model.clamp(beam, "start")
        >>> model.moment(beam, "end", [0, 0, 1.5 * np.pi])
        >>> result = sr.solve(model, 4)
        >>> x = result.dofs(beam)
        >>> round(float(x[-1] / np.pi), 9)  # theta^3 of the end node: three quarters of a turn
        1.5
        >>> field = sr.beam_basis(beam.mesh).interpolate(x - result.dofs(beam, 0))
        >>> field.shape  # 6 components at the quadrature points
        (6, 2, 2)
        """
        nsteps = len(self.states)
        step = _checks.index("Result.dofs: step", step, nsteps, "step")
        ns = self.model.node_slice(beam)
        q0 = self.states[0].quaternions[:, ns]
        theta = np.zeros((3, beam.nnodes))
        for s in range(1, step + 1):
            rel = rot.multiply(self.states[s].quaternions[:, ns], rot.conjugate(q0))
            theta = _continued_rotation_vector(rel, theta)
        out = np.empty((beam.nnodes, 6))
        out[:, :3] = self.states[step].positions[:, ns].T
        out[:, 3:] = theta.T
        return out.reshape(-1)

    def reaction(self, beam: Beam, where: Where, step: int = -1) -> np.ndarray:
        """Support reaction (force, moment; global basis) at a node, (6,).

        The reaction is what the support exerts on the beam; components of
        dofs that are not supported are zero to the solver tolerance.
        """
        node = self.model.global_node(beam, where)
        return self.reactions_list[step][6 * node : 6 * node + 6].copy()

    def element_results(self, beam: Beam, step: int = -1) -> dict[str, np.ndarray]:
        """Strains and stress resultants of a beam's elements.

        Returns
        -------
        dict of ndarray, each (3, nelems)
            ``strain_material`` (Gamma), ``curvature_material`` (kappa),
            ``force_b_global`` / ``moment_b_global`` (at end b),
            ``force_a_global`` / ``moment_a_global`` (at end a, acting on the
            element's end-a section as the b-end resultants do), the
            mid-element resultants ``force_mid_material``,
            ``moment_mid_material`` in the material basis, and the strains
            at mid-element in the global basis ``strain_mid_global``,
            ``curvature_mid_global`` (the material strains rotated by the
            mid-element rotation).
        """
        s = self._state(step)
        es = self.model.element_slice(beam)
        ns = self.model.node_slice(beam)
        t = beam.mesh.t
        r = s.positions[:, ns]
        q = s.quaternions[:, ns]
        N = s.forces[:, es]
        M = s.moments[:, es]
        corr = self.force_corrections[step] if self.force_corrections else None
        if corr is not None:
            # multipliers of elements with interface points: lambda = lambda' + mu
            N = N + corr[es, :3].T
            M = M + corr[es, 3:].T
        geom = beam.geometry
        kappa = s.curvatures[:, es]
        from .interface_kernels import point_kinematics

        c = np.ascontiguousarray  # the compiled pass's array layout
        beam_state = State(c(r), c(q), c(s.strains[:, es]), c(kappa), N, M)
        kin = point_kinematics(geom, t[0], beam_state, np.arange(beam.nelems),
                               np.full(beam.nelems, 0.5), np.zeros((beam.nelems, 3)),
                               jacobian=False)
        Rm = kin["Rx"]
        Mmid = M + np.cross((r[:, t[1]].T - kin["p"]), N.T).T
        Ma = M + np.cross((r[:, t[1]] - r[:, t[0]]).T, N.T).T
        gl = geom.strain_is_global()
        strain = s.strains[:, es]
        strain_material = np.where(gl, np.einsum("nji,jn->in", Rm, strain), strain)
        strain_global = np.where(gl, strain, np.einsum("nij,jn->in", Rm, strain))
        return {
            "strain_material": strain_material,
            "curvature_material": kappa.copy(),
            "force_b_global": N.copy(),
            "moment_b_global": M.copy(),
            "force_a_global": N.copy(),
            "moment_a_global": Ma,
            "strain_mid_global": strain_global,
            "curvature_mid_global": np.einsum("nij,jn->in", Rm, kappa),
            "force_mid_material": np.einsum("nji,jn->in", Rm, N),
            "moment_mid_material": np.einsum("nji,jn->in", Rm, Mmid),
        }



def _continued_rotation_vector(q: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """Rotation vectors of the quaternions ``q`` (4, n): of all the vectors of each
    rotation (``theta + 2 pi k`` about its axis) the one closest to ``previous`` (3, n)."""
    v = rot.to_rotation_vector(q, shortest=True)
    angle = np.linalg.norm(v, axis=0)
    size = np.linalg.norm(previous, axis=0)
    axis = np.where(angle > 1e-12, v / np.where(angle > 1e-12, angle, 1.0),
                    previous / np.where(size > 0.0, size, 1.0))
    k = np.round((np.sum(previous * axis, axis=0) - angle) / (2.0 * np.pi))
    return axis * (angle + 2.0 * np.pi * k)


def load_result(path: str | Path) -> Result:
    """Read a result written by :meth:`Result.save` (a file you trust: the model
    inside it is pickled).

    Examples
    --------
    See :meth:`Result.save`.
    """
    import pickle

    with np.load(Path(path), allow_pickle=False) as data:
        rest = pickle.loads(data["_rest"].tobytes())
        keys = rest.pop("_interface_keys")
        result = Result(rest.pop("model"))
        n = data["load_factors"].size
        fields_ = {name: data[name] for name in Result._STATE_FIELDS}
        result.states = [State(*(fields_[name][i] for name in Result._STATE_FIELDS))
                         for i in range(n)]
        result.load_factors_list = [float(v) for v in data["load_factors"]]
        result.iterations = [int(v) for v in data["iterations"]]
        result.reactions_list = list(data["reactions"])
        itf = [{key: data[f"interface{i}_{key}"] for key in ks} for i, ks in enumerate(keys)]
        result.interface_data = [[{key: a[s] for key, a in d.items()} for d in itf]
                                 for s in range(n)]
    result.__dict__.update(rest)
    return result


class _Compiled:
    """Arrays of a model for the Newton loop."""

    def __init__(self, model: Model) -> None:
        self.model = model
        beams = model.beams
        self.edofs = model.element_dofs()
        nodes = self.edofs[:, ::6] // 6
        self.ea, self.eb = np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1])
        from .beam_kernels import ElementGeometry

        self.geometry = ElementGeometry(
            np.concatenate([b.geometry.length for b in beams]),
            np.concatenate([b.geometry.curvature for b in beams]),
            np.concatenate([b.geometry.chord_offset for b in beams]),
            np.concatenate([b.geometry.strain_is_global() for b in beams]),
        )
        self.C_N = np.concatenate(
            [np.broadcast_to(b.section.C_N, (b.nelems, 3, 3)) for b in beams]
        )
        self.C_M = np.concatenate(
            [np.broadcast_to(b.section.C_M, (b.nelems, 3, 3)) for b in beams]
        )
        Lg = self.geometry.length
        # magnitudes for the residual scales (a bound of |C x|, cheap per iteration)
        self.C_N_norm = float(np.abs(self.C_N).max()) * 3.0
        self.C_M_norm = float(np.abs(self.C_M).max()) * 3.0
        self.compliance = 1e-8 * Lg[:, None] / np.stack(
            [np.linalg.norm(self.C_N, axis=(1, 2)), np.linalg.norm(self.C_M, axis=(1, 2))],
            axis=1,
        )
        p0 = np.concatenate([b.mesh.p for b in beams], axis=1).astype(float)
        q0 = np.concatenate([b.frames for b in beams], axis=1)
        ne = model.nelems
        self.initial = State(p0, q0, *(np.zeros((3, ne)) for _ in range(4)))
        self.size = float(np.max(np.ptp(p0, axis=1))) or float(self.geometry.length.sum())
        nd = model.ndofs
        # supports
        free = np.ones(nd, dtype=bool)
        self.disp_dofs: list[tuple[int, float]] = []  # (dof, value at lambda 1)
        self.rot_nodes: list[tuple[int, np.ndarray]] = []
        for sup in model.supports:
            g = model.global_node(sup.beam, sup.node)
            for c in sup.components:
                free[6 * g + c] = False
            if sup.displacement is not None:
                for i in range(3):
                    if np.isfinite(sup.displacement[i]):
                        self.disp_dofs.append((6 * g + i, sup.displacement[i]))
            if sup.rotation is not None:
                self.rot_nodes.append((g, sup.rotation))
        self.free = free
        # point loads
        self.F_dead = np.zeros(nd)
        fol = []
        for ld in model.point_loads:
            g = model.global_node(ld.beam, ld.node)
            if ld.follower:
                fol.append((g, rot.rotate_inverse(q0[:, g], ld.force)))
            else:
                self.F_dead[6 * g : 6 * g + 3] += ld.force
            self.F_dead[6 * g + 3 : 6 * g + 6] += ld.moment
        self.follower_nodes = np.array([f[0] for f in fol], dtype=np.int64)
        self.follower_material = (
            np.array([f[1] for f in fol]) if fol else np.zeros((0, 3))
        )
        # distributed loads -> quadrature points
        pts_e, pts_xi, pts_w, pts_f, pts_m = [], [], [], [], []
        xg, wg = _GAUSS[3]
        for dl in model.distributed_loads:
            ge = model.element_slice(dl.beam).start + dl.elements
            Le = self.geometry.length[ge]
            for x, w in zip(xg, wg):
                pts_e.append(ge)
                pts_xi.append(np.full(ge.size, 0.5 * (x + 1.0)))
                pts_w.append(0.5 * w * Le)
                pts_f.append(np.broadcast_to(dl.force, (ge.size, 3)))
                pts_m.append(np.broadcast_to(dl.moment, (ge.size, 3)))
        if pts_e:
            # the points sorted by element (stable): those of element e are
            # dl_ptr[e]:dl_ptr[e + 1], as the compiled kernel reads them
            order = np.argsort(np.concatenate(pts_e), kind="stable")
            self.dl_elem = np.concatenate(pts_e)[order]
            self.dl_xi = np.concatenate(pts_xi)[order]
            w = np.concatenate(pts_w)[order, None]
            self.dl_force = np.concatenate(pts_f)[order] * w
            self.dl_moment = np.concatenate(pts_m)[order] * w
        else:
            self.dl_elem = np.zeros(0, dtype=np.int64)
            self.dl_xi = np.zeros(0)
            self.dl_force = np.zeros((0, 3))
            self.dl_moment = np.zeros((0, 3))
        self.dl_ptr = np.searchsorted(self.dl_elem, np.arange(ne + 1)).astype(np.int64)
        self.dl_force_scale = (
            float(np.abs(self.dl_force).max()) if self.dl_elem.size else 0.0
        )
        self.dl_moment_scale = (
            float(np.abs(self.dl_moment).max()) if self.dl_elem.size else 0.0
        )
        groups = [self.edofs]
        self.follower_dofs = 6 * self.follower_nodes[:, None] + np.arange(6)
        if self.follower_nodes.size:
            groups.append(self.follower_dofs)
        from .interfaces import CompiledInterface

        self.interfaces = [CompiledInterface(spec, self) for spec in model.interfaces]
        groups += [itf.pair_dofs for itf in self.interfaces]
        # scikit-fem forms as loads (Model.load): dead ones join F_dead, the
        # configuration-dependent ones are assembled per iteration, their
        # element matrices a group of their own after the interfaces
        from .form_loads import CompiledFormLoad

        self.form_loads = []
        for ld in getattr(model, "form_loads", []):
            fl = CompiledFormLoad(ld, model._label(ld.beam), model.node_slice(ld.beam).start,
                                  self.initial)
            if fl.follows:
                self.form_loads.append(fl)
                groups.append(fl.dofs)
            else:
                self.F_dead[fl.rows] += fl.vector()
        self.assembler = Assembler(groups, nd, free)

    def interface_terms(self, state: State, X: np.ndarray, J: np.ndarray, K: np.ndarray,
                        R: np.ndarray):
        """Add the interfaces to a Newton step, in place on ``K`` and ``R``.

        Returns the list of (dofs, matrices) groups for the assembler (the
        element group first), the right-hand-side constants (ndofs,) and the
        end-force corrections ``mu`` (nelems, 6) of the interface elements.
        """
        nd = self.model.ndofs
        groups = [(self.edofs, K)]
        const = np.zeros(nd)
        mu = np.zeros((self.model.nelems, 6)) if self.interfaces else None
        for itf in self.interfaces:
            out = itf.contribute(self, state, X, J, K)
            fast_kernels.add_at_two(R, const, itf.pair_dofs, out["res"], out["pair_const"])
            for el, kg in out["geo"]:
                K[el] += kg  # unique elements
            for _, c in out["const_elem"]:  # on the interface's own elements
                fast_kernels.add_at(const, itf.unique_dofs, c, check=False)
            for el, m in out["mu"]:  # rows el of mu, as one compiled pass
                fast_kernels.add_at(mu.reshape(-1), el[:, None] * 6 + np.arange(6), m,
                                    check=False)
            groups.append((itf.pair_dofs, out["pair"]))
        return groups, const, mu

    def load_vector(self, lam: float, state: State, rate: bool = False) -> np.ndarray:
        """Nodal loads at a state; with ``rate`` their derivative by the load factor
        (at ``lam = 1``: the loads that do not scale with it left out)."""
        F = lam * self.F_dead
        if self.follower_nodes.size:
            Fg = rot.rotate(state.quaternions[:, self.follower_nodes], self.follower_material.T)
            for i, g in enumerate(self.follower_nodes):
                F[6 * g : 6 * g + 3] += lam * Fg[:, i]
        for fl in self.form_loads:
            if fl.load.scaled:
                F[fl.rows] += lam * fl.vector(state)
            elif not rate:
                F[fl.rows] += fl.vector(state)
        return F

    def form_load_groups(self, state: State, lam: float) -> list:
        """(dofs, matrices) of the configuration-dependent form loads: the tangent
        of minus the load, (nelems, 12, 12) per load."""
        return [(fl.dofs, -(lam if fl.load.scaled else 1.0) * fl.matrices(state))
                for fl in self.form_loads]

    def targets(self, lam: float, state: State, lam_state: float | None = None) -> np.ndarray:
        """Prescribed increments that bring supported dofs to their targets.

        A prescribed rotation vector ``theta`` is a path: at load factor
        ``lam`` the node's rotation is ``exp(lam theta)`` applied to its
        initial frame, continued through pi, 2 pi, ... With ``lam_state``,
        the load factor at which ``state`` is on that path, the increment is
        ``(lam - lam_state) theta`` (whatever its size) plus the shortest
        correction to the target; without it, the shortest rotation to the
        target (the corrector iterations, where the node is already there).
        """
        d = np.zeros(self.model.ndofs)
        p0 = self.initial.positions
        for dof, val in self.disp_dofs:
            node, c = divmod(dof, 6)
            d[dof] = p0[c, node] + lam * val - state.positions[c, node]
        for node, rv in self.rot_nodes:
            qt = rot.multiply(rot.from_rotation_vector(lam * rv), self.initial.quaternions[:, node])
            q = state.quaternions[:, node]
            step = np.zeros(3)
            if lam_state is not None and lam != lam_state:
                step = (lam - lam_state) * rv
                q = rot.multiply(rot.from_rotation_vector(step), q)
            dq = rot.multiply(qt, rot.conjugate(q))
            d[6 * node + 3 : 6 * node + 6] = step + rot.to_rotation_vector(dq, shortest=True)
        return d

    @cached_property
    def beams_only(self) -> bool:
        """No interfaces, follower loads or configuration-dependent form loads: the
        tangent is the element group alone and the loads are ``lam * F_dead``."""
        return not (self.interfaces or self.follower_nodes.size or self.form_loads)

    @cached_property
    def shortest_element(self) -> float:
        """Length of the shortest element."""
        return float(self.geometry.length.min())

    @cached_property
    def coordinate_scale(self) -> float:
        """Largest absolute coordinate of the initial nodes (sets the round-off of positions)."""
        return max(float(np.abs(self.initial.positions).max(initial=0.0)), self.size)

    def describe_residual(self, kind: str, index: int, ratio: float) -> str:
        """Words for the largest residual: where it is and how far off.

        ``kind`` is ``"force"`` / ``"moment"`` (nodal rows, ``index`` into the
        (nnodes, 3) components) or an element row kind (``index`` into the
        (nelems, 3) components).
        """
        if index < 0:
            return ""
        item, c = divmod(index, 3)
        model = self.model
        for beam in model.beams:
            sl = model.node_slice(beam) if kind in ("force", "moment") else \
                model.element_slice(beam)
            if sl.start <= item < sl.stop:
                break
        else:  # pragma: no cover - index always inside the model
            return ""
        if kind in ("force", "moment"):
            name = DOF_NAMES[c + (3 if kind == "moment" else 0)]
            where = f"{beam.label()} node {item - sl.start} ({name})"
        else:
            where = f"{beam.label()} element {item - sl.start} (component {c + 1})"
        return f"{kind} residual at {where}, {ratio:.3g} times its tolerance"

    def conditioning_hint(self) -> str:
        """A hint when the section stiffnesses span more than double precision resolves.

        The element matrix holds ``EA/L, GA/L`` next to ``EI/L^3, GJ/L^3``
        (``L`` the element length): their ratio over all components and
        beams bounds what a solve can resolve (about 1e12 in double
        precision for a result good to 1e-4).
        """
        worst = (1.0, None, "")
        for beam in self.model.beams:
            L = float(beam.geometry.length.min())
            ev_n = np.linalg.eigvalsh(beam.section.C_N) * L * L
            ev_m = np.linalg.eigvalsh(beam.section.C_M)
            ev = np.concatenate([ev_n, ev_m])
            if ev.min() <= 0:
                continue
            ratio = float(ev.max() / ev.min())
            big_n, small_n = ev_n.max() >= ev_m.max(), ev_n.min() <= ev_m.min()
            if big_n and not small_n:
                advice = ("refine the mesh (EA L^2 / EI falls with the square of the element "
                          "length L) or check the units of the section")
            elif small_n and not big_n:
                advice = ("use longer elements (EA L^2 / EI grows with the square of the "
                          "element length L) or check the units of the section")
            else:
                advice = "check the section: its own stiffnesses span this range"
            if ratio > worst[0]:
                worst = (ratio, beam, advice)
        ratio, beam, advice = worst
        if beam is None or ratio < 1e10:
            return ""
        return (f"; the section stiffnesses of {beam.label()} span {ratio:.1e} in units of the "
                f"element length (EA L^2, GA L^2, EI, GJ), near what double precision "
                f"resolves: {advice}")

    def target_rates(self) -> np.ndarray:
        """Derivative of the prescribed increments with respect to the load factor."""
        d = np.zeros(self.model.ndofs)
        for dof, val in self.disp_dofs:
            d[dof] = val
        for node, rv in self.rot_nodes:
            d[6 * node + 3 : 6 * node + 6] = rv
        return d

    def load_rate(self, state: State) -> np.ndarray:
        """Derivative of the nodal loads with respect to the load factor."""
        return self.load_vector(1.0, state, rate=True)

    # --- compiled element kernel (fast_kernels) -----------------------------
    @cached_property
    def _kernel_arrays(self) -> dict:
        """What the element kernel and the compiled glue of the Newton iteration take
        that does not change between iterations (checked and laid out once), and
        the buffers they write into."""
        n = self.model.nelems
        geom = self.geometry
        v3 = (n, 3)
        from .beam_kernels import LOCK_BAND

        def c(a, shape=None, dtype=float):
            # writable C-ordered copies: one compiled version of each kernel (numba
            # types read-only arrays, such as broadcast views, apart)
            a = np.asarray(a, dtype=dtype)
            return np.array(a if shape is None else np.broadcast_to(a, shape), order="C")

        return {
            "static": (c(geom.length), c(geom.curvature, v3), c(geom.chord_offset, v3),
                       c(self.C_N), c(self.C_M)),
            "compliance": c(self.compliance, (n, 2)),
            "tables": (fast_kernels._COEF, fast_kernels._XS, fast_kernels._band()),
            "global": c(geom.strain_is_global(), dtype=np.bool_),
            "loads": (c(self.dl_ptr, dtype=np.int64), c(self.dl_xi), c(self.dl_force),
                      c(self.dl_moment)),
            "lock_band": float(LOCK_BAND),
            # element-first inputs of the kernel: ends (r_a, q_a, r_b, q_b), the
            # element unknowns (Gamma, kappa, N, M) and the locked elements
            "ends": (np.empty(v3), np.empty((n, 4)), np.empty(v3), np.empty((n, 4)),
                     np.empty(v3), np.empty(v3), np.empty(v3), np.empty(v3),
                     np.empty(n, dtype=np.bool_)),
            "out": {},  # (g, K, f, X[, f_rate, Z]) by ``rate``
            "no_rate": np.empty((1, 12)),
            "no_rates": np.zeros((0, 12)),  # of the update, without a load-factor step
            "norms": (np.empty(14), np.empty(6, dtype=np.int64)),
            "dofs": c(self.edofs, dtype=np.int64),
            "free": c(self.free, dtype=np.bool_),
        }

    def _kernel_outputs(self, rate: bool) -> tuple:
        """The element kernel's output arrays ``(g, K, f, X[, f_rate, Z])``, made once."""
        out = self._kernel_arrays["out"]
        bufs = out.get(rate)
        if bufs is None:
            n = self.model.nelems
            bufs = (np.empty((n, 24)), np.empty((n, 12, 12)), np.empty((n, 12)),
                    np.empty((n, 12, 13)))
            if rate:
                bufs += (np.empty((n, 12)), np.empty((n, 12)))
            out[rate] = bufs
        return bufs

    @cached_property
    def _fused(self) -> _FusedIteration | None:
        """The Newton iteration's compiled passes back to back (:class:`_FusedIteration`) when
        the model allows it: beams alone (dead loads, distributed ones included),
        no prescribed displacements or rotations, fewer than 256 elements (the
        serial element loop) and a planned band sweep; else None."""
        if not (self.beams_only and not self.disp_dofs and not self.rot_nodes
                and 0 < self.model.nelems < 256 and self.assembler.banded):
            return None
        fused = _FusedIteration(self)
        return fused if fused.plan is not None else None

    def element_system(self, state: State, lam: float, rate: bool = False):
        """Residual and condensed element system ``(g, K, f, X)`` at a state.

        One fused compiled pass (the loop of :func:`fast_kernels.element_system`),
        the distributed loads included, on arrays laid out once per model
        (:attr:`_kernel_arrays`); the state's end values and the locked
        elements (:func:`~skfem_reissner.beam_kernels.closure_rank_loss`) are
        gathered by one compiled pass. With ``rate`` also the condensed
        load-factor derivatives ``(f_rate, Z)``: the nodal rows ``dg_x/dlam -
        J_xy J_yy^-1 dg_y/dlam`` and ``J_yy^-1 dg_y/dlam``.

        The arrays returned are the same on every call with the same
        ``rate``: callers use a linearisation before they ask for the next one.
        """
        ka = self._kernel_arrays
        n = self.model.nelems
        ends = ka["ends"]
        L, K0 = ka["static"][0], ka["static"][1]
        fast_kernels._gather_ends(*_state_arrays(state), self.ea, self.eb, L, K0,
                                  ka["lock_band"], *ends)
        rate = bool(rate)
        bufs = self._kernel_outputs(rate)
        fr, Z = bufs[4:] if rate else (ka["no_rate"], ka["no_rate"])
        head = (*ka["static"], *ends[:8], ends[8], ka["compliance"])
        tail = (*bufs[:4], *ka["tables"], ka["global"], *ka["loads"], float(lam), rate, fr, Z)
        nthreads = fast_kernels.numba.get_num_threads() if n >= 256 else 1
        try:
            if nthreads > 1:  # chunks on the package's threads, as fast_kernels.element_system
                fast_kernels.run_chunks(fast_kernels._element_loop, n, nthreads, *head, *tail)
            else:
                fast_kernels._element_loop(*head, *tail, 0, n)
        except ZeroDivisionError as err:
            # a zero pivot (the dense solve of a locked element) or a half-turn
            # closure mismatch: reported like numpy.linalg.solve of the reference
            raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
        return bufs
    # --- end compiled element kernel ----------------------------------------

    def nodal_residual(self, g: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Nodal residual: the element rows summed at their dofs minus the loads, (ndofs,)."""
        R = np.negative(F)
        fast_kernels._scatter_rows(R, self._kernel_arrays["dofs"], g, g, False)
        return R

    def follower_tangent(self, state: State, lam: float) -> np.ndarray:
        """Tangent of minus the follower forces, (nfollower, 6, 6)."""
        from .beam_kernels import skew_b

        Fg = rot.rotate(state.quaternions[:, self.follower_nodes], self.follower_material.T).T
        K = np.zeros((self.follower_nodes.size, 6, 6))
        K[:, 0:3, 3:6] = lam * skew_b(Fg)
        return K


class _FusedIteration:
    """The Newton iteration of a small model of beams alone, its compiled passes
    called back to back.

    :meth:`linearize` is :func:`_linearize` with the norms of
    :func:`_residual_check`, :meth:`step` is :func:`_increment` followed by
    :func:`_recover`: the same compiled passes in the same order on the same
    arrays (``fast_kernels._gather_ends``, the element loop,
    ``_beam_residual``; ``_beam_rhs``, the planned band sweep,
    ``_beam_update``), so the iterates are those of the general path to the
    bit, without the Python work between the passes (most of the iteration of
    a model of a few elements). See :attr:`_Compiled._fused` for the models it
    takes.
    """

    def __init__(self, comp: _Compiled) -> None:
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
        self.update = (ka["dofs"], ka["no_rates"], fast_kernels._COEF, fast_kernels._XS)

    def linearize(self, state: State, lam: float) -> _Linearization:
        """:func:`_linearize` at ``state`` and the norms of :func:`_residual_check`."""
        comp = self.comp
        nd = comp.model.ndofs
        arrays = _state_arrays(state)
        lam = float(lam)
        fast_kernels._gather_ends(*arrays, *self.gather)
        try:
            fast_kernels._element_loop(*self.loop, lam, *self.loop_tail)
        except ZeroDivisionError as err:  # as in _Compiled.element_system
            raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
        F, R = np.empty(nd), np.empty(nd)
        fast_kernels._beam_residual(lam, *self.residual, arrays[4], arrays[5],
                                    self.loop[0], self.zero_targets, F, R, *self.norms)
        g, K, f, X = self.outputs
        return _Linearization(g, K, f, X, F, R, [(comp.edofs, K)], np.zeros(nd), None,
                              comp=comp, norms_ready=True)

    def step(self, state: State, lin: _Linearization):
        """:func:`_increment` (no prescribed increments) and :func:`_recover`."""
        arrays = _state_arrays(state)
        new = tuple(np.empty(a.shape) for a in arrays)
        xt = self.xt
        fast_kernels._beam_rhs(lin.R, lin.g, lin.f, self.update[0], self.fd, self.rhs, xt)
        head, tail = self.sweep
        info = fast_kernels._sweep_factor(*head, xt, *tail)
        if info > 0:  # the messages of Assembler.solve
            raise SingularMatrixError(f"zero pivot at free dof {info - 1}")
        if info < 0:  # pragma: no cover - argument error
            raise ValueError(f"band sweep argument {-info} invalid")
        sizes, ring = self.back
        fast_kernels._sweep_back(*sizes, xt, *ring)
        finite, dr, dt = fast_kernels._beam_update(xt, self.fd, self.dx, *arrays, lin.X,
                                                   *self.update, *new)
        if not finite:
            raise SingularMatrixError("non-finite solution")
        return State(*new), (dr, dt)


def _rigid_modes(model: Model, comp: _Compiled):
    """Rigid-body modes of the beams and what holds them, for the mechanism check.

    The unknowns are a translation ``t`` and a rotation ``w`` (scaled by the
    model size, about the centre of the nodes) of every beam, ``6 nbeams``
    values. Returns ``(C, Q, centre, size)``: ``C`` the rows of the
    supported dofs (hard constraints, one row per held dof) and ``Q`` the
    stiffness of the interfaces and foundations against these motions at the
    initial state (``sum w_p A_p^T K_p A_p`` over the interface points with
    ``A_p`` the motion of the paired points and ``K_p`` the law's tangent).
    Points on one straight line (a foundation at the centroid line, or at a
    constant offset, of a straight beam) do not resist the rotation about
    that line; points off it do (e.g. a foundation on a curved beam, or two
    foundations at different offsets). Bonded beams move together only as
    far as their interfaces hold them.
    """
    nb = len(model.beams)
    p = comp.initial.positions
    centre = p.mean(axis=1)
    size = comp.size
    node_beam = np.repeat(np.arange(nb), [b.nnodes for b in model.beams])
    fixed = np.flatnonzero(~comp.free)
    nodes, comps = fixed // 6, fixed % 6
    C = np.zeros((fixed.size, 6 * nb))
    rows = np.arange(fixed.size)
    cols = 6 * node_beam[nodes]
    tr = comps < 3
    C[rows[tr], cols[tr] + comps[tr]] = 1.0
    # translation of a node under the scaled rotation w: w x r, r = (x - centre) / size
    r = (p[:, nodes[tr]].T - centre) / size
    minus_skew = np.zeros((r.shape[0], 3, 3))
    minus_skew[:, 0, 1], minus_skew[:, 0, 2] = r[:, 2], -r[:, 1]
    minus_skew[:, 1, 0], minus_skew[:, 1, 2] = -r[:, 2], r[:, 0]
    minus_skew[:, 2, 0], minus_skew[:, 2, 1] = r[:, 1], -r[:, 0]
    ct = comps[tr]
    for k in range(3):
        C[rows[tr], cols[tr] + 3 + k] = minus_skew[np.arange(ct.size), ct, k]
    ro = ~tr
    C[rows[ro], cols[ro] + comps[ro]] = 1.0 / size
    Q = np.zeros((6 * nb, 6 * nb))
    index = {id(b): i for i, b in enumerate(model.beams)}

    def motion(points):
        """(m, 3, 6): displacement of the points per unit (t, scaled w)."""
        rp = (points - centre) / size
        A = np.zeros((points.shape[0], 3, 6))
        A[:, :, :3] = np.eye(3)
        A[:, 0, 4], A[:, 0, 5] = rp[:, 2], -rp[:, 1]
        A[:, 1, 3], A[:, 1, 5] = -rp[:, 2], rp[:, 0]
        A[:, 2, 3], A[:, 2, 4] = rp[:, 1], -rp[:, 0]
        return A

    for itf in comp.interfaces:
        m = itf.npoints
        try:
            _, K = itf.law.traction(np.zeros((m, 3)), itf.history)
            K = np.asarray(K, dtype=float).reshape(m, 3, 3)
            if not np.all(np.isfinite(K)):
                raise ValueError
        except Exception:  # noqa: BLE001 - a law that cannot say counts as holding everything
            K = np.broadcast_to(np.eye(3), (m, 3, 3))
        if itf.local:
            R0 = itf.R0_a
            K = R0 @ K @ np.swapaxes(R0, 1, 2)
        K = 0.5 * (K + np.swapaxes(K, 1, 2)) * itf.weight[:, None, None]
        a = index[id(itf.spec.beam_a)]
        A = -motion(itf.p0_a)
        sl = [slice(6 * a, 6 * a + 6)]
        if not itf.foundation:
            b = index[id(itf.spec.beam_b)]
            A = np.concatenate([A, motion(itf.p0_b)], axis=2)
            sl.append(slice(6 * b, 6 * b + 6))
        Qi = np.einsum("nia,nij,njb->ab", A, K, A)
        cols_i = np.concatenate([np.arange(s.start, s.stop) for s in sl])
        Q[np.ix_(cols_i, cols_i)] += Qi
    # form loads that act in full at every load factor (a user's foundation): the
    # symmetric part of minus their derivative at the initial state, on the beam's
    # rigid motions (positions t + w x r, rotations w / size)
    for fl in comp.form_loads:
        if fl.load.scaled:
            continue
        K = -fl.matrices(comp.initial)
        K = 0.5 * (K + np.swapaxes(K, 1, 2))
        nodes = fl.dofs[:, ::6] // 6  # (nelems, 2) global nodes
        G = np.zeros(nodes.shape + (6, 6))
        G[:, :, :3, :] = motion(p[:, nodes.ravel()].T).reshape(nodes.shape + (3, 6))
        G[:, :, 3:, 3:] = np.eye(3) / size
        G = G.reshape(nodes.shape[0], 12, 6)
        b = index[id(fl.load.beam)]
        Q[6 * b:6 * b + 6, 6 * b:6 * b + 6] += np.einsum("nia,nij,njb->ab", G, K, G)
    return C, Q, centre, size


def _describe_mode(t: np.ndarray, w: np.ndarray) -> str:
    """A rigid mode ``u(x) = t + w x x`` in words."""
    def show(v):
        return (np.round(v, 6) + 0.0).tolist()  # + 0.0: no -0.0

    if np.linalg.norm(w) > 1e-9 * max(1.0, np.linalg.norm(t)):
        axis = w / np.linalg.norm(w)
        point = np.cross(w, t) / np.dot(w, w)
        return f"rotation about axis {show(axis)} through {show(point)}"
    return f"translation along {show(t / np.linalg.norm(t))}"


def _mechanism_message(model: Model, comp: _Compiled) -> str:
    """Name the rigid-body modes that the supports and interfaces leave free.

    A mode is free if no support holds it and the interfaces and foundations
    put no stiffness against it at the initial state (relative to their
    largest stiffness, ``1e-12``). Cheap: the system has six unknowns per
    beam.
    """
    import scipy.linalg as sla

    C, Q, centre, size = _rigid_modes(model, comp)
    n = Q.shape[0]
    N = sla.null_space(C) if C.size else np.eye(n)
    if N.shape[1] == 0:
        return ""
    q_ref = float(np.linalg.eigvalsh(Q).max()) if np.any(Q) else 0.0
    lam, U = np.linalg.eigh(N.T @ Q @ N)
    M = N @ U[:, lam <= 1e-12 * q_ref] if q_ref > 0.0 else N
    f = M.shape[1]
    if f == 0:
        return ""
    # align the basis with the coordinate axes where possible
    _, _, piv = sla.qr(M.T, pivoting=True)
    M = M @ np.linalg.inv(M[piv[:f]])
    def label(i: int) -> str:
        return model.beams[i].name or f"beam {i}"

    names = []
    for k in range(f):
        v = M[:, k].reshape(-1, 6)
        scale = np.abs(v).max()
        moving = [i for i in range(v.shape[0]) if np.abs(v[i]).max() > 1e-9 * scale]
        parts = []
        for i in moving:
            t, w = v[i, :3], v[i, 3:] / size
            parts.append((t - np.cross(w, centre), w))
        if all(np.allclose(np.r_[t, w * size], np.r_[parts[0][0], parts[0][1] * size],
                           atol=1e-9 * scale) for t, w in parts):
            names.append(" + ".join(label(i) for i in moving) + ": "
                         + _describe_mode(*parts[0]))
        else:
            names.append(", ".join(f"{label(i)}: {_describe_mode(t, w)}"
                                   for i, (t, w) in zip(moving, parts)))
    held = "the supports" + (" and interfaces" if model.interfaces else "")
    return f"{held} leave free rigid-body modes: " + "; ".join(names)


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
    #: :meth:`_Compiled.describe_residual`, put into words when asked (:attr:`worst`)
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


def _linearize(comp: _Compiled, state: State, lam: float,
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


#: Round-off allowance: a residual counts as at the floor of double precision
#: below this many machine epsilons times the magnitudes that enter it.
_ROUNDOFF = 1e3 * np.finfo(float).eps


def _max_abs(a: np.ndarray) -> tuple[float, int]:
    """Largest absolute entry of a flat array and its index (``(0, -1)`` if empty)."""
    if a.size == 0:
        return 0.0, -1
    i = int(np.argmax(np.abs(a)))
    return float(abs(a[i])), i


def _residual_check(comp: _Compiled, state: State, lam: float, lin: _Linearization,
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
    terms it sums (``_ROUNDOFF`` times the magnitudes: the scales, the
    penalty forces ``k |x|`` of stiff interfaces, the coordinates), which
    only matters for tolerances near machine precision or for very stiff
    interfaces. The worst residual is described in ``lin.worst``.

    Parameters
    ----------
    lam_state : float, optional
        Load factor at which ``state`` converged: the prescribed rotations'
        increments are then continued along their path (see
        :meth:`_Compiled.targets`).

    Returns (scaled, at_floor, targets, tgt_ok).
    """
    g, F, R, groups = lin.g, lin.F, lin.R, lin.groups
    targets = comp.targets(lam, state, lam_state)
    ka = comp._kernel_arrays
    v, at = ka["norms"]
    if not lin.norms_ready:
        # one compiled pass for every largest entry (fast_kernels._residual_norms)
        fast_kernels._residual_norms(
            np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(R, dtype=float),
            ka["free"], np.ascontiguousarray(state.forces, dtype=float),
            np.ascontiguousarray(state.moments, dtype=float), g, ka["static"][0],
            np.ascontiguousarray(targets, dtype=float), v, at)
    (ext_f, ext_m, reac_f, reac_m, end_f, end_m, rf, rm, rcf, rcm, tgt_r, tgt_q, res_kr,
     res_kq) = v.tolist()
    i_rf, i_rm, i_cf, i_cm, i_kr, i_kq = at.tolist()
    fscale = max(ext_f, reac_f, end_f, abs(lam) * comp.dl_force_scale)
    mscale = max(ext_m, reac_m, end_m, abs(lam) * comp.dl_moment_scale)
    size = comp.size
    fscale = max(fscale, mscale / size, 1e-300)
    mscale = max(mscale, fscale * size)
    tgt_ok = tgt_r <= settings.displacement_tol * size and tgt_q <= settings.rotation_tol
    tol_f = settings.force_tol * fscale
    tol_m = settings.moment_tol * mscale
    parts = [
        (rf / tol_f, "force", i_rf), (rm / tol_m, "moment", i_rm),
        (rcf / tol_f, "element force", i_cf), (rcm / tol_m, "element moment", i_cm),
        (res_kr / settings.displacement_tol, "element position closure", i_kr),
        (res_kq / settings.rotation_tol, "element rotation closure", i_kq),
    ]
    scaled = max(p[0] for p in parts)
    at_floor = scaled <= 1.0
    if scaled > 1.0 and np.isfinite(scaled):
        # round-off levels: the mixed element's rows sum terms of the size of
        # the scales; penalty-like interfaces add k |x| (x the coordinates)
        xmax = comp.coordinate_scale
        kitf = 0.0
        for dofs, mat in groups[1:]:
            d = np.abs(mat.diagonal(axis1=1, axis2=2))
            trans = (dofs % 6) < 3
            if trans.shape == d.shape:
                kitf = max(kitf, float(d[trans].max(initial=0.0)))
        floor_f = _ROUNDOFF * (fscale + kitf * xmax)
        floor_m = _ROUNDOFF * (mscale + (fscale + kitf * xmax) * xmax)
        Lmin = comp.shortest_element
        floors = [floor_f, floor_m, floor_f, floor_m, _ROUNDOFF * xmax / Lmin, _ROUNDOFF]
        at_floor = all(p[0] * tol <= max(tol, fl) for p, tol, fl in zip(
            parts, [tol_f, tol_m, tol_f, tol_m, settings.displacement_tol,
                    settings.rotation_tol], floors))
    worst = max(parts, key=lambda p: p[0])
    lin.worst_at = (worst[1], worst[2], worst[0])
    lin.comp = comp
    return scaled, at_floor, targets, tgt_ok


def _increments_small(comp: _Compiled, dprev, settings: NewtonSettings) -> bool:
    """Whether the last Newton increment is below the increment tolerances
    (or at the round-off level of the coordinates)."""
    if dprev is None:
        return False
    return bool(dprev[0] <= max(settings.displacement_tol * comp.size,
                                _ROUNDOFF * comp.coordinate_scale)
                and dprev[1] <= max(settings.rotation_tol, _ROUNDOFF))


def _accept(comp: _Compiled, scaled: float, at_floor: bool, dprev,
            settings: NewtonSettings) -> bool:
    """Whether an iterate (after at least one iteration, supports on target) converged.

    Equilibrium decides together with the last increment: the scaled
    residual (:func:`_residual_check`) at most 1, or at the round-off floor,
    with a last increment below the increment tolerances; or the increment
    itself at round-off (no iteration can improve the state). A small
    residual alone is not enough: at a singular point (a bifurcation, a beam
    closed into full loops with its end rotation prescribed) every state of a
    whole family is an equilibrium, and the increments along it, round-off
    amplified by the condition number, tell the iteration has not settled
    on one.
    """
    if _increments_at_roundoff(comp, dprev):
        return True
    return _increments_small(comp, dprev, settings) and (scaled <= 1.0 or at_floor)


def _increments_at_roundoff(comp: _Compiled, dprev) -> bool:
    """Whether the last Newton increment is at the round-off level of the
    coordinates and angles: no further iteration can improve the state.

    Newton's increment is ``K^-1 R``, so an increment this small bounds the
    error of the nodal unknowns by the precision they are stored to,
    whatever the residual's scale (a problem without loads or reactions,
    such as a prescribed rigid motion, has no force scale of its own).
    """
    return dprev is not None and bool(dprev[0] <= _ROUNDOFF * comp.coordinate_scale
                                      and dprev[1] <= _ROUNDOFF)


def _increment(comp: _Compiled, lin: _Linearization, dx: np.ndarray,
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
    fast_kernels._scatter_rows(rhs, ka["dofs"], lin.g, lin.f, True)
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


def _state_arrays(state: State) -> tuple:
    """The arrays of a state as the compiled passes take them (writable C-ordered
    float64; those of the solver's states already are, and are passed as they are)."""
    out = (state.positions, state.quaternions, state.strains, state.curvatures,
           state.forces, state.moments)
    if all(type(a) is np.ndarray and a.dtype == np.float64 and a.flags.c_contiguous
           and a.flags.writeable for a in out):
        return out
    return tuple(np.array(a, dtype=float, order="C") for a in out)


def _recover(comp: _Compiled, state: State, lin: _Linearization, dx: np.ndarray,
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
    dr, dt = fast_kernels._update_state(
        *_state_arrays(state), c(dx, dtype=float), lin.X, ka["dofs"], c(rate, dtype=float),
        float(dlam), fast_kernels._COEF, fast_kernels._XS, *new)
    return State(*new), (dr, dt)


def _newton(comp: _Compiled, state: State, lam: float, settings: NewtonSettings,
            lam_from: float | None = None):
    """Newton iterations at a fixed load factor from a state converged at ``lam_from``.

    A step is accepted only after at least one iteration (the load or the
    prescribed motions changed), when the residual is below its tolerance
    (or at the round-off floor, see :func:`_residual_check`), the last
    increment below the increment tolerances and the supports on target.

    Returns (state, iterations, converged, reactions, history, message, mu),
    ``mu`` the end-force corrections of interface elements at the last state.
    """
    history: list[float] = []
    dprev = None
    lin = None
    fused = comp._fused
    for it in range(settings.max_iterations + 1):
        try:
            lin = _linearize(comp, state, lam) if fused is None else fused.linearize(state, lam)
        except (np.linalg.LinAlgError, ArithmeticError) as err:
            # a diverging iterate can make the element equations singular or
            # their arithmetic fail: a failed step (cut back), not a crash
            return state, it, False, None, history, (
                f"singular element equations ({type(err).__name__}: {err})"
                + comp.conditioning_hint()), None
        scaled, at_floor, targets, tgt_ok = _residual_check(
            comp, state, lam, lin, settings, lam_from if it == 0 else None)
        history.append(float(scaled))
        if not math.isfinite(scaled):
            return state, it, False, None, history, (
                f"non-finite residual ({lin.worst})" + comp.conditioning_hint()), None
        if it > 0 and tgt_ok and _accept(comp, scaled, at_floor, dprev, settings):
            return state, it, True, lin.R, history, "converged", lin.mu
        if it == settings.max_iterations:
            break
        try:
            if fused is None:
                dx = targets.copy()
                _increment(comp, lin, dx)
            else:  # no prescribed increments: the targets are zero
                new_state, dprev = fused.step(state, lin)
        except SingularMatrixError as err:
            return state, it, False, None, history, (
                f"singular tangent ({err})" + comp.conditioning_hint()), None
        if fused is None:
            state, dprev = _recover(comp, state, lin, dx)
        else:
            state = new_state
    return state, settings.max_iterations, False, None, history, _no_convergence(
        comp, lin, history, dprev, settings), None


def _no_convergence(comp: _Compiled, lin, history: list[float], dprev,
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
    base = settings or NewtonSettings()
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
        ``tol`` and reliable (:mod:`skfem_reissner.adaptive`); the result is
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
        not reliable (:mod:`skfem_reissner.adaptive`).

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
    comp = _Compiled(model)
    state = comp.initial
    msg = _mechanism_message(model, comp)
    if msg:
        raise MechanismError(msg)
    if resume is None:
        lin0 = _linearize(comp, state, 0.0)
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


__all__ += ["DOF_NAMES"]


_MOVED_TO_PATH = ("ArcLengthSettings", "follow_path", "solve_path")


def __getattr__(name: str):
    """Names of path following, kept importable from here (they live in
    :mod:`skfem_reissner.path`)."""
    if name in _MOVED_TO_PATH:
        from . import path

        return getattr(path, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
