"""Degree-of-freedom layout of the beam: six nodal unknowns per node.

:class:`ElementLineBeamP1` is a scikit-fem element on :class:`skfem.MeshLine1`
with the nodal dofs ``r^1 r^2 r^3 theta^1 theta^2 theta^3`` (position, then
rotation increment, in global components).  With scikit-fem's numbering

* dof ``k`` of node ``i`` has the global index ``6 * i + k``,
  ``k = 0..5`` in the order of :data:`BEAM_DOFNAMES`;
* ``basis.element_dofs`` has shape ``(12, nelements)``: rows 0-5 are the six
  dofs of the element's first node ``t[0]``, rows 6-11 those of its second
  node ``t[1]``.

As a field the element interpolates all six components linearly, so
``w["u"].value`` has shape ``(6, nelems, npoints)`` and ``w["u"].grad``
``(6, 3, nelems, npoints)`` (with :class:`~skfem_reissner.mesh.mapping.MappingLine3D`
the gradient is the arc-length derivative times the element tangent).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray
from skfem import CellBasis, MeshLine1
from skfem.element import DiscreteField, Element
from skfem.refdom import RefLine

from .. import _checks
from .mapping import MappingLine3D

__all__ = ["BEAM_DOFNAMES", "ElementLineBeamP1", "beam_basis", "dof_index"]

#: Names of the six nodal dofs, in numbering order.
BEAM_DOFNAMES = ("r^1", "r^2", "r^3", "theta^1", "theta^2", "theta^3")


class ElementLineBeamP1(Element):
    """Six linearly interpolated nodal dofs per node on a line mesh.

    Examples
    --------
    >>> from skfem_reissner.mesh.meshes import line_mesh
    >>> basis = beam_basis(line_mesh((0, 0, 0), (1, 0, 0), 3))
    >>> int(basis.N), basis.element_dofs.shape
    (24, (12, 3))
    >>> basis.get_dofs("start").nodal["theta^3"]
    array([5], dtype=int32)
    >>> basis.get_dofs("end").nodal["r^1"]
    array([18], dtype=int32)
    """

    nodal_dofs = 6
    maxdeg = 1
    dofnames: ClassVar[list[str]] = list(BEAM_DOFNAMES)
    doflocs = np.array([[0.0]] * 6 + [[1.0]] * 6)
    refdom = RefLine

    def gbasis(
        self, mapping: Any, X: NDArray[np.float64], i: int, tind: Any = None
    ) -> tuple[DiscreteField]:
        """Basis function ``i``: node ``i // 6``, component ``i % 6``."""
        if not 0 <= i < 12:
            self._index_error()
        node, comp = divmod(i, 6)
        x = X[0]
        phi = 1.0 - x if node == 0 else x
        dphi = (-1.0 if node == 0 else 1.0) + 0.0 * x
        invDF = mapping.invDF(X, tind)  # (1, dim, nelems, npoints)
        shape = invDF.shape[2:]
        grad1 = invDF[0] * (dphi if X.ndim == 3 else dphi[None, :])
        value = np.zeros((6,) + shape)
        value[comp] = np.broadcast_to(phi, shape)
        grad = np.zeros((6,) + grad1.shape)
        grad[comp] = grad1
        return (DiscreteField(value=value, grad=grad),)


def dof_index(node: int | NDArray[np.integer], name: str) -> int | NDArray[np.integer]:
    """Global index of the dof ``name`` at ``node``: ``6 * node + k``.

    Parameters
    ----------
    node
        Node index or array of node indices.
    name
        One of :data:`BEAM_DOFNAMES`.

    Returns
    -------
    int or numpy.ndarray
        The global dof index (indices).

    Examples
    --------
    >>> dof_index(2, "theta^1")
    15
    """
    if not isinstance(name, str) or name not in BEAM_DOFNAMES:
        raise _checks.InputError(
            f"dof_index: unknown dof name {name!r}; expected one of {BEAM_DOFNAMES}")
    k = BEAM_DOFNAMES.index(name)
    if isinstance(node, (list, tuple, np.ndarray)):
        nodes = np.asarray(node)
        if nodes.dtype.kind not in "iu":
            raise _checks.InputTypeError(
                f"dof_index: node indices must be integers, got dtype {nodes.dtype}")
        if nodes.size and nodes.min() < 0:
            raise _checks.InputError(
                f"dof_index: node indices must be >= 0, got {int(nodes.min())}")
        return 6 * nodes + k
    return 6 * _checks.integer("dof_index: node", node, minimum=0) + k


def beam_basis(mesh: MeshLine1, intorder: int | None = None, **kwargs: Any) -> CellBasis:
    """Basis of :class:`ElementLineBeamP1` with the embedded 3-D mapping.

    Parameters
    ----------
    mesh
        A chain line mesh with points of shape ``(3, nnodes)``.
    intorder
        Integration order, default 2.
    **kwargs
        Passed on to :class:`skfem.CellBasis`.

    Returns
    -------
    skfem.CellBasis
        ``CellBasis(mesh, ElementLineBeamP1(), mapping=MappingLine3D(mesh))``.

    Examples
    --------
    >>> from skfem_reissner.mesh.meshes import arc_mesh
    >>> int(beam_basis(arc_mesh(1.0, 1.0, 4)).N)
    30
    """
    if intorder is not None:
        intorder = _checks.integer("beam_basis: intorder", intorder, minimum=0)
    return CellBasis(
        mesh, ElementLineBeamP1(), mapping=MappingLine3D(mesh), intorder=intorder, **kwargs
    )
