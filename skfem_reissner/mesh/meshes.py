"""Line meshes embedded in 3-D space.

Every function here returns a plain :class:`skfem.MeshLine1` whose point
array has shape ``(3, nnodes)`` and whose elements form a chain: element
``e`` joins node ``e`` to node ``e + 1``, so the chain runs from node 0 to
node ``nnodes - 1``.  The two ends are named boundaries ``"start"`` (node 0)
and ``"end"`` (the last node).  They are stored as facet index arrays, not
found by coordinates, so they stay distinct even when the first and the last
node coincide (a closed ring).

The generators (:func:`line_mesh`, :func:`arc_mesh`, :func:`helix_mesh`,
and the piecewise :func:`path_mesh`)
also carry the exact unit tangents of the curve at the nodes and its natural
reference direction for the cross-section (the plane normal of an arc, the
axis of a helix) as a :class:`CurveGeometry` (see :func:`curve_geometry`);
:func:`skfem_reissner.node_tangents` and the default frames use them, so a
:class:`skfem_reissner.Beam` on one element per arc or helix reproduces the
curve, its length and its initial curvature and twist exactly. Meshes read
from files, built by :func:`polyline_mesh` (of more than two points) or
changed afterwards (any point moved) carry none: their tangents are
estimated from the nodes.

Note that ``skfem.Basis(mesh, element)`` without a mapping treats a line mesh
as 1-D and ignores the y and z coordinates; integrate with
:func:`skfem_reissner.mesh.mapping.line_basis` instead.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from skfem import MeshLine1

from .. import _checks

__all__ = [
    "CurveGeometry",
    "arc_mesh",
    "chain_nodes",
    "curve_geometry",
    "element_lengths",
    "helix_mesh",
    "line_mesh",
    "mesh_length",
    "path_mesh",
    "polyline_mesh",
    "validate_line_mesh",
    "with_end_boundaries",
]

#: Relative length below which an element counts as degenerate.
ZERO_LENGTH_RTOL = 1e-12

#: Sine of the angle between consecutive elements below which an element
#: running back along the previous one counts as a fold.
FOLD_RTOL = 1e-8


def _vector(value: ArrayLike, name: str, *, nonzero: bool = False) -> NDArray[np.float64]:
    """Return ``value`` as a finite float vector of shape (3,)."""
    v = _checks.real_array(name, value, finite=False, allow_nan=True)
    if v.shape != (3,):
        raise _checks.InputError(f"{name} must have shape (3,), got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise _checks.InputError(f"{name} must be finite, got {v.tolist()}")
    if nonzero and not np.linalg.norm(v) > 0.0:
        raise _checks.InputError(f"{name} must be a non-zero vector")
    return v


def _positive(value: float, name: str) -> float:
    return _checks.real(name, value, positive=True)


def _nelems(value: int, name: str = "nelems") -> int:
    return _checks.integer(name, value, minimum=1)


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def _in_plane_unit(
    v: NDArray[np.float64], normal: NDArray[np.float64], vname: str, nname: str
) -> NDArray[np.float64]:
    """Unit component of ``v`` normal to the unit vector ``normal``."""
    vu = _unit(v)
    w = vu - np.dot(vu, normal) * normal
    if np.linalg.norm(w) <= 1e-8:
        raise _checks.InputError(f"{vname} must not be parallel to {nname}")
    return _unit(w)


def chain_nodes(mesh: MeshLine1) -> NDArray[np.int64]:
    """Node indices in the order of the chain, from start to end.

    Parameters
    ----------
    mesh
        A line mesh whose elements form a chain (see
        :func:`validate_line_mesh`).

    Returns
    -------
    numpy.ndarray
        Integer array of length ``nelements + 1``: ``t[0, 0]`` followed by the
        second node of every element.

    Examples
    --------
    >>> chain_nodes(line_mesh((0, 0, 0), (1, 0, 0), 3))
    array([0, 1, 2, 3])
    """
    t = np.asarray(mesh.t)
    return np.concatenate(([t[0, 0]], t[1])).astype(np.int64)


def with_end_boundaries(mesh: MeshLine1) -> MeshLine1:
    """Return a copy of ``mesh`` with the boundaries ``"start"`` and ``"end"``.

    The boundaries are the facets of the first and the last node of the chain,
    given as index arrays, so they are correct even if the two nodes have the
    same coordinates.  Other named boundaries are kept.

    Parameters
    ----------
    mesh
        A chain line mesh.

    Returns
    -------
    skfem.MeshLine1
        The mesh with ``mesh.boundaries["start"]`` and ``mesh.boundaries["end"]``.

    Examples
    --------
    >>> m = with_end_boundaries(line_mesh((0, 0, 0), (0, 0, 2), 4))
    >>> m.facets[0, m.boundaries["start"]], m.facets[0, m.boundaries["end"]]
    (array([0], dtype=int32), array([4], dtype=int32))
    """
    nodes = chain_nodes(mesh)
    facet_nodes = mesh.facets[0]
    ends = {}
    for name, node in (("start", nodes[0]), ("end", nodes[-1])):
        ix = np.nonzero(facet_nodes == node)[0].astype(np.int32)
        if len(ix) != 1:  # pragma: no cover - every used node is a facet
            raise ValueError(f"node {node} is not a facet of the mesh")
        ends[name] = ix
    return mesh.with_boundaries(ends)


def validate_line_mesh(mesh: MeshLine1, chain: bool = True) -> None:
    """Check that ``mesh`` is a valid chain line mesh in 3-D.

    The checks are: points of shape ``(3, nnodes)``, finite coordinates,
    connectivity of shape ``(2, nelements)``, no element joining a node to
    itself, the elements forming a single chain that visits every node once
    (the second node of element ``e`` is the first node of element ``e + 1``)
    no element of length ``<= 1e-12`` times the mean element length and no
    fold: an element running back along the previous one (a turn of 180
    degrees, where the tangent is undefined).

    Parameters
    ----------
    mesh
        The mesh to check.
    chain
        If ``False``, skip the chain checks (for meshes holding several
        curves, e.g. for :class:`~skfem_reissner.mesh.mapping.MappingLine3D`).

    Raises
    ------
    TypeError
        If ``mesh`` is not a :class:`skfem.MeshLine1`.
    ValueError
        On the first failed check; the message names the offending node or
        element index.

    Examples
    --------
    >>> validate_line_mesh(line_mesh((0, 0, 0), (1, 1, 1), 2))
    >>> import numpy as np
    >>> from skfem import MeshLine1
    >>> bad = MeshLine1(np.array([[0., 1., 1.], [0., 0., 0.], [0., 0., 0.]]),
    ...                 np.array([[0, 1], [1, 2]]))
    >>> validate_line_mesh(bad)
    Traceback (most recent call last):
    ...
    ValueError: element 1 (nodes 1 -> 2) has zero length: duplicate consecutive nodes
    """
    if not isinstance(mesh, MeshLine1):
        raise TypeError(f"expected a skfem.MeshLine1, got {type(mesh).__name__}")
    p = np.asarray(mesh.p)
    t = np.asarray(mesh.t)
    if p.ndim != 2 or p.shape[0] != 3:
        raise ValueError(
            f"mesh points must have shape (3, nnodes), got {p.shape}; "
            "build the mesh with 3-D points"
        )
    bad = np.nonzero(~np.all(np.isfinite(p), axis=0))[0]
    if len(bad) > 0:
        raise ValueError(
            f"node {bad[0]} has a non-finite coordinate {p[:, bad[0]].tolist()}"
            + (f" ({len(bad)} such nodes)" if len(bad) > 1 else "")
        )
    if t.ndim != 2 or t.shape[0] != 2 or t.shape[1] < 1:
        raise ValueError(f"mesh connectivity must have shape (2, nelements >= 1), got {t.shape}")
    if t.min() < 0 or t.max() >= p.shape[1]:
        raise ValueError("mesh connectivity refers to nodes that do not exist")
    loops = np.nonzero(t[0] == t[1])[0]
    if len(loops) > 0:
        e = loops[0]
        raise ValueError(
            f"element {e} joins node {t[0, e]} to itself (duplicate consecutive nodes)"
        )
    broken = np.nonzero(t[1, :-1] != t[0, 1:])[0] if chain else []
    if len(broken) > 0:
        e = broken[0]
        raise ValueError(
            f"mesh elements do not form a chain: element {e} ends at node {t[1, e]} "
            f"but element {e + 1} starts at node {t[0, e + 1]}"
        )
    if chain:
        nodes = chain_nodes(mesh)
        if len(np.unique(nodes)) != len(nodes):
            values, counts = np.unique(nodes, return_counts=True)
            raise ValueError(
                f"mesh chain visits node {values[counts > 1][0]} more than once "
                "(closed or self-intersecting connectivity); use separate end nodes"
            )
    unused = np.setdiff1d(np.arange(p.shape[1]), t)
    if len(unused) > 0:
        raise ValueError(f"node {unused[0]} is not used by any element")
    lengths = np.linalg.norm(p[:, t[1]] - p[:, t[0]], axis=0)
    tiny = np.nonzero(lengths <= ZERO_LENGTH_RTOL * lengths.mean())[0]
    if len(tiny) > 0:
        e = tiny[0]
        raise ValueError(
            f"element {e} (nodes {t[0, e]} -> {t[1, e]}) has zero length: "
            "duplicate consecutive nodes"
        )
    if chain and t.shape[1] > 1:
        u = p[:, t[1, :-1]] - p[:, t[0, :-1]]
        w = p[:, t[1, 1:]] - p[:, t[0, 1:]]
        cross = np.linalg.norm(np.cross(u.T, w.T), axis=1)
        folds = np.nonzero((np.sum(u * w, axis=0) < 0.0)
                           & (cross <= FOLD_RTOL * lengths[:-1] * lengths[1:]))[0]
        if len(folds) > 0:
            e = folds[0]
            raise ValueError(
                f"the mesh folds back on itself at node {t[1, e]}: element {e + 1} runs back "
                f"along element {e} (a turn of 180 degrees, the tangent and the frame there "
                "are undefined)"
            )



class CurveGeometry:
    """The exact tangents of a generated curve at its nodes (and its frames).

    Attributes
    ----------
    points : ndarray, shape (3, nnodes)
        The node coordinates the tangents belong to (a copy).
    tangents : ndarray, shape (3, nnodes)
        Unit tangents, from ``"start"`` towards ``"end"``.
    reference : ndarray, shape (3,) or (3, nnodes), or None
        The curve's natural reference direction for ``G3`` (plane normal,
        helix axis), one for the whole curve or one per node (the ``G3`` of
        :func:`path_mesh`), or None for the default rule of
        :mod:`skfem_reissner.beam.frames`.
    """

    def __init__(self, points: NDArray[np.float64], tangents: NDArray[np.float64],
                 reference: NDArray[np.float64] | None) -> None:
        self.points = np.array(points, dtype=np.float64)
        self.tangents = tangents / np.linalg.norm(tangents, axis=0, keepdims=True)
        self.reference = None if reference is None else np.array(reference, dtype=np.float64)


def _carry(mesh: MeshLine1, tangents: NDArray[np.float64],
           reference: NDArray[np.float64] | None = None) -> MeshLine1:
    mesh.curve_geometry = CurveGeometry(mesh.p, tangents, reference)
    return mesh


def curve_geometry(mesh: MeshLine1) -> CurveGeometry | None:
    """The exact curve data a generated mesh carries, or None.

    None for meshes that carry none (read from files, :func:`polyline_mesh`)
    and for meshes whose points changed since they were generated.

    Examples
    --------
    >>> import numpy as np
    >>> m = arc_mesh(3.0, np.pi / 2, 1)
    >>> np.round(curve_geometry(m).tangents, 12) + 0.0
    array([[1., 0.],
           [0., 1.],
           [0., 0.]])
    >>> curve_geometry(polyline_mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]])) is None
    True
    """
    data = getattr(mesh, "curve_geometry", None)
    if not isinstance(data, CurveGeometry):
        return None
    p = np.asarray(mesh.p)
    if p.shape != data.points.shape or not np.array_equal(p, data.points):
        return None
    return data

def _chain_mesh(
    p: NDArray[np.float64], subdomains: Mapping[str, NDArray[np.integer]] | None = None
) -> MeshLine1:
    """Build, validate and tag the chain mesh through the columns of ``p``."""
    n = p.shape[1]
    t = np.vstack((np.arange(n - 1), np.arange(1, n))).astype(np.int32)
    mesh = MeshLine1(np.ascontiguousarray(p, dtype=np.float64), t)
    validate_line_mesh(mesh)
    mesh = with_end_boundaries(mesh)
    if subdomains:
        mesh = mesh.with_subdomains(
            {k: np.asarray(v, dtype=np.int32) for k, v in subdomains.items()}
        )
    return mesh


def line_mesh(start: ArrayLike, end: ArrayLike, nelems: int) -> MeshLine1:
    """Straight line from ``start`` to ``end`` split into equal elements.

    Parameters
    ----------
    start, end
        End points, each of shape (3,).  They must differ.
    nelems
        Number of elements, a positive integer.

    Returns
    -------
    skfem.MeshLine1
        Chain mesh with ``nelems + 1`` nodes and boundaries ``"start"``/``"end"``.

    Examples
    --------
    >>> m = line_mesh((0, 0, 0), (2, 0, 0), 4)
    >>> m.p.shape, float(mesh_length(m))
    ((3, 5), 2.0)
    """
    a = _vector(start, "start")
    b = _vector(end, "end")
    n = _nelems(nelems)
    if not np.linalg.norm(b - a) > 0.0:
        raise _checks.InputError(f"start and end must differ, got {a.tolist()} twice")
    s = np.linspace(0.0, 1.0, n + 1)
    p = a[:, None] + (b - a)[:, None] * s[None, :]
    p[:, -1] = b
    return _carry(_chain_mesh(p), np.repeat(((b - a) / np.linalg.norm(b - a))[:, None],
                                            n + 1, axis=1))


def arc_mesh(
    radius: float,
    angle: float,
    nelems: int,
    start: ArrayLike = (0.0, 0.0, 0.0),
    tangent: ArrayLike = (1.0, 0.0, 0.0),
    normal: ArrayLike = (0.0, 0.0, 1.0),
) -> MeshLine1:
    """Circular arc split into elements of equal opening angle.

    The arc lies in the plane through ``start`` normal to ``normal``.  It
    starts at ``start`` with unit tangent ``tangent`` and turns towards
    ``b = normal x tangent``; its centre is ``start + radius * b``.  Node ``i``
    is at ``centre + radius * (-cos(phi_i) * b + sin(phi_i) * tangent)`` with
    ``phi_i = angle * i / nelems``.  The default is an arc in the x-y plane,
    starting at the origin along +x and turning towards +y.

    Parameters
    ----------
    radius
        Radius, positive.
    angle
        Opening angle in radians, positive; angles of ``2 pi`` or more give a
        closed or overlapping ring whose end nodes are separate nodes.
    nelems
        Number of elements, a positive integer.
    start
        First node, shape (3,).
    tangent
        Direction of the arc at ``start``; its component normal to ``normal``
        is used.
    normal
        Normal of the plane of the arc.

    Returns
    -------
    skfem.MeshLine1
        Chain mesh with ``nelems + 1`` nodes and boundaries ``"start"``/``"end"``.

    Examples
    --------
    >>> import numpy as np
    >>> m = arc_mesh(2.0, np.pi / 2, 8)
    >>> np.round(m.p[:, -1], 12) + 0.0
    array([2., 2., 0.])
    """
    r = _positive(radius, "radius")
    phi_end = _positive(angle, "angle")
    n = _nelems(nelems)
    x0 = _vector(start, "start")
    nvec = _unit(_vector(normal, "normal", nonzero=True))
    tvec = _in_plane_unit(_vector(tangent, "tangent", nonzero=True), nvec, "tangent", "normal")
    bvec = np.cross(nvec, tvec)
    centre = x0 + r * bvec
    phi = phi_end * np.arange(n + 1) / n
    p = (
        centre[:, None]
        - r * np.cos(phi)[None, :] * bvec[:, None]
        + r * np.sin(phi)[None, :] * tvec[:, None]
    )
    p[:, 0] = x0
    tangents = np.sin(phi)[None, :] * bvec[:, None] + np.cos(phi)[None, :] * tvec[:, None]
    return _carry(_chain_mesh(p), tangents, nvec)


def helix_mesh(
    radius: float,
    pitch: float,
    turns: float,
    nelems: int,
    axis: ArrayLike = (0.0, 0.0, 1.0),
    center: ArrayLike = (0.0, 0.0, 0.0),
    radial: ArrayLike | None = None,
) -> MeshLine1:
    """Circular helix split into elements of equal parameter increment.

    With the unit axis ``a``, the unit radial direction ``e1`` (the component
    of ``radial`` normal to ``a``) and ``e2 = a x e1``, node ``i`` is at

    ``center + radius * (cos(phi) * e1 + sin(phi) * e2) + pitch * phi / (2 pi) * a``

    with ``phi = 2 pi * turns * i / nelems``.  So the helix starts at
    ``center + radius * e1``, rises by ``pitch`` per turn along ``a`` and is
    right-handed for positive pitch.  Its length is
    ``turns * sqrt((2 pi radius)**2 + pitch**2)``.

    Parameters
    ----------
    radius
        Radius, positive.
    pitch
        Rise per turn along the axis; zero gives a circle, negative a
        left-handed helix.
    turns
        Number of turns, positive (need not be an integer).
    nelems
        Number of elements, a positive integer.
    axis
        Direction of the helix axis.
    center
        Point on the axis at the level of the first node.
    radial
        Direction from the axis to the first node; default +x, or +y if the
        axis is parallel to x.

    Returns
    -------
    skfem.MeshLine1
        Chain mesh with ``nelems + 1`` nodes and boundaries ``"start"``/``"end"``.

    Examples
    --------
    >>> import numpy as np
    >>> m = helix_mesh(1.0, 0.5, 2, 16)
    >>> m.p[:, 0].tolist(), bool(np.isclose(m.p[2, -1], 1.0))
    ([1.0, 0.0, 0.0], True)
    """
    r = _positive(radius, "radius")
    pitch = _checks.real("pitch", pitch)
    nturns = _positive(turns, "turns")
    n = _nelems(nelems)
    avec = _unit(_vector(axis, "axis", nonzero=True))
    c = _vector(center, "center")
    if radial is None:
        ex = np.array([1.0, 0.0, 0.0])
        radial = ex if np.linalg.norm(np.cross(avec, ex)) > 1e-8 else np.array([0.0, 1.0, 0.0])
    e1 = _in_plane_unit(_vector(radial, "radial", nonzero=True), avec, "radial", "axis")
    e2 = np.cross(avec, e1)
    phi = 2.0 * np.pi * nturns * np.arange(n + 1) / n
    p = (
        c[:, None]
        + r * np.cos(phi)[None, :] * e1[:, None]
        + r * np.sin(phi)[None, :] * e2[:, None]
        + (float(pitch) * phi / (2.0 * np.pi))[None, :] * avec[:, None]
    )
    tangents = (r * (-np.sin(phi)[None, :] * e1[:, None] + np.cos(phi)[None, :] * e2[:, None])
                + (float(pitch) / (2.0 * np.pi)) * avec[:, None])
    return _carry(_chain_mesh(p), tangents, avec)


#: Keys of the pieces of :func:`path_mesh`: (required, optional).
_PIECE_KEYS = {
    "line": (("length",), ()),
    "arc": (("radius", "angle"), ("normal",)),
    "helix": (("radius", "pitch", "turns"), ("axis",)),
}


def _piece(i: int, piece: object) -> tuple[str, dict[str, object], int]:
    """Check piece ``i`` of :func:`path_mesh`: ``(kind, params, nelems)``."""
    here = f"path_mesh: pieces[{i}]"
    if isinstance(piece, (str, bytes)) or not isinstance(piece, Sequence) or len(piece) != 3:
        raise _checks.InputTypeError(
            f"{here} must be a tuple (kind, parameters, nelems), e.g. "
            f"('arc', {{'radius': 1.0, 'angle': 1.5}}, 4), got {piece!r}")
    kind, params, nelems = piece
    if not isinstance(kind, str) or kind not in _PIECE_KEYS:
        raise _checks.InputError(
            f"{here}: unknown kind {kind!r}; expected one of {sorted(_PIECE_KEYS)}")
    article = "an" if kind == "arc" else "a"
    if not isinstance(params, Mapping):
        raise _checks.InputTypeError(
            f"{here}: the parameters of {article} {kind} must be a dict, got {params!r}")
    required, optional = _PIECE_KEYS[kind]
    unknown = [k for k in params if k not in required + optional]
    if unknown:
        raise _checks.InputError(
            f"{here}: unknown key {unknown[0]!r} for {article} {kind}; expected {list(required)}"
            + (f" and optionally {list(optional)}" if optional else ""))
    missing = [k for k in required if k not in params]
    if missing:
        raise _checks.InputError(f"{here}: {article} {kind} needs the key {missing[0]!r}")
    return kind, dict(params), _nelems(nelems, f"{here}: nelems")


def _side(hint: object, tangent: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    """Unit component of the direction ``hint`` normal to the unit ``tangent``."""
    v = _vector(hint, name, nonzero=True)
    return _in_plane_unit(v, tangent, name, f"the path's tangent {np.round(tangent, 12).tolist()}"
                          " at the start of the piece")


def path_mesh(
    pieces: Sequence[tuple[str, Mapping[str, object], int]],
    start: ArrayLike = (0.0, 0.0, 0.0),
    tangent: ArrayLike = (1.0, 0.0, 0.0),
    normal: ArrayLike | None = None,
) -> MeshLine1:
    """A path of straight, circular and helical pieces, each continuing the last.

    Every piece starts at the end of the previous one with its tangent (the
    path is smooth: no kinks) and is split into its own number of elements.
    The mesh carries the exact node tangents and frames of the path (see
    :func:`curve_geometry`), so one element per arc or helix piece
    reproduces the curve, its length and its initial curvature and twist.

    The path's frame ``(G1, G2, G3)`` (``G1`` the tangent) starts with ``G3``
    the unit component of ``normal`` normal to ``tangent`` and is continuous
    along the whole path: a junction node has one frame. Within a piece the
    frame is the piece's natural frame rotated about the tangent by the
    constant angle that makes it continuous with the frame at the piece's
    start: a line keeps the frame it starts with; an arc's natural ``G3`` is
    its plane normal, a helix's the component of its axis normal to the
    tangent (its binormal). Where a piece's natural ``G3`` differs from the
    incoming one (an arc leaving the plane of the previous arc, a helix after
    a line), the section keeps its orientation at the junction and stays at
    that angle to the natural frame along the piece (the rotation is constant,
    so the piece still has constant curvature and twist and one element is
    still exact).

    Parameters
    ----------
    pieces
        A sequence of ``(kind, parameters, nelems)`` with ``nelems`` a
        positive integer and, by ``kind``:

        * ``"line"``, ``{"length": L}``: straight along the tangent;
        * ``"arc"``, ``{"radius": r, "angle": a, "normal": n}``: circular arc
          of opening angle ``a > 0`` in the plane normal to ``n`` (its
          component normal to the tangent; default the current ``G3``),
          turning towards ``n x tangent``;
        * ``"helix"``, ``{"radius": r, "pitch": p, "turns": m, "axis": h}``:
          a circular helix (rise ``p`` per turn, right-handed for ``p > 0``,
          ``m > 0`` turns, length ``m sqrt((2 pi r)^2 + p^2)``) starting along
          the tangent; its axis lies in the plane of the tangent and ``h``
          (default the current ``G3``), on the side of ``h``, at the angle to
          the tangent the helix needs (``arccos(p / sqrt((2 pi r)^2 + p^2))``),
          so an axis that already makes that angle is used as given.
    start
        First node, shape (3,).
    tangent
        Direction of the path at ``start``.
    normal
        Direction of ``G3`` at ``start`` (its component normal to ``tangent``);
        default +z, or +y if ``tangent`` is parallel to z.

    Returns
    -------
    skfem.MeshLine1
        Chain mesh with ``sum(nelems) + 1`` nodes, boundaries ``"start"`` and
        ``"end"`` and the elements of piece ``i`` as subdomain ``"piece<i>"``.

    Raises
    ------
    ValueError
        For a bad piece; the message names the piece's index and key.

    Examples
    --------
    >>> import numpy as np
    >>> m = path_mesh([("line", {"length": 2.0}, 2),
    ...                ("arc", {"radius": 1.0, "angle": np.pi / 2}, 1),
    ...                ("line", {"length": 1.0}, 1)])
    >>> np.round(m.p[:, -1], 12) + 0.0
    array([3., 2., 0.])
    >>> m.subdomains["piece1"]
    array([2], dtype=int32)
    """
    if isinstance(pieces, (str, bytes, Mapping)) or not isinstance(pieces, Sequence):
        raise _checks.InputTypeError(
            f"path_mesh: pieces must be a sequence of (kind, parameters, nelems), got {pieces!r}")
    if len(pieces) == 0:
        raise _checks.InputError("path_mesh: pieces is empty; give at least one piece")
    checked = [_piece(i, piece) for i, piece in enumerate(pieces)]
    x0 = _vector(start, "path_mesh: start")
    t0 = _unit(_vector(tangent, "path_mesh: tangent", nonzero=True))
    if normal is None:
        ez = np.array([0.0, 0.0, 1.0])
        normal = ez if np.linalg.norm(np.cross(t0, ez)) > 1e-8 else np.array([0.0, 1.0, 0.0])
    d0 = _in_plane_unit(_vector(normal, "path_mesh: normal", nonzero=True), t0,
                        "path_mesh: normal", "tangent")
    points, tangents, g3s = [x0[:, None]], [t0[:, None]], [d0[:, None]]
    subdomains: dict[str, NDArray[np.int64]] = {}
    first = 0
    for i, (kind, par, n) in enumerate(checked):
        here = f"path_mesh: pieces[{i}]"
        s = np.arange(1, n + 1) / n  # parameter of the piece's new nodes
        if kind == "line":
            length = _positive(par["length"], f"{here}['length']")
            p = x0[:, None] + length * s[None, :] * t0[:, None]
            T = np.repeat(t0[:, None], n, axis=1)
            G3n = np.repeat(d0[:, None], n, axis=1)
            start_g3 = d0
        elif kind == "arc":
            r = _positive(par["radius"], f"{here}['radius']")
            angle = _positive(par["angle"], f"{here}['angle']")
            nvec = _side(par.get("normal", d0), t0, f"{here}['normal']")
            b = np.cross(nvec, t0)  # towards the centre
            phi = angle * s
            p = (x0[:, None] + r * (1.0 - np.cos(phi))[None, :] * b[:, None]
                 + r * np.sin(phi)[None, :] * t0[:, None])
            T = np.sin(phi)[None, :] * b[:, None] + np.cos(phi)[None, :] * t0[:, None]
            G3n = np.repeat(nvec[:, None], n, axis=1)
            start_g3 = nvec
        else:
            r = _positive(par["radius"], f"{here}['radius']")
            c = _checks.real(f"{here}['pitch']", par["pitch"]) / (2.0 * np.pi)
            turns = _positive(par["turns"], f"{here}['turns']")
            side = _side(par.get("axis", d0), t0, f"{here}['axis']")
            rho = np.hypot(r, c)
            a = (c * t0 + r * side) / rho  # the axis: angle arccos(c / rho) to t0
            e2 = (rho * t0 - c * a) / r
            e1 = np.cross(e2, a)  # from the axis to the start point
            centre = x0 - r * e1
            phi = 2.0 * np.pi * turns * s
            p = (centre[:, None] + r * np.cos(phi)[None, :] * e1[:, None]
                 + r * np.sin(phi)[None, :] * e2[:, None] + (c * phi)[None, :] * a[:, None])
            T = (r * (-np.sin(phi)[None, :] * e1[:, None] + np.cos(phi)[None, :] * e2[:, None])
                 + c * a[:, None]) / rho
            G3n = a[:, None] - np.sum(a[:, None] * T, axis=0) * T
            G3n = G3n / np.linalg.norm(G3n, axis=0)
            start_g3 = _unit(a - np.dot(a, t0) * t0)
        # the constant roll about the tangent that makes the frame continuous:
        # G3 = cos(psi) G3n - sin(psi) G2n with G2n = G3n x G1
        cos_psi = float(np.dot(d0, start_g3))
        sin_psi = -float(np.dot(d0, np.cross(start_g3, t0)))
        G2n = np.cross(G3n.T, T.T).T
        G3 = cos_psi * G3n - sin_psi * G2n
        points.append(p)
        tangents.append(T)
        g3s.append(G3)
        subdomains[f"piece{i}"] = np.arange(first, first + n)
        first += n
        x0, t0, d0 = p[:, -1].copy(), _unit(T[:, -1]), G3[:, -1].copy()
        d0 = _unit(d0 - np.dot(d0, t0) * t0)
    P = np.hstack(points)
    mesh = _chain_mesh(P, subdomains)
    G3all = np.hstack(g3s)
    return _carry(mesh, np.hstack(tangents), G3all / np.linalg.norm(G3all, axis=0))


def polyline_mesh(points: ArrayLike | Sequence[Sequence[float]]) -> MeshLine1:
    """Chain mesh through the given points, one element per segment.

    Parameters
    ----------
    points
        Array of shape ``(npoints, 3)``, one row per node, ``npoints >= 2``.
        Consecutive points must differ; the first and the last point may
        coincide (a closed ring; the ends stay separate nodes).

    Returns
    -------
    skfem.MeshLine1
        Mesh with ``p = points.T`` and boundaries ``"start"``/``"end"``.
        Two points give one straight segment, carried as such (see
        :func:`curve_geometry`); more points carry no curve: their tangents
        are estimated from the nodes.

    Raises
    ------
    ValueError
        For a wrong shape, non-finite coordinates (naming the point) or
        repeated consecutive points (naming the element).

    Examples
    --------
    >>> m = polyline_mesh([[0, 0, 0], [3, 0, 0], [3, 4, 0]])
    >>> float(mesh_length(m)), m.nelements
    (7.0, 2)
    """
    pts = _checks.real_array("points", points, finite=False, allow_nan=True)
    if pts.ndim != 2 or pts.shape[1] != 3:
        hint = " (did you pass the transposed (3, npoints) array?)" if (
            pts.ndim == 2 and pts.shape[0] == 3
        ) else ""
        raise ValueError(f"points must have shape (npoints, 3), got {pts.shape}{hint}")
    if pts.shape[0] < 2:
        raise ValueError(f"points must contain at least 2 points, got {pts.shape[0]}")
    mesh = _chain_mesh(pts.T.copy())
    if pts.shape[0] == 2:
        # one segment: its chord is the curve the user gave (no curve to estimate)
        chord = _unit(pts[1] - pts[0])
        return _carry(mesh, np.repeat(chord[:, None], 2, axis=1))
    return mesh


def element_lengths(mesh: MeshLine1) -> NDArray[np.float64]:
    """Chord length of every element.

    Parameters
    ----------
    mesh
        A line mesh with points of shape ``(dim, nnodes)``.

    Returns
    -------
    numpy.ndarray
        Lengths, shape ``(nelements,)``.

    Examples
    --------
    >>> element_lengths(polyline_mesh([[0, 0, 0], [0, 3, 4], [0, 3, 5]]))
    array([5., 1.])
    """
    p = np.asarray(mesh.p, dtype=np.float64)
    return np.linalg.norm(p[:, mesh.t[1]] - p[:, mesh.t[0]], axis=0)


def mesh_length(mesh: MeshLine1) -> float:
    """Total length of the mesh, the sum of the element chord lengths.

    Parameters
    ----------
    mesh
        A line mesh.

    Returns
    -------
    float
        Sum of :func:`element_lengths`.

    Examples
    --------
    >>> mesh_length(line_mesh((1, 1, 1), (1, 1, 4), 7))
    3.0
    """
    return float(np.sum(element_lengths(mesh)))
