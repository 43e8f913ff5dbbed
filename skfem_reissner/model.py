"""Beams, supports and loads: the model that :func:`skfem_reissner.solve` solves.

This is the module that talks to scikit-fem: each beam's dofs are numbered by
scikit-fem's :class:`skfem.Dofs` on the beam's :class:`skfem.MeshLine1` with
the 6-dof nodal element (``r^1 r^2 r^3 theta^1 theta^2 theta^3``), and the
beams of a model are stacked one after another in the global numbering.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from skfem import MeshLine1

from .beam_kernels import ElementGeometry, element_geometry
from .dofs import BEAM_DOFNAMES
from .section import Section

__all__ = ["DOF_NAMES", "Beam", "Model"]

DOF_NAMES = BEAM_DOFNAMES

Where = str | int


class Beam:
    """A layer: a 3-D line mesh, a cross-section and initial material frames.

    Parameters
    ----------
    mesh : skfem.MeshLine1
        Line mesh with 3 x N points, elements ordered as a chain.
    section : Section
        Cross-section stiffness (material basis: axis 1 normal to the section).
    frames : ndarray, shape (4, nnodes), optional
        Initial quaternions rotating the global basis onto (G1, G2, G3) at
        each node. Default :func:`skfem_reissner.node_frames` with
        ``reference`` and ``twist``: G1 is the tangent; for a straight beam
        along x, G2 = y and G3 = z; for a plane curve G3 is normal to its
        plane.
    reference, twist
        Passed to :func:`skfem_reissner.node_frames` when ``frames`` is not
        given.
    name : str, optional
        Label used in messages and output files.
    strain_basis : {"material", "global"}
        Basis in which the translational strain is constant on each element:
        ``"material"`` (default; ``r' = R(x) (E1 + c + Gamma)``, energy
        independent of the rotations) or ``"global"`` (the abstract's
        choice; ``r' = gamma + R(x) (E1 + c)``, energy with the
        mid-element rotation). Both are objective and exact for constant
        curvature; interfaces and the compiled kernel need ``"material"``.

    Notes
    -----
    Initial curvature and twist of each element follow from the relative
    rotation of its end frames, its reference length from its chord (see
    :func:`skfem_reissner.beam_kernels.element_geometry`), so the unloaded
    beam has zero residual, whatever its initial shape.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> beam.nnodes, beam.nelems
    (5, 4)
    """

    def __init__(
        self,
        mesh: MeshLine1,
        section: Section,
        frames: np.ndarray | None = None,
        reference: np.ndarray | None = None,
        twist: float | np.ndarray | None = None,
        name: str | None = None,
        strain_basis: str = "material",
    ) -> None:
        from .frames import node_frames
        from .meshes import validate_line_mesh

        validate_line_mesh(mesh)
        if not isinstance(section, Section):
            raise TypeError(f"section must be a Section, got {type(section).__name__}")
        self.mesh = mesh
        self.section = section
        self.name = name
        if frames is None:
            frames = node_frames(mesh, reference=reference, twist=twist)
        frames = np.asarray(frames, dtype=float)
        if frames.shape != (4, mesh.p.shape[1]):
            raise ValueError(
                f"frames must have shape (4, {mesh.p.shape[1]}), got {frames.shape}"
            )
        norms = np.linalg.norm(frames, axis=0)
        bad = np.flatnonzero(~np.isfinite(norms) | (np.abs(norms - 1.0) > 1e-8))
        if bad.size:
            raise ValueError(f"frame of node {bad[0]} is not a unit quaternion")
        self.frames = frames / norms
        t = mesh.t
        p = mesh.p
        if strain_basis not in ("material", "global"):
            raise ValueError(
                f"strain_basis must be 'material' or 'global', got {strain_basis!r}")
        self.strain_basis = strain_basis
        geometry = element_geometry(
            p[:, t[0]].T, p[:, t[1]].T, self.frames[:, t[0]].T, self.frames[:, t[1]].T
        )
        self.geometry: ElementGeometry = replace(
            geometry, global_strain=np.full(t.shape[1], strain_basis == "global"))

    @property
    def nnodes(self) -> int:
        """Number of nodes."""
        return self.mesh.p.shape[1]

    @property
    def nelems(self) -> int:
        """Number of elements."""
        return self.mesh.t.shape[1]

    @property
    def length(self) -> float:
        """Reference length (sum of the element reference lengths)."""
        return float(self.geometry.length.sum())

    def node(self, where: Where) -> int:
        """Node index of a boundary name (``"start"``, ``"end"``) or an index.

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
        >>> beam.node("end"), beam.node(-1), beam.node(2)
        (4, 4, 2)
        """
        if isinstance(where, str):
            bnd = self.mesh.boundaries or {}
            if where in bnd:
                facets = np.asarray(bnd[where])
                nodes = np.unique(self.mesh.facets[0, facets])
                if nodes.size != 1:
                    raise ValueError(
                        f"boundary {where!r} has {nodes.size} nodes; give a node index"
                    )
                return int(nodes[0])
            if where == "start":
                return 0
            if where == "end":
                return self.nnodes - 1
            raise ValueError(
                f"unknown boundary {where!r}; known: {sorted(bnd)} or a node index"
            )
        index = int(where)
        if not -self.nnodes <= index < self.nnodes:
            raise IndexError(f"node {index} out of range for {self.nnodes} nodes")
        return index % self.nnodes

    def element_dofs(self) -> np.ndarray:
        """Local dof numbers of each element, (nelems, 12), numbered by skfem."""
        from skfem import Dofs

        from .dofs import ElementLineBeamP1

        dofs = Dofs(self.mesh, ElementLineBeamP1())
        return np.asarray(dofs.element_dofs.T, dtype=np.int64)


@dataclass(frozen=True)
class _Support:
    beam: Beam
    node: int
    components: tuple[int, ...]  # 0..5
    displacement: np.ndarray | None = None  # (3,) with nan for free comps
    rotation: np.ndarray | None = None  # (3,) rotation vector, spatial


@dataclass(frozen=True)
class _PointLoad:
    beam: Beam
    node: int
    force: np.ndarray
    moment: np.ndarray
    follower: bool = False


@dataclass(frozen=True)
class _DistributedLoad:
    beam: Beam
    force: np.ndarray  # (3,) per unit reference length, global, dead
    moment: np.ndarray
    elements: np.ndarray  # element indices


def _vector3(value, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,):
        raise ValueError(f"{what} must have 3 components, got shape {np.shape(value)}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be finite, got {v}")
    return v


class Model:
    """Beams with their supports and loads.

    Parameters
    ----------
    beams : sequence of Beam
        The layers. Their dofs are numbered one beam after another.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> model.force(beam, "end", [0.0, 1e-3, 0.0])
    >>> model.ndofs
    18
    """

    def __init__(self, beams: Sequence[Beam]) -> None:
        beams = list(beams)
        if not beams:
            raise ValueError("a model needs at least one beam")
        for b in beams:
            if not isinstance(b, Beam):
                raise TypeError(f"expected Beam, got {type(b).__name__}")
        if len({id(b) for b in beams}) != len(beams):
            raise ValueError("the same beam is listed twice")
        self.beams = beams
        offsets = np.cumsum([0] + [b.nnodes for b in beams])
        self._node_offset = {id(b): int(o) for b, o in zip(beams, offsets)}
        eoffsets = np.cumsum([0] + [b.nelems for b in beams])
        self._elem_offset = {id(b): int(o) for b, o in zip(beams, eoffsets)}
        self.nnodes = int(offsets[-1])
        self.nelems = int(eoffsets[-1])
        self.supports: list[_Support] = []
        self.point_loads: list[_PointLoad] = []
        self.distributed_loads: list[_DistributedLoad] = []
        self.interfaces: list = []

    # -- numbering -------------------------------------------------------
    @property
    def ndofs(self) -> int:
        """Number of global dofs (6 per node)."""
        return 6 * self.nnodes

    def _check(self, beam: Beam) -> None:
        if id(beam) not in self._node_offset:
            raise ValueError("beam is not part of this model")

    def global_node(self, beam: Beam, where: Where) -> int:
        """Global node index of a beam node."""
        self._check(beam)
        return self._node_offset[id(beam)] + beam.node(where)

    def node_slice(self, beam: Beam) -> slice:
        """Global node indices of a beam, as a slice."""
        self._check(beam)
        o = self._node_offset[id(beam)]
        return slice(o, o + beam.nnodes)

    def element_slice(self, beam: Beam) -> slice:
        """Global element indices of a beam, as a slice."""
        self._check(beam)
        o = self._elem_offset[id(beam)]
        return slice(o, o + beam.nelems)

    def element_dofs(self) -> np.ndarray:
        """Global dofs of every element, (nelems, 12): node a then node b."""
        return np.concatenate(
            [b.element_dofs() + 6 * self._node_offset[id(b)] for b in self.beams]
        )

    # -- supports --------------------------------------------------------
    @staticmethod
    def _components(dofs) -> tuple[int, ...]:
        if isinstance(dofs, str):
            dofs = [dofs]
        out = []
        for d in dofs:
            if isinstance(d, str):
                if d not in DOF_NAMES:
                    raise ValueError(f"unknown dof {d!r}; use one of {DOF_NAMES}")
                out.append(DOF_NAMES.index(d))
            else:
                i = int(d)
                if not 0 <= i < 6:
                    raise ValueError(f"dof index {i} not in 0..5")
                out.append(i)
        return tuple(sorted(set(out)))

    def fix(self, beam: Beam, where: Where, dofs) -> None:
        """Hold single dofs of a node at their initial value.

        Parameters
        ----------
        beam : Beam
        where : str or int
            Boundary name or node index.
        dofs : str or sequence of str
            Dof names from ``r^1 r^2 r^3 theta^1 theta^2 theta^3``; a fixed
            ``theta^i`` keeps the spin component i (global basis) zero.
        """
        self._check(beam)
        self.supports.append(_Support(beam, beam.node(where), self._components(dofs)))

    def clamp(self, beam: Beam, where: Where) -> None:
        """Hold position and rotation of a node."""
        self.fix(beam, where, DOF_NAMES)

    def pin(self, beam: Beam, where: Where) -> None:
        """Hold the position of a node; the rotation stays free."""
        self.fix(beam, where, DOF_NAMES[:3])

    def prescribe(
        self,
        beam: Beam,
        where: Where,
        displacement=None,
        rotation=None,
    ) -> None:
        """Prescribe a displacement and/or rotation, scaled by the load factor.

        Parameters
        ----------
        displacement : sequence of 3 floats or None, optional
            Global displacement at load factor 1; a ``None`` or ``nan``
            component is left free.
        rotation : sequence of 3 floats, optional
            Rotation vector (global basis) at load factor 1, applied on top of
            the initial frame: ``q = exp(lambda * rotation / 2) o q0``.
        """
        self._check(beam)
        node = beam.node(where)
        comps: list[int] = []
        disp = None
        rotv = None
        if displacement is not None:
            disp = np.array(
                [np.nan if c is None else float(c) for c in displacement], dtype=float
            )
            if disp.shape != (3,):
                raise ValueError("displacement must have 3 components")
            if np.any(np.isinf(disp)):
                raise ValueError("displacement must be finite")
            comps += [i for i in range(3) if np.isfinite(disp[i])]
        if rotation is not None:
            rotv = _vector3(rotation, "rotation")
            comps += [3, 4, 5]
        if not comps:
            raise ValueError("prescribe needs a displacement or a rotation")
        self.supports.append(_Support(beam, node, tuple(comps), disp, rotv))

    # -- loads -------------------------------------------------------------
    def force(self, beam: Beam, where: Where, vector, follower: bool = False) -> None:
        """Point force at a node, scaled by the load factor.

        Parameters
        ----------
        vector : sequence of 3 floats
            Force (global basis) at load factor 1.
        follower : bool
            If true the force turns with the node: ``F = R(q) R(q0)^T vector``.
        """
        self._check(beam)
        self.point_loads.append(
            _PointLoad(beam, beam.node(where), _vector3(vector, "force"), np.zeros(3),
                       follower)
        )

    def moment(self, beam: Beam, where: Where, vector) -> None:
        """Dead point moment (global basis) at a node, scaled by the load factor."""
        self._check(beam)
        self.point_loads.append(
            _PointLoad(beam, beam.node(where), np.zeros(3), _vector3(vector, "moment"))
        )

    def distributed_force(self, beam: Beam, vector, elements=None) -> None:
        """Dead distributed force per unit reference length (global basis).

        ``elements`` selects elements (indices or a boolean mask); default all.
        """
        self._distributed(beam, _vector3(vector, "force"), np.zeros(3), elements)

    def distributed_moment(self, beam: Beam, vector, elements=None) -> None:
        """Dead distributed moment per unit reference length (global basis)."""
        self._distributed(beam, np.zeros(3), _vector3(vector, "moment"), elements)

    def _distributed(self, beam, f, m, elements) -> None:
        self._check(beam)
        if elements is None:
            idx = np.arange(beam.nelems)
        else:
            e = np.asarray(elements)
            idx = np.flatnonzero(e) if e.dtype == bool else e.astype(np.int64)
            if idx.size and (idx.min() < 0 or idx.max() >= beam.nelems):
                raise IndexError("element index out of range")
        self.distributed_loads.append(_DistributedLoad(beam, f, m, idx))

    # -- contact ----------------------------------------------------------
    def foundation(self, beam: Beam, law, region=None, offset=None, order: int = 2,
                   name: str | None = None) -> int:
        """Elastic foundation under a beam: each point is tied to its initial position.

        Parameters
        ----------
        beam : Beam
        law : traction law
            e.g. :class:`skfem_reissner.laws.Linear`; the gap is
            ``p0 - p`` (minus the displacement of the point) in the global
            basis.
        region : Region, str, (start, end) or list of intervals, optional
            Where the foundation acts (default: everywhere); see
            :class:`skfem_reissner.interfaces.Region`.
        offset : 2 or 3 values, optional
            Section offset of the points (material basis, e.g. the bottom
            face ``(0, 0, -h/2)``); default the centroid.
        order : int
            Gauss points per element.

        Returns
        -------
        int
            Index of the interface in ``result.interface(index)``.
        """
        from .interfaces import InterfaceSpec, Region, _offset

        self._check(beam)
        self.interfaces.append(InterfaceSpec(
            beam, None, law, _offset(offset, "offset"), np.zeros(3), Region.coerce(region),
            "global", None, int(order), name))
        return len(self.interfaces) - 1

    def interface(self, beam_a: Beam, beam_b: Beam, law, offset_a=None, offset_b=None,
                  region=None, frame: str = "global", cutoff: float | None = None,
                  order: int = 2, name: str | None = None) -> int:
        """Bond between two layers.

        Integration points on ``beam_a`` inside ``region`` are paired with the
        closest material point of ``beam_b`` (at ``offset_b``) in the initial
        configuration; points whose partner is farther than ``cutoff`` are not
        part of the interface (default cutoff: the larger element length of
        the two beams plus the smallest initial distance found).

        Parameters
        ----------
        beam_a, beam_b : Beam
        law : traction law
            Force per unit length on layer A as a function of the gap
            ``p_B - p_A - Delta0``.
        offset_a, offset_b : 2 or 3 values, optional
            Section offsets (material basis) of the bonded faces.
        region : optional
            Bonded part of layer A (intervals of arc length, box, mesh tags);
            everything else is delaminated.
        frame : {"global", "interface"}
            Basis of the gap and of the law: global, or the material frame of
            layer A at the point (tangential, normal 2, normal 3).
        cutoff : float, optional
        order : int
            Gauss points per element of layer A.

        Returns
        -------
        int
            Index of the interface in ``result.interface(index)``.
        """
        from .interfaces import InterfaceSpec, Region, _offset

        self._check(beam_a)
        self._check(beam_b)
        if frame not in ("global", "interface"):
            raise ValueError(f"frame must be 'global' or 'interface', got {frame!r}")
        if cutoff is not None and not cutoff > 0:
            raise ValueError(f"cutoff must be positive, got {cutoff}")
        self.interfaces.append(InterfaceSpec(
            beam_a, beam_b, law, _offset(offset_a, "offset_a"), _offset(offset_b, "offset_b"),
            Region.coerce(region), frame, cutoff, int(order), name))
        return len(self.interfaces) - 1
