"""Traction laws of foundations and interlayer bonds.

A law maps the gap ``Delta = p_B - p_A`` between paired points (for a
foundation: the fixed initial point minus the current point) to the force
per unit length that the bond exerts on layer A, ``t(Delta)``; layer B gets
``-t``. The protocol (duck-typed, see :class:`Law`):

* ``traction(gap, history) -> (t, dt_dgap)`` with ``gap`` (m, 3),
  ``t`` (m, 3) and ``dt_dgap`` (m, 3, 3);
* ``initial_history(m) -> ndarray or None`` and
  ``updated_history(gap, history) -> ndarray or None`` for laws with memory
  (updated on converged steps only);
* optionally ``energy(gap, history) -> (m,)`` stored energy per unit length
  for conservative laws.

:func:`skfem_reissner.testing.check_law_tangent` checks ``dt_dgap`` against
finite differences for any law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["Law", "Linear"]


class Law(Protocol):
    """Protocol of a traction law (see the module docstring)."""

    def traction(
        self, gap: np.ndarray, history: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Traction on layer A and its derivative with respect to the gap."""
        ...

    def initial_history(self, npoints: int) -> np.ndarray | None:
        """History variables of fresh points (None for laws without memory)."""
        ...

    def updated_history(self, gap: np.ndarray, history: np.ndarray | None) -> np.ndarray | None:
        """History after a converged step."""
        ...


def _stiffness(k, name: str = "k") -> np.ndarray:
    arr = np.asarray(k, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ValueError(f"{name} must be a scalar or three values, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError(f"{name} must be finite and non-negative, got {arr}")
    return arr


@dataclass(frozen=True)
class Linear:
    """Linear springs: ``t = diag(k) Delta``.

    Parameters
    ----------
    k : float or sequence of 3 floats
        Stiffness per unit length in the gap's basis (global, or the
        interface frame of layer A: tangential, then the two normals).

    Examples
    --------
    >>> import numpy as np
    >>> t, dt = Linear([1.0, 2.0, 3.0]).traction(np.array([[1.0, 1.0, 1.0]]))
    >>> t.tolist()
    [[1.0, 2.0, 3.0]]
    """

    k: tuple[float, float, float] | float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", tuple(_stiffness(self.k)))

    def traction(self, gap: np.ndarray, history: np.ndarray | None = None):
        """Traction ``diag(k) gap`` and its constant derivative."""
        k = np.asarray(self.k)
        t = gap * k
        dt = np.broadcast_to(np.diag(k), (gap.shape[0], 3, 3)).copy()
        return t, dt

    def initial_history(self, npoints: int) -> None:
        """No memory."""
        return

    def updated_history(self, gap: np.ndarray, history) -> None:
        """No memory."""
        return

    def energy(self, gap: np.ndarray, history=None) -> np.ndarray:
        """Stored energy per unit length ``1/2 Delta . K Delta``."""
        return 0.5 * np.einsum("ni,i,ni->n", gap, np.asarray(self.k), gap)
