"""Initial material frames of a beam at the mesh nodes.

A frame is the triad ``(G1, G2, G3)`` with ``G1`` the unit tangent of the
centre line and ``G2``, ``G3`` the principal axes of the cross-section.  It is
stored as the unit quaternion that rotates the global basis ``(e1, e2, e3)``
onto ``(G1, G2, G3)`` (scalar first, shape ``(4, nnodes)``), or as the rotation
matrix whose columns are ``G1, G2, G3`` (shape ``(3, 3, nnodes)``).

Default orientation of the cross-section (``reference=None``)
-------------------------------------------------------------

``G3`` is the unit component of a reference direction ``d`` normal to ``G1``
and ``G2 = G3 x G1``.  The default ``d`` is one fixed vector for the whole
mesh:

* straight mesh (every node within ``1e-10 * length`` of one line):
  ``d = +z``; if the line is parallel to z, ``d = +y``.  So a beam along +x
  gets ``G2 = +y``, ``G3 = +z``, and a beam along +z gets ``G2 = +x``,
  ``G3 = +y``;
* plane curve (every node within ``1e-10 * length`` of one plane), not
  straight: ``d`` is the plane normal oriented as ``t x k`` where ``t`` is the
  direction of travel and ``k`` points towards the centre of curvature at the
  first curved triple of nodes.  Then ``G3 = d`` at every node and ``G2``
  points to the centre of curvature wherever the curve turns the same way as
  at that triple.  For the default :func:`~skfem_reissner.mesh.meshes.arc_mesh`
  ``G3 = +z`` and ``G2`` points to the centre;
* a mesh made by :func:`~skfem_reissner.arc_mesh` or
  :func:`~skfem_reissner.helix_mesh` (also with a single element): the arc's
  plane normal ``normal``, the helix's ``axis`` (so ``G3`` is the binormal of
  the helix about any axis, and its frames turn at a constant rate);
* a mesh made by :func:`~skfem_reissner.path_mesh`: the ``G3`` of the path's
  continuous frame at every node (see there);
* any other (non-planar) curve: ``d = +z``.  For a helix about z this gives
  ``G2`` pointing to the axis and ``G3`` the binormal of the helix.  For
  helices about another axis read from a file pass ``reference=axis``.  A node whose tangent
  is parallel to z raises :class:`ValueError`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from skfem import MeshLine1

from .. import _checks
from ..mesh.meshes import chain_nodes, curve_geometry, mesh_length, validate_line_mesh

__all__ = [
    "frame_matrices",
    "frames_from_matrices",
    "node_frames",
    "node_tangents",
]

#: Relative size of the component of a reference direction normal to the
#: tangent below which the reference counts as parallel to the tangent.
PARALLEL_TOL = 1e-8

#: Distance tolerance, relative to the mesh length, of the straight and the
#: plane curve tests of the default reference direction.
FLATNESS_RTOL = 1e-10


def _unit_columns(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=0, keepdims=True)


def _chain_tangents(P: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit tangents at the columns of ``P`` (points in chain order)."""
    n = P.shape[1]
    if n == 2:
        chord = _unit_columns(P[:, 1:] - P[:, :1])
        return np.hstack((chord, chord))
    u = P[:, 1:-1] - P[:, :-2]  # incoming chord of the interior nodes
    w = P[:, 2:] - P[:, 1:-1]  # outgoing chord
    uu = np.sum(u * u, axis=0)
    ww = np.sum(w * w, axis=0)
    # tangent at the middle point of the circle through three points
    mid = ww * u + uu * w
    norm = np.linalg.norm(mid, axis=0)
    cusp = norm <= 1e-12 * np.sqrt(uu * ww) * (np.sqrt(uu) + np.sqrt(ww))
    mid[:, cusp] = u[:, cusp]
    mid = _unit_columns(mid)
    T = np.empty_like(P)
    T[:, 1:-1] = mid
    # end tangents: mirror the middle tangent of the end triple at its chord
    for end, inner, chord in ((0, 1, P[:, 1] - P[:, 0]), (n - 1, n - 2, P[:, -1] - P[:, -2])):
        c = chord / np.linalg.norm(chord)
        tm = T[:, inner]
        T[:, end] = 2.0 * np.dot(tm, c) * c - tm
    return _unit_columns(T)


