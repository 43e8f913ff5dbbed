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

from . import _checks
from .beam.geometry import ElementGeometry, element_geometry
from .beam.section import Section
from .mesh.dofs import BEAM_DOFNAMES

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
        Label used in messages and output files (unique within a model).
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
    :func:`skfem_reissner.beam.geometry.element_geometry`), so the unloaded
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
        from .beam.frames import node_frames
        from .mesh.meshes import validate_line_mesh

        self.name = _checks.name_or_none("Beam: name", name)
        where = f"Beam {name!r}" if name else "Beam"
        validate_line_mesh(mesh)
        if not isinstance(section, Section):
            raise _checks.InputTypeError(
                f"{where}: section must be a Section, got {type(section).__name__}")
        self.mesh = mesh
        self.section = section
        self.strain_basis = _checks.choice(f"{where}: strain_basis", strain_basis,
                                           ("material", "global"))
        if frames is None:
            frames = node_frames(mesh, reference=reference, twist=twist)
            _warn_chord_only(mesh, where)
        elif reference is not None or twist is not None:
            raise _checks.InputError(
                f"{where}: give either frames or reference/twist (they would be ignored)")
        frames = _checks.real_array(f"{where}: frames", frames, finite=False, allow_nan=True)
        if frames.shape != (4, mesh.p.shape[1]):
            raise _checks.InputError(
                f"{where}: frames must have shape (4, {mesh.p.shape[1]}), got {frames.shape}"
            )
        norms = np.linalg.norm(frames, axis=0)
        bad = np.flatnonzero(~np.isfinite(norms) | (np.abs(norms - 1.0) > 1e-8))
        if bad.size:
            raise _checks.InputError(
                f"{where}: frame of node {bad[0]} is not a unit quaternion")
        self.frames = frames / norms
        t = mesh.t
        p = mesh.p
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

    def label(self) -> str:
        """``beam 'name'``, or ``beam`` for a beam without a name (for messages)."""
        return f"beam {self.name!r}" if self.name else "beam"

    def node(self, where: Where) -> int:
        """Node index of a boundary name (``"start"``, ``"end"``) or an index.

        Integer indices count from 0; negative ones count from the end, as in
        Python (``-1`` is the last node, the same as ``"end"`` on a mesh from
        :mod:`skfem_reissner.mesh.meshes`). Bools, floats and strings of digits
        are refused.

        Raises
        ------
        TypeError
            If ``where`` is neither a string nor an integer (the error is also
            a ValueError).
        IndexError
            If the index is out of range (also a ValueError).
        ValueError
            For an unknown boundary name.

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
        >>> beam.node("end"), beam.node(-1), beam.node(2)
        (4, 4, 2)
        """
        return self._node(where, self.label())

    def _node(self, where: Where, context: str) -> int:
        if isinstance(where, str):
            bnd = self.mesh.boundaries or {}
            if where in bnd:
                facets = np.asarray(bnd[where])
                nodes = np.unique(self.mesh.facets[0, facets])
                if nodes.size != 1:
                    raise _checks.InputError(
                        f"{context}: boundary {where!r} has {nodes.size} nodes; give a node index"
                    )
                return int(nodes[0])
            if where == "start":
                return 0
            if where == "end":
                return self.nnodes - 1
            raise _checks.InputError(
                f"{context}: unknown boundary {where!r}; known: "
                f"{sorted(set(bnd) | {'start', 'end'})} or a node index"
            )
        try:
            return _checks.index("node", where, self.nnodes)
        except _checks.InputError as err:
            raise type(err)(f"{context} {err}".replace(" items (", " nodes (")) from None

    def element_dofs(self) -> np.ndarray:
        """Local dof numbers of each element, (nelems, 12), numbered by skfem
        (made once per mesh; a copy is returned)."""
        kept = getattr(self, "_element_dofs", None)
        if kept is None or kept[0] is not self.mesh:
            from skfem import Dofs

            from .mesh.dofs import ElementLineBeamP1

            dofs = Dofs(self.mesh, ElementLineBeamP1())
            kept = (self.mesh, np.asarray(dofs.element_dofs.T, dtype=np.int64))
            self._element_dofs = kept
        return kept[1].copy()


