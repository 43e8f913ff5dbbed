"""What a solve returns: :class:`Result`, and :func:`load_result`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks
from ..math import rotations as rot
from ..model import Beam, Model, Where
from .state import State

__all__ = ["Result", "load_result"]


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
        (:class:`~skfem_reissner.solvers.adaptive.Refinement`: rounds, elements per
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

        An :class:`~skfem_reissner.solvers.estimates.ErrorEstimate`: ``float()`` of it
        is the largest estimated position error over the nodes (a length);
        it also gives the error per node, per beam, per element
        (:meth:`element_errors`), of the reactions and of the interface gaps
        and tractions. The model is solved once more on meshes with pairs of
        elements merged, starting from this solution
        (:func:`~skfem_reissner.solvers.estimates.estimate_error`); a solve that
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
        :class:`~skfem_reissner.solvers.estimates.EstimateNotAvailable` when the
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
        from ..interface.kernels import point_kinematics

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