def node_tangents(mesh: MeshLine1) -> NDArray[np.float64]:
    """Unit tangents of the centre line at the nodes.

    A mesh made by :func:`~skfem_reissner.line_mesh`,
    :func:`~skfem_reissner.arc_mesh` or :func:`~skfem_reissner.helix_mesh`
    carries the exact tangents of its curve (see
    :func:`~skfem_reissner.mesh.meshes.curve_geometry`); they are returned.
    Otherwise the tangent at an interior node is the tangent of the circle through the
    node and its two neighbours along the chain; at the end nodes it is the
    tangent of the circle through the first (last) three nodes.  Collinear
    triples give the chord direction and a two-node mesh gives its chord.  The
    estimate is exact for nodes on any circular arc, equally spaced or not,
    and on straight lines.  The tangents point from ``"start"`` towards
    ``"end"``.

    Parameters
    ----------
    mesh
        A valid chain line mesh (see
        :func:`~skfem_reissner.mesh.meshes.validate_line_mesh`).

    Returns
    -------
    numpy.ndarray
        Shape ``(3, nnodes)``, column ``i`` belongs to node ``i``.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.mesh.meshes import arc_mesh
    >>> t = node_tangents(arc_mesh(1.0, np.pi, 3))
    >>> np.round(t[:, [0, -1]], 12) + 0.0
    array([[ 1., -1.],
           [ 0.,  0.],
           [ 0.,  0.]])
    """
    validate_line_mesh(mesh)
    exact = curve_geometry(mesh)
    if exact is not None:
        return exact.tangents.copy()
    order = chain_nodes(mesh)
    T = np.empty((3, mesh.p.shape[1]))
    T[:, order] = _chain_tangents(np.asarray(mesh.p, dtype=np.float64)[:, order])
    return T


def _default_reference(mesh: MeshLine1) -> NDArray[np.float64]:
    """The default reference direction, see the module docstring."""
    exact = curve_geometry(mesh)
    if exact is not None and exact.reference is not None:
        return exact.reference
    order = chain_nodes(mesh)
    P = np.asarray(mesh.p, dtype=np.float64)[:, order]
    tol = FLATNESS_RTOL * mesh_length(mesh)
    X = P - P.mean(axis=1, keepdims=True)
    _, _, vt = np.linalg.svd(X.T, full_matrices=False)
    line = vt[0]
    off_line = X - np.outer(line, line @ X)
    ez = np.array([0.0, 0.0, 1.0])
    if np.max(np.linalg.norm(off_line, axis=0)) <= tol:
        chord = P[:, -1] - P[:, 0]
        chord = chord / np.linalg.norm(chord)
        if np.linalg.norm(np.cross(chord, ez)) <= PARALLEL_TOL:
            return np.array([0.0, 1.0, 0.0])
        return ez
    normal = vt[2]
    if np.max(np.abs(normal @ X)) <= tol:
        u = P[:, 1:-1] - P[:, :-2]
        w = P[:, 2:] - P[:, 1:-1]
        turn = np.cross(u.T, w.T).T
        size = np.linalg.norm(turn, axis=0) / (
            np.linalg.norm(u, axis=0) * np.linalg.norm(w, axis=0)
        )
        curved = np.nonzero(size > PARALLEL_TOL)[0]
        j = curved[0] if len(curved) > 0 else int(np.argmax(size))
        return normal if np.dot(normal, turn[:, j]) > 0.0 else -normal
    return ez


def _parse_reference(reference: ArrayLike, nnodes: int) -> NDArray[np.float64]:
    d = _checks.real_array("reference", reference, finite=False, allow_nan=True)
    if d.shape == (3,):
        d = np.repeat(d[:, None], nnodes, axis=1)
    elif d.shape != (3, nnodes):
        raise ValueError(f"reference must have shape (3,) or (3, {nnodes}), got {d.shape}")
    bad = np.nonzero(~np.all(np.isfinite(d), axis=0))[0]
    if len(bad) > 0:
        raise ValueError(f"reference direction at node {bad[0]} is not finite")
    zero = np.nonzero(~(np.linalg.norm(d, axis=0) > 0.0))[0]
    if len(zero) > 0:
        raise ValueError(f"reference direction at node {zero[0]} is the zero vector")
    return d


def _parse_twist(twist: float | ArrayLike | None, nnodes: int) -> NDArray[np.float64] | None:
    if twist is None:
        return None
    if _checks.is_real(twist):
        a = np.full(nnodes, float(twist))  # type: ignore[arg-type]
    else:
        a = _checks.real_array("twist", twist, finite=False, allow_nan=True)
        if a.shape == ():
            a = np.full(nnodes, float(a))
        elif a.shape != (nnodes,):
            raise ValueError(f"twist must be a scalar or have shape ({nnodes},), got {a.shape}")
    bad = np.nonzero(~np.isfinite(a))[0]
    if len(bad) > 0:
        raise ValueError(f"twist angle at node {bad[0]} is not finite")
    return a


