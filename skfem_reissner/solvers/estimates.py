"""Discretisation error estimates of a solution, from a coarsened-mesh comparison.

Method
------
The element is exact for constant strains and converges at second order
otherwise: node positions, reactions and interface tractions have errors
``C h^2`` (``docs/verification.md``; the sweeps of
``benchmarks/bench_precision.py`` measure rates of 2.0). The model is built
once more on meshes with pairs of neighbouring elements merged
(:func:`coarsen_model`: element length ``2 h``) and solved at the same load
factor, Newton starting from the converged fine state restricted to the
kept nodes (the element unknowns from those of the merged elements), so it
converges in a few iterations. With ``x_h = x + C h^2`` and
``x_2h = x + 4 C h^2`` the error of the fine value is

    ``e_h = x_h - x ~= (x_2h - x_h) / (2^p - 1)``,   ``p = 2``,

for every quantity compared: positions at every node (at a removed middle
node the coarse element's own interior kinematics at that point),
rotations, support reactions and interface gaps and tractions (the coarse
model evaluated at the fine bond points, with the fine points' law history).

Per element the indicator is local: how differently the merged element and
the fine pair it replaces carry end b relative to end a (relative position
and rotation in the frame of end a, the rotation at a lever of the model
size). A pair's local error is of order ``h^(p+1)``, so the difference is
``(2^(p+1) - 2)`` times the local error of one fine element; an element left
alone (odd count between kept nodes) gets the mean of its neighbours'.

Nodes are kept wherever the model attaches something: supports, prescribed
values, point loads, the ends of distributed loads, of interface regions
(and of the parts of the partner layer that carry bond points), of mesh
subdomains and named boundaries, and the beam ends.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .. import _checks
from .._threads import with_single_threaded_blas
from ..interface.interfaces import CompiledInterface
from ..interface.kernels import point_kinematics
from ..math import rotations as rot
from ..mesh.meshes import _carry, chain_nodes, curve_geometry
from ..model import Beam, Model, Where, _DistributedLoad, _PointLoad, _Support
from .passes import ROUNDOFF

__all__ = ["CoarseModel", "ErrorEstimate", "EstimateNotAvailable", "RefinedModel",
           "coarsen_model", "estimate_error", "refine_model"]


class EstimateNotAvailable(ValueError):
    """The error estimate could not be formed (the reason is the message)."""


@dataclass
class CoarseModel:
    """A model on meshes with pairs of neighbouring elements merged.

    Attributes
    ----------
    model : Model
        The coarse model (same sections, supports, loads and interfaces).
    beams : list of Beam
        Its beams, in the order of the fine model's.
    kept : list of ndarray
        Per beam: the fine node index of every coarse node (chain order).
    node_map : list of ndarray
        Per beam: the coarse node of every fine node, -1 where it was removed.
    element_map : list of ndarray
        Per beam: the coarse element of every fine element.
    element_xi : list of ndarray
        Per beam, (2, nelems): where the fine element's ends a and b sit in
        its coarse element (0 at end a, 1 at end b of the coarse element).
    """

    model: Model
    beams: list
    kept: list
    node_map: list
    element_map: list
    element_xi: list


def _transitions(mask_per_element: np.ndarray) -> np.ndarray:
    """Chain positions of the nodes between two elements whose values differ."""
    v = np.asarray(mask_per_element)
    return np.flatnonzero(v[1:] != v[:-1]) + 1


def _kept_positions(model: Model, beam: Beam, chain: np.ndarray, compiled=None) -> set[int]:
    """Chain positions of the nodes that coarsening keeps on a beam."""
    ne = beam.nelems
    pos = np.empty(beam.nnodes, dtype=np.int64)
    pos[chain] = np.arange(chain.size)
    keep = {0, ne}
    for sup in model.supports:
        if sup.beam is beam:
            keep.add(int(pos[sup.node]))
    for ld in model.point_loads:
        if ld.beam is beam:
            keep.add(int(pos[ld.node]))
    for dl in model.distributed_loads:
        if dl.beam is beam:
            m = np.zeros(ne, dtype=bool)
            m[dl.elements] = True
            keep.update(int(k) for k in _transitions(m))
    for elems in (beam.mesh.subdomains or {}).values():
        m = np.zeros(ne, dtype=bool)
        m[np.asarray(elems)] = True
        keep.update(int(k) for k in _transitions(m))
    for facets in (beam.mesh.boundaries or {}).values():
        keep.update(int(pos[n]) for n in np.asarray(beam.mesh.facets[0, np.asarray(facets)]))
    if compiled is not None:
        off = model.element_slice(beam).start
        for itf in compiled.interfaces:
            if itf.spec.beam_a is beam:
                # bond points per element of A: a partly bonded element keeps both ends
                counts = np.bincount(itf.elem_a - off, minlength=ne)
                keep.update(int(k) for k in _transitions(counts))
            if itf.spec.beam_b is beam:
                counts = np.bincount(itf.elem_b - off, minlength=ne) > 0
                keep.update(int(k) for k in _transitions(counts))
    return keep


def _coarse_positions(keep: set[int], ne: int) -> np.ndarray:
    """Chain positions of the coarse nodes: kept ones, and every other node between."""
    kept = sorted(keep)
    out = [kept[0]]
    for a, b in itertools.pairwise(kept):
        out += list(range(a + 2, b, 2))
        out.append(b)
    return np.asarray(out, dtype=np.int64)


def _coarse_beam(beam: Beam, chain: np.ndarray, cpos: np.ndarray):
    from skfem import MeshLine1

    mesh = beam.mesh
    nodes = chain[cpos]
    p = np.ascontiguousarray(mesh.p[:, nodes], dtype=np.float64)
    nc = nodes.size
    t = np.vstack((np.arange(nc - 1), np.arange(1, nc))).astype(np.int32)
    coarse = MeshLine1(p, t)
    ne = beam.nelems
    element_map = np.repeat(np.arange(nc - 1), np.diff(cpos))
    node_map = np.full(beam.nnodes, -1, dtype=np.int64)
    node_map[nodes] = np.arange(nc)
    # boundaries (facets are nodes of a line mesh) and subdomains follow
    if mesh.boundaries:
        bnd = {}
        for name, facets in mesh.boundaries.items():
            cn = node_map[np.asarray(mesh.facets[0, np.asarray(facets)])]
            # the facets of a chain line mesh are its nodes, in order (every
            # node of a boundary is kept)
            bnd[name] = np.unique(cn[cn >= 0]).astype(np.int32)
        coarse = coarse.with_boundaries(bnd)
    if mesh.subdomains:
        sub = {}
        for name, elems in mesh.subdomains.items():
            m = np.zeros(ne, dtype=bool)
            m[np.asarray(elems)] = True
            sub[name] = np.unique(element_map[m]).astype(np.int32)
        coarse = coarse.with_subdomains(sub)
    cg = curve_geometry(mesh)
    if cg is not None:
        ref = cg.reference  # one direction, or one per node (path_mesh)
        _carry(coarse, cg.tangents[:, nodes], ref if ref is None or ref.ndim == 1
               else ref[:, nodes])
    new = Beam(coarse, beam.section, frames=beam.frames[:, nodes], name=beam.name,
               strain_basis=beam.strain_basis)
    # where the fine elements' ends sit in their coarse element (reference lengths)
    L = beam.geometry.length
    s = np.concatenate([[0.0], np.cumsum(L)])
    start = s[cpos[element_map]]
    length = s[cpos[element_map + 1]] - start
    xi = np.vstack([(s[:-1] - start) / length, (s[1:] - start) / length])
    return new, nodes, node_map, element_map, xi


def coarsen_model(model: Model, compiled=None) -> CoarseModel:
    """The model on meshes with pairs of neighbouring elements merged.

    Between two kept nodes the elements are merged two by two from the
    first kept node on; an odd element count leaves the last element alone.
    Kept are the beam ends and every node where something is attached:
    supports and prescribed values, point loads, the ends of distributed
    loads, of mesh subdomains and named boundaries, and of the interface
    points (on layer A every change of the number of bond points per
    element, so a partly bonded element stays as it is; on layer B the ends
    of the part that carries bond points). The coarse beams keep the
    sections, names, strain bases and the initial frames of the kept nodes
    (and the exact curve of a generated mesh); supports, loads, regions and
    interfaces follow.

    Parameters
    ----------
    model : Model
    compiled : optional
        The fine model's compiled arrays (``result._compiled``), to read
        where the interface points are; built when not given and the model
        has interfaces.

    Returns
    -------
    CoarseModel
        The coarse model and the node and element maps.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 5), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start"); model.force(beam, 2, [0, 1, 0])
    >>> coarse = coarsen_model(model)
    >>> coarse.kept[0].tolist(), coarse.element_map[0].tolist()
    ([0, 2, 4, 5], [0, 0, 1, 1, 2])
    """
    if not isinstance(model, Model):
        raise _checks.InputTypeError(
            f"coarsen_model: model must be a Model, got {type(model).__name__}")
    if compiled is None and model.interfaces:
        from .system import DiscreteSystem

        compiled = DiscreteSystem(model)
    beams, kept, node_maps, element_maps, xis = [], [], [], [], []
    by_id = {}
    for beam in model.beams:
        chain = chain_nodes(beam.mesh)
        if not np.array_equal(beam.mesh.t[0], chain[:-1]):
            raise _checks.InputError(
                f"coarsen_model: {model._label(beam)}: elements are not numbered along the "
                "chain")
        cpos = _coarse_positions(_kept_positions(model, beam, chain, compiled), beam.nelems)
        new, nodes, node_map, element_map, xi = _coarse_beam(beam, chain, cpos)
        beams.append(new)
        kept.append(nodes)
        node_maps.append(node_map)
        element_maps.append(element_map)
        xis.append(xi)
        by_id[id(beam)] = len(beams) - 1
    coarse = Model(beams)

    def cb(beam):
        return beams[by_id[id(beam)]]

    def cn(beam, node):
        return int(node_maps[by_id[id(beam)]][node])

    for sup in model.supports:
        coarse.supports.append(_Support(cb(sup.beam), cn(sup.beam, sup.node), sup.components,
                                        sup.displacement, sup.rotation))
    for ld in model.point_loads:
        coarse.point_loads.append(_PointLoad(cb(ld.beam), cn(ld.beam, ld.node), ld.force,
                                             ld.moment, ld.follower))
    for dl in model.distributed_loads:
        em = element_maps[by_id[id(dl.beam)]]
        coarse.distributed_loads.append(_DistributedLoad(
            cb(dl.beam), dl.force, dl.moment, np.unique(em[dl.elements])))
    for fl in model.form_loads:  # a form is written for any basis: the same form
        coarse.form_loads.append(replace(fl, beam=cb(fl.beam)))
    for spec in model.interfaces:
        coarse.interfaces.append(replace(
            spec, beam_a=cb(spec.beam_a),
            beam_b=None if spec.beam_b is None else cb(spec.beam_b)))
    return CoarseModel(coarse, beams, kept, node_maps, element_maps, xis)


@dataclass
class RefinedModel:
    """A model with marked elements split in two (see :func:`refine_model`).

    Attributes
    ----------
    model : Model
    beams : list of Beam
        Its beams, in the order of the original model's.
    node_map : list of ndarray
        Per beam: the new node of every original node.
    parent : list of ndarray
        Per beam: the original element of every new element.
    """

    model: Model
    beams: list
    node_map: list
    parent: list


def _element_selection(beam: Beam, elements, where: str) -> np.ndarray:
    """Boolean mask (nelems,) of an index sequence or a mask."""
    if isinstance(elements, (str, bytes)) or _checks.is_real(elements) or isinstance(
            elements, (bool, np.bool_)):
        raise _checks.InputTypeError(
            f"{where} must be element indices or a boolean mask, got {elements!r}")
    e = np.asarray(elements)
    mask = np.zeros(beam.nelems, dtype=bool)
    if e.dtype == bool:
        if e.shape != (beam.nelems,):
            raise _checks.InputError(
                f"{where}: a boolean mask must have shape ({beam.nelems},), got {e.shape}")
        return e.copy()
    if e.ndim != 1:
        raise _checks.InputError(f"{where} must be a 1-D sequence, got shape {e.shape}")
    for v in e.tolist():
        mask[_checks.index("element", v, beam.nelems)] = True
    return mask


def refine_model(model: Model, elements) -> RefinedModel:
    """The model with the marked elements split in two at their middle.

    The new node is the element's own midpoint in the initial configuration
    (its constant-curvature arc through the end frames, with the frame
    there): on the exact curve of a generated line, arc or helix mesh,
    whose elements reproduce their piece of curve exactly. Supports, point
    loads, distributed loads (both halves of a loaded element), mesh
    subdomains and boundaries and interfaces (regions are arc lengths or
    tags, and follow) are carried over; the beams keep their names,
    sections and strain bases.

    Parameters
    ----------
    model : Model
    elements : dict or sequence
        Per beam, the elements to split: ``{beam: indices or mask}``, or a
        sequence with one entry per beam of the model (None: none).

    Returns
    -------
    RefinedModel

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.arc_mesh(3.0, np.pi / 2, 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> fine = refine_model(model, {beam: [1]})
    >>> fine.beams[0].nelems, fine.parent[0].tolist()
    (3, [0, 1, 1])
    >>> centre = np.array([0.0, 3.0, 0.0])  # the new node lies on the arc
    >>> bool(np.isclose(np.linalg.norm(fine.beams[0].mesh.p[:, 2] - centre), 3.0, rtol=1e-12))
    True
    >>> bool(np.isclose(fine.beams[0].length, 3.0 * np.pi / 2, rtol=1e-12))
    True
    """
    from skfem import MeshLine1

    if not isinstance(model, Model):
        raise _checks.InputTypeError(
            f"refine_model: model must be a Model, got {type(model).__name__}")
    if isinstance(elements, dict):
        for b in elements:
            model._check(b, "refine_model")
        per_beam = [elements.get(b) for b in model.beams]
    else:
        if isinstance(elements, (str, bytes)) or not hasattr(elements, "__len__") or len(
                elements) != len(model.beams):
            raise _checks.InputError(
                f"refine_model: elements must be a dict {{beam: elements}} or a sequence of "
                f"{len(model.beams)} entries (one per beam)")
        per_beam = list(elements)
    beams, node_maps, parents = [], [], []
    by_id = {}
    for bi, (beam, sel) in enumerate(zip(model.beams, per_beam)):
        where = f"refine_model: {model._label(beam)}: elements"
        mask = np.zeros(beam.nelems, dtype=bool) if sel is None else _element_selection(
            beam, sel, where)
        chain = chain_nodes(beam.mesh)
        if not np.array_equal(beam.mesh.t[0], chain[:-1]):
            raise _checks.InputError(
                f"refine_model: {model._label(beam)}: elements are not numbered along the "
                "chain")
        split = np.flatnonzero(mask)
        z = np.zeros((split.size, 3))
        p0, q0 = beam.mesh.p, beam.frames
        from .state import State

        zero = np.zeros((3, beam.nelems))
        kin = point_kinematics(beam.geometry, beam.mesh.t[0],
                               State(p0, q0, zero, zero, zero, zero), split,
                               np.full(split.size, 0.5), z, jacobian=False)
        q_mid = rot.from_matrix(np.moveaxis(kin["Rx"], 0, -1))
        # new chain: each original node, then the midpoint of a split element after it
        count = 1 + mask.astype(np.int64)
        parent = np.repeat(np.arange(beam.nelems), count)
        start = np.concatenate([[0], np.cumsum(count)])  # new chain position of old node k
        nn = start[-1] + 1
        p = np.empty((3, nn))
        q = np.empty((4, nn))
        p[:, start] = p0[:, chain]
        q[:, start] = q0[:, chain]
        p[:, start[split] + 1] = kin["p"].T
        q[:, start[split] + 1] = q_mid
        t = np.vstack((np.arange(nn - 1), np.arange(1, nn))).astype(np.int32)
        mesh = MeshLine1(np.ascontiguousarray(p), t)
        node_map = np.empty(beam.nnodes, dtype=np.int64)
        node_map[chain] = start
        old = beam.mesh
        if old.boundaries:
            mesh = mesh.with_boundaries({
                name: np.flatnonzero(np.isin(mesh.facets[0], node_map[np.asarray(
                    old.facets[0, np.asarray(f)])])).astype(np.int32)
                for name, f in old.boundaries.items()})
        if old.subdomains:
            mesh = mesh.with_subdomains({
                name: np.flatnonzero(np.isin(parent, np.asarray(e))).astype(np.int32)
                for name, e in old.subdomains.items()})
        cg = curve_geometry(old)
        if cg is not None:
            tangents = np.empty((3, nn))
            tangents[:, start] = cg.tangents[:, chain]
            tangents[:, start[split] + 1] = kin["Rx"][:, :, 0].T
            ref = cg.reference
            if ref is not None and ref.ndim == 2:  # one per node (path_mesh): the frames' G3
                ref = np.empty((3, nn))
                ref[:, start] = cg.reference[:, chain]
                ref[:, start[split] + 1] = kin["Rx"][:, :, 2].T
            _carry(mesh, tangents, ref)
        beams.append(Beam(mesh, beam.section, frames=q, name=beam.name,
                          strain_basis=beam.strain_basis))
        node_maps.append(node_map)
        parents.append(parent)
        by_id[id(beam)] = bi
    fine = Model(beams)
    for sup in model.supports:
        bi = by_id[id(sup.beam)]
        fine.supports.append(_Support(beams[bi], int(node_maps[bi][sup.node]), sup.components,
                                      sup.displacement, sup.rotation))
    for ld in model.point_loads:
        bi = by_id[id(ld.beam)]
        fine.point_loads.append(_PointLoad(beams[bi], int(node_maps[bi][ld.node]), ld.force,
                                           ld.moment, ld.follower))
    for dl in model.distributed_loads:
        bi = by_id[id(dl.beam)]
        fine.distributed_loads.append(_DistributedLoad(
            beams[bi], dl.force, dl.moment, np.flatnonzero(np.isin(parents[bi], dl.elements))))
    for fl in model.form_loads:
        fine.form_loads.append(replace(fl, beam=beams[by_id[id(fl.beam)]]))
    for spec in model.interfaces:
        fine.interfaces.append(replace(
            spec, beam_a=beams[by_id[id(spec.beam_a)]],
            beam_b=None if spec.beam_b is None else beams[by_id[id(spec.beam_b)]]))
    return RefinedModel(fine, beams, node_maps, parents)


# ----------------------------------------------------------------------------- estimate
def _angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of ``Ra^T Rb`` for stacks (n, 3, 3)."""
    c = 0.5 * (np.einsum("nij,nij->n", Ra, Rb) - 1.0)
    return np.arccos(np.clip(c, -1.0, 1.0))


def _matrices(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of quaternions (4, n)."""
    return np.moveaxis(rot.to_matrix(q), -1, 0)


@dataclass
class ErrorEstimate:
    """Estimated discretisation error of a result at one step.

    Errors are of the fine (the user's) solution: ``value - exact``, so the
    corrected value is ``value - error``. Float conversion gives
    :attr:`position`. When the estimate is not available, :attr:`available`
    is False, :attr:`reason` says why, :attr:`position` is NaN and the
    methods raise :class:`EstimateNotAvailable`.

    Attributes
    ----------
    available : bool
    reason : str
    step : int
        The step estimated.
    load_factor : float
    order : float
        Convergence order ``p`` assumed.
    position : float
        Largest estimated position error over the nodes (a length).
    rotation : float
        Largest estimated rotation error over the nodes (radians).
    observed_order : float or None
        ``log2`` of the ratio of the largest position differences of the
        next coarser pair of meshes (``4h`` against ``2h``) and of this pair
        (``2h`` against ``h``), where a second coarsening is possible: near
        2 in the asymptotic range, where the estimate holds. Formed when
        first asked (one more solve, on a quarter of the elements).
    reliable : bool
        False when the observed order lies outside 1.5 to 3 (the meshes do
        not resolve the solution well enough for an order-2 estimate; the
        numbers are then only an indication) or could not be formed; True
        also where the estimate is at round-off (an exact solution).
    iterations : int
        Newton iterations of the coarse solve.
    time : float
        Seconds spent forming the estimate.
    coarse : CoarseModel or None
    """

    available: bool
    reason: str
    step: int
    load_factor: float
    order: float
    position: float = float("nan")
    rotation: float = float("nan")
    iterations: int = 0
    time: float = 0.0
    coarse: CoarseModel | None = field(default=None, repr=False)
    _model: Model | None = field(default=None, repr=False)
    _nodes: np.ndarray | None = field(default=None, repr=False)
    _node_rotations: np.ndarray | None = field(default=None, repr=False)
    _elements: np.ndarray | None = field(default=None, repr=False)
    _reactions: np.ndarray | None = field(default=None, repr=False)
    _interfaces: list = field(default_factory=list, repr=False)
    _next: ErrorEstimate | None = field(default=None, repr=False)
    _next_maker: object = field(default=None, repr=False)
    _checked: bool = field(default=False, repr=False)
    _observed_order: float | None = field(default=None, repr=False)
    _reliable: bool = field(default=False, repr=False)
    _roundoff: float = field(default=0.0, repr=False)

    def _check_order(self) -> None:
        """Form the next coarser estimate (once, when the order is first asked)."""
        if self._checked:
            return
        self._checked = True
        if self.available and self._next_maker is not None:
            t0 = time.perf_counter()
            nxt = self._next_maker()
            self._next_maker = None
            self.time += time.perf_counter() - t0
            if nxt.available:
                self._next = nxt
                self._observed_order = self.order_of(self.position, nxt.position)
                self._reliable = (self._observed_order is not None
                                  and 1.5 <= self._observed_order <= 3.0)
        if self.available and self.position <= self._roundoff:
            self._reliable = True  # exact to round-off: nothing to converge

    @property
    def observed_order(self) -> float | None:
        """Observed order from the next coarser pair of meshes (see the class notes)."""
        self._check_order()
        return self._observed_order

    @property
    def reliable(self) -> bool:
        """Whether the observed order lies between 1.5 and 3 (or the error is round-off)."""
        self._check_order()
        return self._reliable

    @property
    def next_coarser(self) -> ErrorEstimate | None:
        """The estimate of the coarse solution on meshes coarsened once more (or None)."""
        self._check_order()
        return self._next

    def __float__(self) -> float:
        return float(self.position)

    def __format__(self, spec: str) -> str:
        return format(float(self.position), spec) if spec else str(self)

    def __str__(self) -> str:
        if not self.available:
            return f"error estimate not available: {self.reason}"
        text = (f"estimated error {self.position:.3g} in position (largest over the nodes), "
                f"{self.rotation:.3g} rad in rotation")
        if not self.reliable:
            text += (" (not reliable: observed order "
                     + ("unknown" if self.observed_order is None else
                        f"{self.observed_order:.2g}") + ", expected 2)")
        return text

    def order_of(self, fine: float, next_coarser: float) -> float | None:
        """Observed order from the differences of a quantity on two mesh pairs."""
        if not (np.isfinite(fine) and np.isfinite(next_coarser)) or fine == 0.0:
            return None
        if next_coarser == 0.0:
            return None
        return float(np.log2(abs(next_coarser) / abs(fine)))

    def _need(self) -> None:
        if not self.available:
            raise EstimateNotAvailable(f"error estimate not available: {self.reason}")

    def nodes(self, beam: Beam) -> np.ndarray:
        """Estimated position error of every node of a beam, (3, nnodes), global basis."""
        self._need()
        return self._nodes[:, self._model.node_slice(beam)].copy()

    def node_rotations(self, beam: Beam) -> np.ndarray:
        """Estimated rotation error (angle, radians) of every node of a beam, (nnodes,)."""
        self._need()
        return self._node_rotations[self._model.node_slice(beam)].copy()

    def beam(self, beam: Beam) -> float:
        """Largest estimated position error over the nodes of a beam."""
        return float(np.linalg.norm(self.nodes(beam), axis=0).max())

    def elements(self, beam: Beam) -> np.ndarray:
        """Local error indicator of every element of a beam (a length), (nelems,).

        The two elements of a merged pair share one value; an element left
        alone gets the mean of its merged neighbours' (NaN without one).
        """
        self._need()
        return self._elements[self._model.element_slice(beam)].copy()

    def reaction(self, beam: Beam, where: Where) -> np.ndarray:
        """Estimated error of ``result.reaction(beam, where)``, (6,)."""
        self._need()
        node = self._model.global_node(beam, where)
        return self._reactions[6 * node: 6 * node + 6].copy()

    def interface(self, index: int = 0) -> dict[str, np.ndarray]:
        """Estimated errors of ``result.interface(index)``: ``gap``, ``traction`` (3, npoints)."""
        self._need()
        index = _checks.index("interface", index, len(self._interfaces))
        return {k: v.copy() for k, v in self._interfaces[index].items()}


def _unavailable(step, lam, order, reason, t0) -> ErrorEstimate:
    return ErrorEstimate(False, reason, step, lam, order, time=time.perf_counter() - t0)


def _history_at(fine_itf, coarse_itf, history):
    """The fine points' history carried to the coarse points (along layer A)."""
    if history is None:
        return None
    h = np.asarray(history)
    if h.ndim < 1 or h.shape[0] != fine_itf.npoints or not np.issubdtype(h.dtype, np.floating):
        raise EstimateNotAvailable(
            "the interface law's history is not an array with one row per point, so it "
            "cannot be carried to the coarse points")
    s_f, s_c = fine_itf.arclength, coarse_itf.arclength
    order = np.argsort(s_f, kind="stable")
    flat = h.reshape(h.shape[0], -1)[order]
    out = np.column_stack([np.interp(s_c, s_f[order], flat[:, k]) for k in range(flat.shape[1])])
    return out.reshape((coarse_itf.npoints,) + h.shape[1:])


def _interior_gaps(comp, state, itf: CompiledInterface, elems_a, xi_a, elems_b, xi_b):
    """Gaps (law basis) at points of an interface from the elements' own interior
    kinematics (not the interpolation between their end points), (m, 3)."""
    def points(st, elems, xi, offsets):
        return point_kinematics(comp.geometry, comp.ea, st, elems, xi, offsets, jacobian=False)

    ka, ka0 = points(state, elems_a, xi_a, itf.offset_a), points(comp.initial, elems_a, xi_a,
                                                                  itf.offset_a)
    if itf.foundation:
        d, d0 = ka0["p"] - ka["p"], np.zeros_like(ka["p"])
    else:
        kb = points(state, elems_b, xi_b, itf.offset_b)["p"]
        kb0 = points(comp.initial, elems_b, xi_b, itf.offset_b)["p"]
        d, d0 = kb - ka["p"], kb0 - ka0["p"]
    if itf.local:
        return np.einsum("nji,nj->ni", ka["Rx"], d) - np.einsum("nji,nj->ni", ka0["Rx"], d0)
    return d - d0


def _interface_errors(comp_c, state_c, fine_comp, state_f, itf_f: CompiledInterface,
                      coarse: CoarseModel, fine_model: Model, data: dict, scale: float):
    """Estimated errors of the gaps and tractions at the fine interface points.

    The user reads the gap interpolated between the element end points; its
    error is that interpolation's error, estimated as its difference from
    the element's own interior kinematics (which follows the curvature), plus
    the error of the interior kinematics, estimated by the coarse model at the
    same points: ``(g_2h - g_h) / (2^p - 1)``.
    """
    def mapped(elems, xi):
        e_c = np.empty_like(elems)
        x_c = np.empty_like(xi)
        for bi, beam in enumerate(fine_model.beams):
            sl = fine_model.element_slice(beam)
            inside = (elems >= sl.start) & (elems < sl.stop)
            if not np.any(inside):
                continue
            local = elems[inside] - sl.start
            em, ex = coarse.element_map[bi], coarse.element_xi[bi]
            e_c[inside] = coarse.model.element_slice(coarse.beams[bi]).start + em[local]
            x_c[inside] = (1.0 - xi[inside]) * ex[0, local] + xi[inside] * ex[1, local]
        return e_c, x_c

    fb = (None, None) if itf_f.foundation else (itf_f.elem_b, itf_f.xi_b)
    cb = (None, None) if itf_f.foundation else mapped(itf_f.elem_b, itf_f.xi_b)
    g_f = _interior_gaps(fine_comp, state_f, itf_f, itf_f.elem_a, itf_f.xi_a, *fb)
    g_c = _interior_gaps(comp_c, state_c, itf_f, *mapped(itf_f.elem_a, itf_f.xi_a), *cb)
    gap = data["gap"].T
    gap_error = (gap - g_f) + (g_c - g_f) * scale
    t_exact, _ = itf_f.law.traction(gap - gap_error, data.get("history"))
    return {"gap": gap_error.T.copy(), "traction": data["traction"] - np.asarray(t_exact).T}


#: The coarse solve stops when its scaled residual has fallen by this factor
#: from the restricted fine state (or is within the Newton tolerances): the
#: coarse state is then known to a part in about ``1 / RESIDUAL_DROP`` of its
#: distance from the fine one, which is what the estimate uses, and Newton's
#: quadratic convergence gets there in one or two iterations.
RESIDUAL_DROP = 1e-4


def _coarse_solve(comp, state, lam: float, settings):
    """Newton on the coarse model from the restricted fine state, at a fixed load factor.

    Returns (state, iterations, converged, reactions, message).
    """
    from ..linalg.assembly import SingularMatrixError
    from .iteration import _increment, _linearize, _recover, _residual_check

    first = None
    for it in range(settings.max_iterations + 1):
        lin = _linearize(comp, state, lam)
        scaled, at_floor, targets, tgt_ok = _residual_check(comp, state, lam, lin, settings)
        if not np.isfinite(scaled):
            return state, it, False, None, f"non-finite residual ({lin.worst})"
        first = scaled if first is None else first
        if tgt_ok and (scaled <= 1.0 or at_floor or scaled <= RESIDUAL_DROP * first):
            return state, it, True, lin.R, "converged"
        if it == settings.max_iterations:
            break
        dx = targets.copy()
        try:
            _increment(comp, lin, dx)
        except SingularMatrixError as err:
            return state, it, False, None, f"singular tangent ({err})"
        state, _ = _recover(comp, state, lin, dx)
    return state, settings.max_iterations, False, None, (
        f"no convergence in {settings.max_iterations} iterations ({lin.worst})")


def _coarse_result(coarse: CoarseModel, comp_c, state_c, lam: float, R_c):
    """The coarse solution as a one-step result (to coarsen it once more)."""
    from .result import Result

    r = Result(coarse.model)
    r._compiled = comp_c
    r.states = [state_c]
    r.load_factors_list = [lam]
    r.iterations = [0]
    r.reactions_list = [R_c]
    r.interface_data = [[itf.data(comp_c, state_c) for itf in comp_c.interfaces]]
    r.converged = True
    return r


@with_single_threaded_blas
def estimate_error(result, step: int = -1, order: float = 2.0, settings=None,
                   check_order: bool = True) -> ErrorEstimate:
    """Estimate the discretisation error of a result (see the module docstring).

    Parameters
    ----------
    result : Result
        A solved model (:func:`skfem_reissner.solve` or
        :func:`skfem_reissner.solve_path`).
    step : int
        The step to estimate (default the last).
    order : float
        Convergence order ``p`` of the quantities (2 for this element).
    settings : NewtonSettings, optional
        Tolerances of the coarse solve (default ones).
    check_order : bool
        Allow :attr:`ErrorEstimate.observed_order` and
        :attr:`ErrorEstimate.reliable` to coarsen once more (``4h``) when
        they are first asked (a solve on a quarter of the elements); without
        it only a round-off estimate counts as reliable.

    Returns
    -------
    ErrorEstimate
        With ``available`` False (and the reason) where no element can be
        merged, the coarse solve does not converge, or an interface law's
        history cannot be carried to the coarse points.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start"); model.force(beam, "end", [0, 1, 0])
    >>> est = estimate_error(sr.solve(model))
    >>> est.available, 1e-4 < est.position < 1e-2
    (True, True)
    """
    from .settings import DEFAULT_SETTINGS
    from .state import State
    from .system import DiscreteSystem

    t0 = time.perf_counter()
    model = result.model
    nsteps = len(result.states)
    if nsteps == 0:
        raise EstimateNotAvailable("error estimate: the result has no steps")
    step = _checks.index("step", step, nsteps)
    lam = float(result.load_factors[step])
    order = _checks.real("estimate_error: order", order, positive=True)
    fine_comp = getattr(result, "_compiled", None)
    if fine_comp is None:
        fine_comp = DiscreteSystem(model)
        result._compiled = fine_comp
    coarse = coarsen_model(model, fine_comp)
    if coarse.model.nelems == model.nelems:
        return _unavailable(step, lam, order, (
            "no element can be merged with a neighbour (every node carries a support, a "
            "load or an interface end, or the beams have one element each)"), t0)
    try:
        comp_c = DiscreteSystem(coarse.model)
    except ValueError as err:  # e.g. an interface that finds no points on the coarse mesh
        return _unavailable(step, lam, order, f"the coarse model cannot be built ({err})", t0)
    sf = result.states[step]
    # the fine state restricted to the kept nodes, element unknowns from the merged ones
    kept_global = np.concatenate([model.node_slice(b).start + k
                                  for b, k in zip(model.beams, coarse.kept)])
    emap = np.concatenate([coarse.model.element_slice(cbm).start + em
                           for cbm, em in zip(coarse.beams, coarse.element_map)])
    L = fine_comp.geometry.length
    wsum = np.bincount(emap, L, coarse.model.nelems)

    def mean(a):
        return np.stack([np.bincount(emap, L * a[i], coarse.model.nelems) for i in range(3)]) / wsum

    # the fine element at end b of each coarse one (emap is sorted)
    last = np.cumsum(np.bincount(emap, minlength=coarse.model.nelems)) - 1
    s0 = State(sf.positions[:, kept_global].copy(), sf.quaternions[:, kept_global].copy(),
               mean(sf.strains), mean(sf.curvatures), sf.forces[:, last].copy(),
               sf.moments[:, last].copy())
    try:
        for itf_c, itf_f, data in zip(comp_c.interfaces, fine_comp.interfaces,
                                      result.interface_data[step]):
            itf_c.history = _history_at(itf_f, itf_c, data.get("history"))
    except EstimateNotAvailable as err:
        return _unavailable(step, lam, order, str(err), t0)
    settings = settings or DEFAULT_SETTINGS
    try:
        state_c, its, ok, R_c, msg = _coarse_solve(comp_c, s0, lam, settings)
    except (np.linalg.LinAlgError, ArithmeticError) as err:
        ok, msg = False, f"{type(err).__name__}: {err}"
    if not ok:
        return _unavailable(step, lam, order, f"the coarse-mesh solve did not converge ({msg})",
                            t0)
    scale = 1.0 / (2.0**order - 1.0)
    # nodes: kept ones directly, removed ones by the coarse element's interior kinematics
    nn = model.nnodes
    pc = np.empty((3, nn))
    Rc = np.empty((nn, 3, 3))
    Rf = _matrices(sf.quaternions)
    elem_ind = np.zeros(model.nelems)
    lever = comp_c.size
    for bi, (beam, cbm) in enumerate(zip(model.beams, coarse.beams)):
        ns = model.node_slice(beam)
        cns = coarse.model.node_slice(cbm)
        chain = chain_nodes(beam.mesh)
        nmap = coarse.node_map[bi]
        keptn = np.flatnonzero(nmap >= 0)
        pc[:, ns.start + keptn] = state_c.positions[:, cns.start + nmap[keptn]]
        Rc[ns.start + keptn] = _matrices(state_c.quaternions[:, cns.start + nmap[keptn]])
        removed = chain[1:-1][nmap[chain[1:-1]] < 0]
        if removed.size:
            pos = np.empty(beam.nnodes, dtype=np.int64)
            pos[chain] = np.arange(chain.size)
            e_f = pos[removed]  # the fine element that starts at the removed node
            ce = coarse.model.element_slice(cbm).start + coarse.element_map[bi][e_f]
            xi = coarse.element_xi[bi][0, e_f]
            kin = point_kinematics(comp_c.geometry, comp_c.ea, state_c, ce, xi,
                                   np.zeros((ce.size, 3)), jacobian=False)
            pc[:, ns.start + removed] = kin["p"].T
            Rc[ns.start + removed] = kin["Rx"]
        # local indicator per coarse element: relative kinematics of end b in the frame of a
        em = coarse.element_map[bi]
        ncoarse = cbm.nelems
        ta, tb = cbm.mesh.t[0], cbm.mesh.t[1]
        fa = coarse.kept[bi][ta] + ns.start
        fb = coarse.kept[bi][tb] + ns.start
        ga, gb = ta + cns.start, tb + cns.start
        Rca, Rcb = _matrices(state_c.quaternions[:, ga]), _matrices(state_c.quaternions[:, gb])
        rel_c = np.einsum("nji,jn->ni", Rca, state_c.positions[:, gb] - state_c.positions[:, ga])
        rel_f = np.einsum("nji,jn->ni", Rf[fa], sf.positions[:, fb] - sf.positions[:, fa])
        phi_c = np.swapaxes(Rca, 1, 2) @ Rcb
        phi_f = np.swapaxes(Rf[fa], 1, 2) @ Rf[fb]
        local = np.linalg.norm(rel_c - rel_f, axis=1) + lever * _angle(phi_c, phi_f)
        per_fine = local / (2.0 ** (order + 1.0) - 2.0)
        counts = np.bincount(em, minlength=ncoarse)
        vals = per_fine[em]
        alone = np.flatnonzero(counts[em] == 1)
        paired = counts[em] == 2
        for e in alone:
            nb = [vals[k] for k in (e - 1, e + 1) if 0 <= k < em.size and paired[k]]
            vals[e] = np.mean(nb) if nb else np.nan
        elem_ind[model.element_slice(beam)] = vals
    d_nodes = (pc - sf.positions) * scale
    d_rot = _angle(Rf, Rc) * scale
    reactions = np.zeros(model.ndofs)
    for sup in model.supports:
        g = model.global_node(sup.beam, sup.node)
        bi = model.beams.index(sup.beam)
        gc = coarse.model.node_slice(coarse.beams[bi]).start + coarse.node_map[bi][sup.node]
        reactions[6 * g: 6 * g + 6] = (R_c[6 * gc: 6 * gc + 6]
                                       - result.reactions_list[step][6 * g: 6 * g + 6]) * scale
    interfaces = [_interface_errors(comp_c, state_c, fine_comp, sf, itf_f, coarse, model, data,
                                    scale)
                  for itf_f, data in zip(fine_comp.interfaces, result.interface_data[step])]
    est = ErrorEstimate(
        True, "", step, lam, order,
        position=float(np.linalg.norm(d_nodes, axis=0).max()),
        rotation=float(d_rot.max()), iterations=int(its),
        coarse=coarse, _model=model, _nodes=d_nodes, _node_rotations=d_rot,
        _elements=elem_ind, _reactions=reactions, _interfaces=interfaces)
    est._roundoff = ROUNDOFF * comp_c.coordinate_scale
    if check_order:
        est._next_maker = lambda: estimate_error(
            _coarse_result(coarse, comp_c, state_c, lam, R_c), 0, order, settings,
            check_order=False)
    else:
        est._checked = True
        est._reliable = est.position <= est._roundoff
    est.time = time.perf_counter() - t0
    return est
