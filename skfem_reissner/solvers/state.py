"""The unknowns of a model: :class:`State` and the multiplicative update."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..math import rotations as rot

__all__ = ["State", "apply_increment"]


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