def _warn_chord_only(mesh: MeshLine1, where: str) -> None:
    """Warn when the default frames of a mesh have only its chords to go by.

    The node estimate of the tangents (:func:`skfem_reissner.node_tangents`)
    takes a curve from every three neighbouring nodes, so on a mesh of three
    or more nodes an element gets only its chord as a tangent at both ends
    only where its neighbours are in line with it (a straight stretch, where
    the chord is right). A mesh of two nodes has no third node: its one
    element is straight, whatever the curve it stands for. Without a
    carried curve (:func:`skfem_reissner.mesh.meshes.curve_geometry`: read from
    a file, built as a ``MeshLine1``, or points moved after generation) that
    is the one case in which a curved piece silently becomes its chord.
    """
    import warnings

    from .mesh.meshes import curve_geometry

    if mesh.p.shape[1] != 2 or curve_geometry(mesh) is not None:
        return
    warnings.warn(
        f"{where}: element 0 has only its chord for a tangent at both ends: a two-node mesh "
        "without a carried curve (read from a file, built as MeshLine1, or with moved points) "
        "gives a straight element of the chord's length; if the piece is curved, build it with "
        "arc_mesh, helix_mesh or path_mesh (one element is then exact), pass frames=..., or "
        "give it more nodes", UserWarning, stacklevel=3)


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
    return _checks.vector(what, value, 3)


def _check_law(law, where: str) -> None:
    """A traction law has ``traction``, ``initial_history`` and ``updated_history``."""
    missing = [m for m in ("traction", "initial_history", "updated_history")
               if not callable(getattr(law, m, None))]
    if missing or isinstance(law, type):
        raise _checks.InputTypeError(
            f"{where}: law must be a traction law (e.g. skfem_reissner.interface.laws.Linear(k)), an "
            "object with traction(gap, history), initial_history(n) and "
            f"updated_history(gap, history); got {law!r} ({type(law).__name__}"
            + (", a class: create an instance" if isinstance(law, type) else
               f", no {', '.join(missing)}") + ")")