def frame_matrices(
    mesh: MeshLine1,
    reference: ArrayLike | None = None,
    twist: float | ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Rotation matrices of the initial frames, columns ``G1, G2, G3``.

    Parameters
    ----------
    mesh
        A valid chain line mesh.
    reference
        Direction ``d`` from which ``G3`` is taken as its unit component
        normal to the tangent ``G1``: shape ``(3,)`` for all nodes or
        ``(3, nnodes)`` per node.  ``None`` selects the default described in
        :mod:`skfem_reissner.beam.frames`.
    twist
        Angle (radians) by which ``G2`` and ``G3`` are then rotated about
        ``G1`` (right-handed), a scalar or one angle per node, for pretwisted
        beams.

    Returns
    -------
    numpy.ndarray
        Shape ``(3, 3, nnodes)``; ``R[:, k, i]`` is ``G(k+1)`` at node ``i``.

    Raises
    ------
    ValueError
        If the reference direction is parallel to the tangent at some node
        (the message names the node) or an argument has a wrong shape.

    Examples
    --------
    >>> from skfem_reissner.mesh.meshes import line_mesh
    >>> R = frame_matrices(line_mesh((0, 0, 0), (1, 0, 0), 2))
    >>> R[:, :, 0]
    array([[1., 0., 0.],
           [0., 1., 0.],
           [0., 0., 1.]])
    """
    G1 = node_tangents(mesh)
    nnodes = G1.shape[1]
    if reference is None:
        d = _default_reference(mesh)
        if d.ndim == 1:
            d = np.repeat(d[:, None], nnodes, axis=1)
        default = True
    else:
        d = _parse_reference(reference, nnodes)
        default = False
    G3 = d - np.sum(d * G1, axis=0) * G1
    size = np.linalg.norm(G3, axis=0)
    bad = np.nonzero(size <= PARALLEL_TOL * np.linalg.norm(d, axis=0))[0]
    if len(bad) > 0:
        i = bad[0]
        hint = " (the default reference +z; pass reference=...)" if default else ""
        raise ValueError(
            f"reference direction {d[:, i].tolist()}{hint} is parallel to the tangent "
            f"{np.round(G1[:, i], 12).tolist()} at node {i}"
        )
    G3 = G3 / size
    G2 = np.cross(G3.T, G1.T).T
    angles = _parse_twist(twist, nnodes)
    if angles is not None:
        c, s = np.cos(angles), np.sin(angles)
        G2, G3 = c * G2 + s * G3, c * G3 - s * G2
    return np.stack((G1, G2, G3), axis=1)


def _matrices_to_quaternions(R: NDArray[np.float64]) -> NDArray[np.float64]:
    from ..math import rotations

    return np.asarray(rotations.from_matrix(R), dtype=np.float64)


def node_frames(
    mesh: MeshLine1,
    reference: ArrayLike | None = None,
    twist: float | ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Initial material frames at the nodes as unit quaternions.

    The quaternion of node ``i`` rotates the global basis onto
    ``(G1, G2, G3)`` of :func:`frame_matrices` (same arguments).

    Parameters
    ----------
    mesh
        A valid chain line mesh.
    reference
        Reference direction for ``G3``, shape ``(3,)`` or ``(3, nnodes)``, or
        ``None`` for the default rule of :mod:`skfem_reissner.beam.frames`.
    twist
        Pretwist angle about ``G1`` in radians, scalar or shape ``(nnodes,)``.

    Returns
    -------
    numpy.ndarray
        Unit quaternions, scalar first, shape ``(4, nnodes)``.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.mesh.meshes import line_mesh
    >>> q = node_frames(line_mesh((0, 0, 0), (0, 1, 0), 1))
    >>> np.round(q[:, 0], 12) + 0.0  # 90 degrees about z
    array([0.70710678, 0.        , 0.        , 0.70710678])
    """
    return _matrices_to_quaternions(frame_matrices(mesh, reference, twist))


def frames_from_matrices(R: ArrayLike, atol: float = 1e-10) -> NDArray[np.float64]:
    """Quaternions of explicitly given frames.

    Parameters
    ----------
    R
        Rotation matrices, shape ``(3, 3, nnodes)``, columns ``G1, G2, G3``.
    atol
        Tolerance of the orthonormality check ``max |R^T R - I| <= atol``.

    Returns
    -------
    numpy.ndarray
        Unit quaternions, scalar first, shape ``(4, nnodes)``.

    Raises
    ------
    ValueError
        If a matrix is not finite, not orthonormal or has determinant -1; the
        message names the node.

    Examples
    --------
    >>> import numpy as np
    >>> frames_from_matrices(np.eye(3)[:, :, None])
    array([[1.],
           [0.],
           [0.],
           [0.]])
    """
    M = _checks.real_array("R", R, finite=False, allow_nan=True)
    atol = _checks.real("atol", atol, positive=True)
    if M.ndim != 3 or M.shape[:2] != (3, 3):
        raise ValueError(f"R must have shape (3, 3, nnodes), got {M.shape}")
    bad = np.nonzero(~np.all(np.isfinite(M), axis=(0, 1)))[0]
    if len(bad) > 0:
        raise ValueError(f"frame matrix of node {bad[0]} is not finite")
    gram = np.einsum("kin,kjn->ijn", M, M)
    err = np.max(np.abs(gram - np.eye(3)[:, :, None]), axis=(0, 1))
    bad = np.nonzero(err > atol)[0]
    if len(bad) > 0:
        raise ValueError(
            f"frame matrix of node {bad[0]} is not orthonormal (max |R^T R - I| = {err[bad[0]]:.3g})"
        )
    det = np.linalg.det(np.moveaxis(M, 2, 0))
    bad = np.nonzero(det < 0.0)[0]
    if len(bad) > 0:
        raise ValueError(f"frame matrix of node {bad[0]} has determinant -1 (a reflection)")
    return _matrices_to_quaternions(M)
