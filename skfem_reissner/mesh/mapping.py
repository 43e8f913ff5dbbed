"""Reference mapping of straight two-node segments embedded in 3-D.

scikit-fem's default mapping of a :class:`skfem.MeshLine1` is 1-D: it reads
only the first coordinate row.  :class:`MappingLine3D` maps the reference
interval ``X in [0, 1]`` onto the straight segment ``x = a + X (b - a)``
between the element end points ``a``, ``b`` in 3-D, so that with it

* ``dx`` (the Jacobian ``detDF``) is the segment length ``h``,
* ``w.x`` in forms are the global 3-D coordinates,
* ``grad`` is the derivative along the segment times its unit tangent
  ``t``: ``grad u = t du/ds`` (the tangential pseudo-inverse of ``DF``), so
  ``dot(grad u, t)`` is the arc-length derivative ``du/ds``.

Facets of a line mesh are its nodes; the outward "normal" at a facet is the
unit tangent of the element pointing out of it, so ``FacetBasis`` works too.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from skfem import CellBasis, ElementLineP1, MeshLine1
from skfem.element import Element
from skfem.mapping import Mapping

from .. import _checks
from .meshes import validate_line_mesh

__all__ = ["MappingLine3D", "line_basis"]


class MappingLine3D(Mapping):
    """Affine mapping of each element of a 3-D line mesh onto its chord.

    Parameters
    ----------
    mesh
        A line mesh with points of shape ``(3, nnodes)``.  It is checked with
        :func:`~skfem_reissner.mesh.meshes.validate_line_mesh` with ``chain=False``:
        the elements need not form one chain (several curves may share a
        mesh), but no element may have zero length.

    Attributes
    ----------
    mesh
        The mesh.
    dim
        Spatial dimension, 3.
    a, d
        First end point and chord vector ``b - a`` of every element, shape
        ``(3, nelements)``.
    h
        Element lengths, shape ``(nelements,)``.
    tangents
        Unit chord vectors ``d / h``, shape ``(3, nelements)``.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem import Functional
    >>> from skfem_reissner.mesh.meshes import polyline_mesh
    >>> m = polyline_mesh([[0, 0, 0], [0, 3, 4], [12, 3, 9]])
    >>> basis = line_basis(m)
    >>> float(Functional(lambda w: 1.0 + 0.0 * w.x[0]).assemble(basis))
    18.0
    """

    def __init__(self, mesh: MeshLine1) -> None:
        validate_line_mesh(mesh, chain=False)
        self.mesh = mesh
        self.dim = 3
        p = np.asarray(mesh.p, dtype=np.float64)
        t = np.asarray(mesh.t)
        self.a = p[:, t[0]]
        self.d = p[:, t[1]] - self.a
        self.h = np.linalg.norm(self.d, axis=0)
        self.tangents = self.d / self.h
        # tangential pseudo-inverse of DF: dX/dx = d^T / h^2
        self._pinv = self.d / self.h**2

    def _take(self, arr: NDArray[np.float64], tind: Any) -> NDArray[np.float64]:
        return arr if tind is None else arr[..., tind]

    def F(self, X: NDArray[np.float64], tind: Any = None) -> NDArray[np.float64]:
        """Global points, shape ``(3, nelems, npoints)``."""
        a, d = self._take(self.a, tind), self._take(self.d, tind)
        if X.ndim == 2:
            return a[:, :, None] + d[:, :, None] * X[0][None, None, :]
        if X.ndim == 3:
            return a[:, :, None] + d[:, :, None] * X[0][None, :, :]
        raise NotImplementedError("X must have shape (1, npoints) or (1, nelems, npoints)")

    def invF(self, x: NDArray[np.float64], tind: Any = None) -> NDArray[np.float64]:
        """Reference points of the projections of ``x`` onto the chords.

        ``x`` has shape ``(3, nelems, npoints)``; returns ``(1, nelems, npoints)``.
        """
        a, pinv = self._take(self.a, tind), self._take(self._pinv, tind)
        return np.einsum("ik,ikl->kl", pinv, x - a[:, :, None])[None]

    def _npts(self, X: NDArray[np.float64]) -> int:
        return X.shape[-1]

    def DF(self, X: NDArray[np.float64], tind: Any = None) -> NDArray[np.float64]:
        """Jacobian ``dx/dX``, shape ``(3, 1, nelems, npoints)``."""
        d = self._take(self.d, tind)
        return d[:, None, :, None] * np.ones(self._npts(X))

    def invDF(self, X: NDArray[np.float64], tind: Any = None) -> NDArray[np.float64]:
        """Tangential pseudo-inverse ``dX/dx``, shape ``(1, 3, nelems, npoints)``."""
        pinv = self._take(self._pinv, tind)
        return pinv[None, :, :, None] * np.ones(self._npts(X))

    def detDF(self, X: NDArray[np.float64], tind: Any = None) -> NDArray[np.float64]:
        """Segment length (the line Jacobian), shape ``(nelems, npoints)``."""
        h = self._take(self.h, tind)
        return h[:, None] * np.ones(self._npts(X))

    def G(self, X: NDArray[np.float64], find: Any = None) -> NDArray[np.float64]:
        """Global points of facets (nodes), shape ``(3, nfacets, npoints)``."""
        nodes = self.mesh.facets[0] if find is None else self.mesh.facets[0, find]
        p = np.asarray(self.mesh.p, dtype=np.float64)[:, nodes]
        return p[:, :, None] * np.ones(self._npts(X))

    def detDG(self, X: NDArray[np.float64], find: Any = None) -> NDArray[np.float64]:
        """Facet measure, 1 for point facets, shape ``(nfacets, npoints)``."""
        nf = self.mesh.facets.shape[1] if find is None else len(np.atleast_1d(find))
        return np.ones((nf, self._npts(X)))

    def normals(
        self,
        X: NDArray[np.float64],
        tind: NDArray[np.integer],
        find: NDArray[np.integer],
        t2f: NDArray[np.integer],
    ) -> NDArray[np.float64]:
        """Outward unit tangents at facets, shape ``(3, nfacets, npoints)``.

        At the first node of element ``e`` this is ``-t_e``, at its second
        node ``+t_e``.
        """
        tind = np.asarray(tind)
        find = np.asarray(find)
        sign = np.where(t2f[1, tind] == find, 1.0, -1.0)
        n = self.tangents[:, tind] * sign[None, :]
        return n[:, :, None] * np.ones(self._npts(X))


def line_basis(
    mesh: MeshLine1,
    element: Element | None = None,
    intorder: int | None = None,
    **kwargs: Any,
) -> CellBasis:
    """A :class:`skfem.CellBasis` on a 3-D line mesh with :class:`MappingLine3D`.

    Parameters
    ----------
    mesh
        A line mesh with points of shape ``(3, nnodes)``.
    element
        The element, default :class:`skfem.ElementLineP1`.
    intorder
        Integration order (polynomial degree integrated exactly); default
        twice the element degree.
    **kwargs
        Passed on to :class:`skfem.CellBasis` (e.g. ``elements``).

    Returns
    -------
    skfem.CellBasis
        The basis; ``basis.dx`` sums to the mesh length.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.mesh.meshes import arc_mesh, mesh_length
    >>> m = arc_mesh(1.0, np.pi, 10)
    >>> bool(np.isclose(line_basis(m).dx.sum(), mesh_length(m)))
    True
    """
    elem = ElementLineP1() if element is None else element
    if not isinstance(elem, Element):
        raise _checks.InputTypeError(
            f"line_basis: element must be a scikit-fem Element instance (e.g. ElementLineP1()), "
            f"got {element!r}")
    if intorder is not None:
        intorder = _checks.integer("line_basis: intorder", intorder, minimum=0)
    return CellBasis(mesh, elem, mapping=MappingLine3D(mesh), intorder=intorder, **kwargs)