class Model:
    """Beams with their supports and loads.

    Every method checks its arguments when it is called and raises a
    ValueError (a TypeError as well for a wrong type, an IndexError as well
    for a node or element out of range) whose message names the method, the
    beam, the node and the parameter. Node indices may be negative (counted
    from the end, as in Python); dofs held by a support cannot also be
    prescribed, nor prescribed twice.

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
        if isinstance(beams, Beam):
            raise _checks.InputTypeError(
                "Model: beams must be a sequence of Beam, got a single Beam (write Model([beam]))")
        if isinstance(beams, (str, bytes)) or not hasattr(beams, "__iter__"):
            raise _checks.InputTypeError(
                f"Model: beams must be a sequence of Beam, got {type(beams).__name__}")
        beams = list(beams)
        if not beams:
            raise _checks.InputError("Model: a model needs at least one beam, got none")
        for i, b in enumerate(beams):
            if not isinstance(b, Beam):
                raise _checks.InputTypeError(
                    f"Model: beams[{i}] must be a Beam, got {type(b).__name__}")
        seen: dict[int, int] = {}
        names: dict[str, int] = {}
        for i, b in enumerate(beams):
            if id(b) in seen:
                raise _checks.InputError(
                    f"Model: the same {b.label()} is listed twice (beams[{seen[id(b)]}] and "
                    f"beams[{i}])")
            seen[id(b)] = i
            if b.name is not None:
                if b.name in names:
                    raise _checks.InputError(
                        f"Model: two beams are named {b.name!r} (beams[{names[b.name]}] and "
                        f"beams[{i}]); names label messages and output files")
                names[b.name] = i
        self.beams = beams
        self._index_beams()
        self.supports: list[_Support] = []
        self.point_loads: list[_PointLoad] = []
        self.distributed_loads: list[_DistributedLoad] = []
        self.form_loads: list = []
        self.interfaces: list = []

    def _index_beams(self) -> None:
        """Node and element offsets of the beams (keyed by the beam objects)."""
        beams = self.beams
        offsets = np.cumsum([0] + [b.nnodes for b in beams])
        self._node_offset = {id(b): int(o) for b, o in zip(beams, offsets)}
        eoffsets = np.cumsum([0] + [b.nelems for b in beams])
        self._elem_offset = {id(b): int(o) for b, o in zip(beams, eoffsets)}
        self.nnodes = int(offsets[-1])
        self.nelems = int(eoffsets[-1])

    def __setstate__(self, state: dict) -> None:
        # the offsets are keyed by the beams' identities, which a copy or an
        # unpickled model does not share: index the beams again
        self.__dict__.update(state)
        self.__dict__.setdefault("form_loads", [])  # models pickled before Model.load
        self._index_beams()

    # -- numbering -------------------------------------------------------
    @property
    def ndofs(self) -> int:
        """Number of global dofs (6 per node)."""
        return 6 * self.nnodes

    def _label(self, beam: Beam) -> str:
        if beam.name:
            return beam.label()
        return f"beam {self.beams.index(beam)}" if id(beam) in self._node_offset else "beam"

    def _check(self, beam: Beam, method: str = "Model", what: str = "beam") -> None:
        if not isinstance(beam, Beam):
            raise _checks.InputTypeError(
                f"{method}: {what} must be a Beam of this model, got {beam!r} "
                f"({type(beam).__name__})")
        if id(beam) not in self._node_offset:
            raise _checks.InputError(
                f"{method}: {'' if what == 'beam' else what + ', '}{beam.label()} is not "
                "part of this model (Model(beams) "
                "lists its beams)")

    def _node(self, beam: Beam, where: Where, method: str) -> int:
        self._check(beam, method)
        return beam._node(where, f"{method}: {self._label(beam)}")

    def global_node(self, beam: Beam, where: Where) -> int:
        """Global node index of a beam node."""
        node = self._node(beam, where, "Model.global_node")
        return self._node_offset[id(beam)] + node

    def node_slice(self, beam: Beam) -> slice:
        """Global node indices of a beam, as a slice."""
        self._check(beam, "Model.node_slice")
        o = self._node_offset[id(beam)]
        return slice(o, o + beam.nnodes)

    def element_slice(self, beam: Beam) -> slice:
        """Global element indices of a beam, as a slice."""
        self._check(beam, "Model.element_slice")
        o = self._elem_offset[id(beam)]
        return slice(o, o + beam.nelems)

    def element_dofs(self) -> np.ndarray:
        """Global dofs of every element, (nelems, 12): node a then node b."""
        return np.concatenate(
            [b.element_dofs() + 6 * self._node_offset[id(b)] for b in self.beams]
        )

    # -- supports --------------------------------------------------------
    @staticmethod
    def _components(dofs, method: str = "Model.fix") -> tuple[int, ...]:
        if isinstance(dofs, str):
            dofs = [dofs]
        if not isinstance(dofs, Sequence) and not isinstance(dofs, np.ndarray):
            raise _checks.InputTypeError(
                f"{method}: dofs must be a dof name or a sequence of names from {DOF_NAMES} "
                f"(or indices 0..5), got {dofs!r}")
        out = []
        for d in dofs:
            if isinstance(d, str):
                if d not in DOF_NAMES:
                    raise _checks.InputError(
                        f"{method}: unknown dof {d!r}; use one of {DOF_NAMES}")
                out.append(DOF_NAMES.index(d))
            else:
                out.append(_checks.integer(f"{method}: dof index", d, minimum=0, maximum=5))
        if not out:
            raise _checks.InputError(f"{method}: no dofs given")
        return tuple(sorted(set(out)))

    def _add_support(self, sup: _Support, method: str) -> None:
        """Refuse a dof that is prescribed twice, or held and prescribed."""
        prescribed = sup.displacement is not None or sup.rotation is not None
        for old in self.supports:
            if old.beam is not sup.beam or old.node != sup.node:
                continue
            both = sorted(set(old.components) & set(sup.components))
            old_prescribed = old.displacement is not None or old.rotation is not None
            if both and (prescribed or old_prescribed):
                what = ("prescribed twice" if prescribed and old_prescribed else
                        "both held (clamp/pin/fix) and prescribed")
                raise _checks.InputError(
                    f"{method}: {self._label(sup.beam)} node {sup.node}: dofs "
                    f"{[DOF_NAMES[c] for c in both]} would be {what}; give each dof of a "
                    "node one support")
        self.supports.append(sup)

    def fix(self, beam: Beam, where=None, dofs=None) -> None:
        """Hold single dofs of a node at their initial value.

        Two forms: ``fix(beam, where, dofs)`` with a node and dof names, or
        ``fix(beam, dofs)`` with scikit-fem dofs of the beam's basis
        (:func:`skfem_reissner.beam_basis` ``(beam.mesh)``): a
        :class:`skfem.assembly.DofsView` such as ``basis.get_dofs("start")``,
        ``basis.get_dofs("end").nodal["theta^3"]``, or a sequence of
        beam-basis indices ``6 * node + k``.

        Parameters
        ----------
        beam : Beam
        where : str, int, DofsView or sequence of int
            Boundary name or node index (negative: from the end), with
            ``dofs``; or, alone, the scikit-fem dofs to hold.
        dofs : str or sequence of str
            Dof names from ``r^1 r^2 r^3 theta^1 theta^2 theta^3`` (or their
            indices 0..5); a fixed ``theta^i`` keeps the spin component i
            (global basis) zero.

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
        >>> model = sr.Model([beam])
        >>> basis = sr.beam_basis(beam.mesh)
        >>> model.fix(beam, basis.get_dofs("start"))  # clamped
        >>> model.fix(beam, basis.get_dofs("end").nodal["r^2"])
        >>> [(s.node, s.components) for s in model.supports]
        [(0, (0, 1, 2, 3, 4, 5)), (2, (1,))]
        """
        method = "Model.fix"
        if dofs is None and where is not None and not isinstance(where, str):
            for node, comps in self._basis_dofs(beam, where, method).items():
                self._add_support(_Support(beam, node, tuple(sorted(comps))), method)
            return
        if where is None or dofs is None:
            raise _checks.InputError(
                f"{method}: give a node and its dofs, fix(beam, where, dofs), or scikit-fem dofs "
                "of the beam's basis, fix(beam, basis.get_dofs(...))")
        self._fix(beam, where, dofs, method)

    def _basis_dofs(self, beam: Beam, dofs, method: str) -> dict[int, list[int]]:
        """Nodes and components (in the order given) of scikit-fem dofs of a beam's basis."""
        from skfem.assembly import DofsView

        from .mesh.dofs import ElementLineBeamP1

        self._check(beam, method)
        here = f"{method}: {self._label(beam)}:"
        if isinstance(dofs, DofsView):
            numbering = dofs.obj
            if not isinstance(numbering.element, ElementLineBeamP1):
                raise _checks.InputError(
                    f"{here} the dofs are numbered for {type(numbering.element).__name__}, not the "
                    "beam's 6-dof element; take them from skfem_reissner.beam_basis(beam.mesh)")
            mesh = numbering.topo
            if mesh is not beam.mesh and not (
                    mesh.p.shape == beam.mesh.p.shape and np.array_equal(mesh.p, beam.mesh.p)
                    and np.array_equal(mesh.t, beam.mesh.t)):
                raise _checks.InputError(
                    f"{here} the dofs belong to the basis of another mesh; take them from "
                    "skfem_reissner.beam_basis(beam.mesh)")
            index = np.asarray(dofs.flatten())
        elif isinstance(dofs, (bool, np.bool_)) or _checks.is_real(dofs):
            raise _checks.InputTypeError(
                f"{here} a single number {dofs!r} is neither a node with dofs nor a sequence of "
                f"beam-basis dof indices; write [{dofs!r}] for the dof with that index")
        else:
            if not isinstance(dofs, (Sequence, np.ndarray)) or isinstance(dofs, bytes):
                raise _checks.InputTypeError(
                    f"{here} dofs must be a skfem DofsView or a sequence of beam-basis dof "
                    f"indices, got {dofs!r}")
            index = np.asarray(dofs)
            if index.size == 0:
                raise _checks.InputError(f"{here} no dofs given")
            if index.dtype == object or index.dtype.kind not in "iu":
                bad = next((v for v in np.ravel(np.asarray(dofs, dtype=object))
                            if isinstance(v, (bool, np.bool_)) or not isinstance(
                                v, (int, np.integer))), None)
                raise _checks.InputTypeError(
                    f"{here} beam-basis dof indices must be integers, got {bad!r}")
            if index.ndim != 1:
                raise _checks.InputError(
                    f"{here} beam-basis dof indices must be a 1-D sequence, got shape "
                    f"{index.shape}")
        index = index.astype(np.int64).reshape(-1)
        if index.size == 0:
            raise _checks.InputError(f"{here} no dofs given")
        n = 6 * beam.nnodes
        bad = index[(index < 0) | (index >= n)]
        if bad.size:
            raise _checks.InputIndexError(
                f"{here} dof index {int(bad[0])} not in 0..{n - 1} (the beam-basis dofs "
                f"6 * node + k of its {beam.nnodes} nodes)")
        values, counts = np.unique(index, return_counts=True)
        if np.any(counts > 1):
            raise _checks.InputError(f"{here} dof index {int(values[counts > 1][0])} is given twice")
        out: dict[int, list[int]] = {}
        for i in index.tolist():
            out.setdefault(i // 6, []).append(i % 6)
        return out

    def _fix(self, beam, where, dofs, method) -> None:
        node = self._node(beam, where, method)
        self._add_support(_Support(beam, node, self._components(dofs, method)), method)

    def clamp(self, beam: Beam, where: Where) -> None:
        """Hold position and rotation of a node."""
        self._fix(beam, where, DOF_NAMES, "Model.clamp")

    def pin(self, beam: Beam, where: Where) -> None:
        """Hold the position of a node; the rotation stays free."""
        self._fix(beam, where, DOF_NAMES[:3], "Model.pin")

    def prescribe(
        self,
        beam: Beam,
        where,
        displacement=None,
        rotation=None,
        *,
        values=None,
    ) -> None:
        """Prescribe a displacement and/or rotation, scaled by the load factor.

        Two forms: ``prescribe(beam, where, displacement, rotation)`` for a
        node, or ``prescribe(beam, dofs, values)`` with scikit-fem dofs of the
        beam's basis (as in :meth:`fix`) and their values at load factor 1:
        the displacement components of ``r^i`` dofs and the rotation vector
        components of ``theta^i`` dofs. A rotation is prescribed as a whole
        rotation vector, so the dofs hold either all three or none of the
        ``theta^i`` of a node.

        Parameters
        ----------
        where : str, int, DofsView or sequence of int
            Boundary name or node index; or the scikit-fem dofs.
        displacement : sequence of 3 floats or None, optional
            Global displacement at load factor 1; a ``None`` or ``nan``
            component is left free. With scikit-fem dofs: their values (if
            ``values`` is not given).
        rotation : sequence of 3 floats, optional
            Rotation vector (global basis) at load factor 1, applied on top of
            the initial frame: ``q = exp(lambda * rotation / 2) o q0``.
        values : float or sequence of float, optional
            With scikit-fem dofs: one value for all of them or one per dof, in
            the order of the indices (of ``DofsView.flatten()``).

        Raises
        ------
        ValueError
            For a bad vector, or a dof of the node that is already held or
            prescribed.

        Examples
        --------
        >>> import skfem_reissner as sr
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
        >>> model = sr.Model([beam])
        >>> basis = sr.beam_basis(beam.mesh)
        >>> model.prescribe(beam, basis.get_dofs("end").nodal["r^2"], 0.1)
        >>> model.supports[0].node, model.supports[0].displacement.tolist()
        (2, [nan, 0.1, nan])
        """
        method = "Model.prescribe"
        from skfem.assembly import DofsView

        if isinstance(where, (DofsView, Sequence, np.ndarray)) and not isinstance(
                where, (str, bytes)) and np.ndim(where) > 0:
            self._prescribe_basis_dofs(beam, where, displacement, rotation, values, method)
            return
        if values is not None:
            raise _checks.InputError(
                f"{method}: values go with scikit-fem dofs, prescribe(beam, dofs, values); for a "
                "node give displacement and/or rotation")
        node = self._node(beam, where, method)
        here = f"{method}: {self._label(beam)} node {node}:"
        comps: list[int] = []
        disp = None
        rotv = None
        if displacement is not None:
            disp = _checks.vector(f"{here} displacement", displacement, 3, allow_none=True)
            comps += [i for i in range(3) if np.isfinite(disp[i])]
        if rotation is not None:
            rotv = _checks.vector(f"{here} rotation", rotation, 3)
            comps += [3, 4, 5]
        if not comps:
            raise _checks.InputError(f"{here} prescribe needs a displacement or a rotation")
        self._add_support(_Support(beam, node, tuple(comps), disp, rotv), method)

    def _prescribe_basis_dofs(self, beam, dofs, displacement, rotation, values, method) -> None:
        here = f"{method}: {self._label(beam)}:"
        if rotation is not None or (values is not None and displacement is not None):
            raise _checks.InputError(
                f"{here} with scikit-fem dofs give their values only: prescribe(beam, dofs, "
                "values)")
        values = displacement if values is None else values
        nodes = self._basis_dofs(beam, dofs, method)
        count = sum(len(c) for c in nodes.values())
        if values is None:
            raise _checks.InputError(f"{here} no values given for the {count} dofs")
        if _checks.is_real(values):
            vals = np.full(count, _checks.real(f"{here} values", values))
        else:
            vals = _checks.real_array(f"{here} values", values)
            if vals.shape != (count,):
                raise _checks.InputError(
                    f"{here} values must be one number or {count} (one per dof), got shape "
                    f"{vals.shape}")
        supports = []
        k = 0
        for node, comps in nodes.items():
            disp = np.full(3, np.nan)
            rotv = np.full(3, np.nan)
            for c in comps:
                (disp if c < 3 else rotv)[c % 3] = vals[k]
                k += 1
            given = [c for c in range(3, 6) if c in comps]
            if given and len(given) != 3:
                missing = [DOF_NAMES[c] for c in range(3, 6) if c not in comps]
                raise _checks.InputError(
                    f"{here} node {node}: a rotation is prescribed as a whole rotation vector; the "
                    f"dofs give {[DOF_NAMES[c] for c in given]} but not {missing} (dofs "
                    f"{[6 * node + c for c in range(3, 6)]} together)")
            shown = sorted(comps)
            supports.append(_Support(
                beam, node, tuple(shown),
                disp if np.any(np.isfinite(disp)) else None, rotv if given else None))
        for sup in supports:
            self._add_support(sup, method)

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
        method = "Model.force"
        node = self._node(beam, where, method)
        here = f"{method}: {self._label(beam)} node {node}:"
        f = _vector3(vector, f"{here} force")
        fol = _checks.boolean(f"{here} follower", follower)
        self.point_loads.append(_PointLoad(beam, node, f, np.zeros(3), fol))

    def moment(self, beam: Beam, where: Where, vector) -> None:
        """Dead point moment (global basis) at a node, scaled by the load factor."""
        method = "Model.moment"
        node = self._node(beam, where, method)
        m = _vector3(vector, f"{method}: {self._label(beam)} node {node}: moment")
        self.point_loads.append(_PointLoad(beam, node, np.zeros(3), m))

    def distributed_force(self, beam: Beam, vector, elements=None) -> None:
        """Dead distributed force per unit reference length (global basis).

        ``elements`` selects elements (indices, negative ones from the end,
        or a boolean mask of length ``beam.nelems``); default all.
        """
        self._check(beam, "Model.distributed_force")
        f = _vector3(vector, f"Model.distributed_force: {self._label(beam)}: force")
        self._distributed(beam, f, np.zeros(3), elements, "Model.distributed_force")

    def distributed_moment(self, beam: Beam, vector, elements=None) -> None:
        """Dead distributed moment per unit reference length (global basis)."""
        self._check(beam, "Model.distributed_moment")
        m = _vector3(vector, f"Model.distributed_moment: {self._label(beam)}: moment")
        self._distributed(beam, np.zeros(3), m, elements, "Model.distributed_moment")

    def _distributed(self, beam, f, m, elements, method="Model.distributed_force") -> None:
        here = f"{method}: {self._label(beam)}:"
        if elements is None:
            idx = np.arange(beam.nelems)
        else:
            if isinstance(elements, (str, bytes)) or _checks.is_real(elements) or isinstance(
                    elements, (bool, np.bool_)):
                raise _checks.InputTypeError(
                    f"{here} elements must be a sequence of element indices or a boolean "
                    f"mask, got {elements!r}")
            e = np.asarray(elements)
            if e.dtype == bool:
                if e.shape != (beam.nelems,):
                    raise _checks.InputError(
                        f"{here} a boolean elements mask must have shape ({beam.nelems},), "
                        f"got {e.shape}")
                idx = np.flatnonzero(e)
            else:
                if e.ndim != 1:
                    raise _checks.InputError(
                        f"{here} elements must be a 1-D sequence of indices, got shape {e.shape}")
                idx = np.array([_checks.index("element", v, beam.nelems)
                                for v in e.tolist()], dtype=np.int64)
                idx = idx.reshape(-1)
                values, counts = np.unique(idx, return_counts=True)
                if np.any(counts > 1):
                    raise _checks.InputError(
                        f"{here} element {values[counts > 1][0]} is listed twice (the load "
                        "would act twice)")
            if idx.size == 0:
                raise _checks.InputError(f"{here} elements selects no element")
        self.distributed_loads.append(_DistributedLoad(beam, f, m, idx))

    def load(self, beam: Beam, form, tangent=None, *, scaled: bool = True) -> None:
        """A scikit-fem form on the beam's basis as a load.

        ``form`` is a :class:`skfem.LinearForm` on
        :func:`skfem_reissner.beam_basis` ``(beam.mesh)``: the virtual work of
        the load, ``v[:3]`` the virtual displacement and ``v[3:]`` the
        virtual spin (global basis), integrated over the element chords.
        Without ``tangent`` it is a dead load, assembled on the initial
        configuration and scaled by the load factor. With ``tangent`` (a
        :class:`skfem.BilinearForm`, the derivative of the load in the
        direction of the trial function: ``u[:3]`` positions, ``u[3:]`` spin)
        the load follows the configuration: both forms are assembled at every
        Newton iteration with ``w["x"]`` the current positions, ``w["u"]``
        the displacements and rotation vectors and ``w["t"]`` the unit chord
        of the initial element (see :mod:`skfem_reissner.beam.form_loads`).

        Parameters
        ----------
        beam : Beam
        form : skfem.LinearForm
        tangent : skfem.BilinearForm, optional
        scaled : bool
            Scale the load by the load factor (default); ``False`` (only with
            a tangent) lets it act in full at every load factor, as a
            foundation does.

        Raises
        ------
        ValueError
            For a form that is not a LinearForm (tangent: BilinearForm), or
            one that fails or gives a wrong shape on the beam's basis (tried
            on the initial configuration now).

        Examples
        --------
        >>> import numpy as np, skfem_reissner as sr
        >>> from skfem import LinearForm
        >>> section = sr.Section(1e6, 1e6, 1e6, 1, 1, 1)  # EI = 1, stiff in shear
        >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [2, 0, 0], 8), section)
        >>> model = sr.Model([beam])
        >>> model.clamp(beam, "start")
        >>> model.load(beam, LinearForm(lambda v, w: 1e-3 * v[1]))  # 1e-3 per length along y
        >>> tip = sr.solve(model).displacements(beam)[1, -1]
        >>> bool(np.isclose(tip, 1e-3 * 2**4 / 8, rtol=1e-4))  # q L^4 / (8 EI)
        True
        """
        from .beam.form_loads import CompiledFormLoad, FormLoad, check_forms

        method = "Model.load"
        self._check(beam, method)
        here = f"{method}: {self._label(beam)}:"
        scaled = check_forms(form, tangent, scaled, here)
        load = FormLoad(beam, form, tangent, scaled)
        # try the forms on the initial configuration: errors now, not in the solver
        from .solvers.state import State

        initial = State(np.asarray(beam.mesh.p, dtype=float), beam.frames,
                        *(np.zeros((3, beam.nelems)) for _ in range(4)))
        probe = CompiledFormLoad(load, self._label(beam), 0, initial)
        probe.vector(initial)
        if tangent is not None:
            probe.matrices(initial)
        self.form_loads.append(load)

    # -- contact ----------------------------------------------------------
    def _contact_args(self, method, beam, law, region, order, name):
        from .interface.interfaces import Region

        _check_law(law, method)
        order = _checks.integer(f"{method}: order", order, minimum=1, maximum=8)
        name = _checks.name_or_none(f"{method}: name", name)
        region = Region.coerce(region, f"{method}: region")
        if region is not None:
            region.check(beam, f"{method}: region")
        return order, name, region

    def foundation(self, beam: Beam, law, region=None, offset=None, order: int = 2,
                   name: str | None = None) -> int:
        """Elastic foundation under a beam: each point is tied to its initial position.

        Parameters
        ----------
        beam : Beam
        law : traction law
            e.g. :class:`skfem_reissner.interface.laws.Linear`; the gap is
            ``p0 - p`` (minus the displacement of the point) in the global
            basis.
        region : Region, str, (start, end) or list of intervals, optional
            Where the foundation acts (default: everywhere); see
            :class:`skfem_reissner.interface.interfaces.Region`.
        offset : 2 or 3 values, optional
            Section offset of the points (material basis, e.g. the bottom
            face ``(0, 0, -h/2)``); default the centroid.
        order : int
            Gauss points per element, 1 to 8. The points move with the ends
            of their element (the linear interpolation of the element's two
            end points, see :mod:`skfem_reissner.interface.interfaces`), so the default
            2 integrates a linear law exactly; 1 leaves a displacement that
            alternates from node to node unresisted by the law.

        Returns
        -------
        int
            Index of the interface in ``result.interface(index)``.
        """
        from .interface.interfaces import InterfaceSpec, _offset

        method = "Model.foundation"
        self._check(beam, method)
        order, name, region = self._contact_args(method, beam, law, region, order, name)
        self.interfaces.append(InterfaceSpec(
            beam, None, law, _offset(offset, f"{method}: offset"), np.zeros(3), region,
            "global", None, order, name))
        return len(self.interfaces) - 1

    def interface(self, beam_a: Beam, beam_b: Beam, law, offset_a=None, offset_b=None,
                  region=None, frame: str = "global", cutoff: float | None = None,
                  order: int = 2, name: str | None = None) -> int:
        """Bond between two layers.

        Integration points on ``beam_a`` inside ``region`` are paired with the
        closest material point of ``beam_b`` (at ``offset_b``) in the initial
        configuration; points whose partner is farther than ``cutoff`` are not
        part of the interface. Default cutoff: the larger element length of
        the two beams plus the smallest initial distance found; layers whose
        points are nowhere closer than that element length (e.g. layers far
        apart, or offsets that do not put the bonded faces together) need an
        explicit ``cutoff`` and are refused without one.

        Parameters
        ----------
        beam_a, beam_b : Beam
            Two different beams of the model.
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
            Largest initial distance of a bonded pair (positive).
        order : int
            Gauss points per element of layer A, 1 to 8. The points on both
            layers move with the ends of their elements (the linear
            interpolation of the elements' end face points, which keeps a
            stiff bond from locking, see :mod:`skfem_reissner.interface.interfaces`),
            so the default 2 integrates a linear law exactly; 1 leaves a gap
            that alternates from node to node unresisted by the law.

        Returns
        -------
        int
            Index of the interface in ``result.interface(index)``.
        """
        from .interface.interfaces import InterfaceSpec, _offset

        method = "Model.interface"
        self._check(beam_a, method, "beam_a")
        self._check(beam_b, method, "beam_b")
        if beam_a is beam_b:
            raise _checks.InputError(
                f"{method}: beam_a and beam_b are the same {self._label(beam_a)}; an interface "
                "joins two different beams (use foundation for a single one)")
        frame = _checks.choice(f"{method}: frame", frame, ("global", "interface"))
        if cutoff is not None:
            cutoff = _checks.real(f"{method}: cutoff", cutoff, positive=True)
        order, name, region = self._contact_args(method, beam_a, law, region, order, name)
        self.interfaces.append(InterfaceSpec(
            beam_a, beam_b, law, _offset(offset_a, f"{method}: offset_a"),
            _offset(offset_b, f"{method}: offset_b"), region, frame, cutoff, order, name))
        return len(self.interfaces) - 1
