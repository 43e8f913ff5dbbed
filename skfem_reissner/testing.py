"""Conformance checks that users can run on their own models and sections.

* :func:`check_element_tangent`: the beam element's tangent against central
  finite differences of its residual, on any state.
* :func:`check_model_tangent`: the whole model (elements, interior loads,
  follower forces) against finite differences, with the multiplicative
  rotation update used by the solver.
* :func:`rigid_motion_residual`: the residual of a rigidly moved unloaded
  model, which must vanish for an objective formulation.
"""

from __future__ import annotations

import numpy as np

from . import rotations as rot
from .beam_kernels import ElementGeometry, element_equations
from .solver import State, _Compiled, apply_increment

__all__ = [
    "check_element_tangent",
    "check_law_tangent",
    "check_model_tangent",
    "check_reduced_tangent",
    "rigid_motion_residual",
]


def _perturb_local(state: dict, k: int, h: float) -> dict:
    names = ["r_a", "q_a", "r_b", "q_b", "strain", "curvature", "force", "moment"]
    out = {key: v.copy() for key, v in state.items()}
    blk, c = divmod(k, 3)
    name = names[blk]
    if name.startswith("q"):
        d = np.zeros_like(out["r_a"])
        d[:, c] = h
        out[name] = rot.multiply(rot.from_rotation_vector(d.T), out[name].T).T
    else:
        out[name][:, c] += h
    return out


def check_element_tangent(
    geometry: ElementGeometry,
    C_N: np.ndarray,
    C_M: np.ndarray,
    state: dict,
    h: float = 1e-6,
) -> float:
    """Largest relative difference of the element tangent and central FD.

    Parameters
    ----------
    geometry : ElementGeometry
    C_N, C_M : ndarray, shape (3, 3) or (n, 3, 3)
    state : dict
        Keyword arguments ``r_a, q_a, r_b, q_b, strain, curvature, force,
        moment`` of :func:`~skfem_reissner.beam_kernels.element_equations`
        (batch-first arrays).
    h : float
        Step of the central differences (rotations: spin angle).

    Returns
    -------
    float
        ``max |J - J_fd| / max |J_fd|``.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.beam_kernels import ElementGeometry
    >>> g = ElementGeometry(np.ones(1), np.array([[0.1, 0.2, 0.3]]), np.zeros((1, 3)))
    >>> s = dict(r_a=np.zeros((1, 3)), q_a=np.array([[1.0, 0, 0, 0]]),
    ...          r_b=np.array([[1.0, 0.1, 0]]), q_b=np.array([[1.0, 0, 0, 0]]),
    ...          strain=np.zeros((1, 3)), curvature=np.zeros((1, 3)),
    ...          force=np.array([[1.0, 2, 3]]), moment=np.array([[0.5, 0, 1]]))
    >>> check_element_tangent(g, np.eye(3), np.eye(3), s) < 1e-7
    True
    """
    _, J = element_equations(geometry, C_N, C_M, **state)
    Jfd = np.zeros_like(J)
    for k in range(24):
        gp, _ = element_equations(geometry, C_N, C_M, **_perturb_local(state, k, h),
                                  tangent=False)
        gm, _ = element_equations(geometry, C_N, C_M, **_perturb_local(state, k, -h),
                                  tangent=False)
        Jfd[:, :, k] = (gp - gm) / (2.0 * h)
    return float(np.abs(J - Jfd).max() / np.abs(Jfd).max())


def _full_residual(comp: _Compiled, state: State, lam: float) -> np.ndarray:
    g, _ = comp.equations(state, lam, tangent=False)
    R = comp.nodal_residual(g, comp.load_vector(lam, state))
    return np.concatenate([R, g[:, 12:].ravel()])


def check_model_tangent(model, state: State | None = None, lam: float = 1.0,
                        h: float = 1e-6) -> float:
    """Largest relative difference of the model tangent and central FD.

    The unknowns are all nodal increments ``[dr, dtheta]`` (rotations
    updated multiplicatively, as in the solver) and all element unknowns; the
    residual is the assembled nodal residual (internal minus external forces)
    followed by the element equations. Interfaces act through the condensed
    system and are checked by :func:`check_reduced_tangent`.

    Parameters
    ----------
    model : Model
    state : State, optional
        Default: the initial state.
    lam : float
        Load factor.
    h : float
        Finite-difference step.

    Returns
    -------
    float
        ``max |K - K_fd| / max |K_fd|``.
    """
    comp = _Compiled(model)
    state = comp.initial if state is None else state
    nd = model.ndofs
    ne = model.nelems
    _, J = comp.equations(state, lam)
    n_un = nd + 12 * ne
    K = np.zeros((n_un, n_un))
    ed = comp.edofs
    rows_x = ed
    rows_y = nd + 12 * np.arange(ne)[:, None] + np.arange(12)
    loc = np.concatenate([rows_x, rows_y], axis=1)
    for e in range(ne):
        K[np.ix_(loc[e], loc[e])] += J[e]
    if comp.follower_nodes.size:
        Kf = comp.follower_tangent(state, lam)
        for i, node in enumerate(comp.follower_nodes):
            d = 6 * node + np.arange(6)
            K[np.ix_(d, d)] += Kf[i]
    Kfd = np.zeros_like(K)
    for k in range(n_un):
        cols = []
        for sgn in (1.0, -1.0):
            dx = np.zeros(nd)
            dy = np.zeros(12 * ne)
            if k < nd:
                dx[k] = sgn * h
            else:
                dy[k - nd] = sgn * h
            s = apply_increment(state, dx.reshape(-1, 6).T, dy.reshape(-1, 12).T)
            cols.append(_full_residual(comp, s, lam))
        Kfd[:, k] = (cols[0] - cols[1]) / (2.0 * h)
    return float(np.abs(K - Kfd).max() / np.abs(Kfd).max())


def rigid_motion_residual(model, rotation_vector, translation) -> float:
    """Residual of the unloaded model moved rigidly from its initial state.

    Returns the largest absolute entry of the element equations and nodal
    residual (external loads switched off), relative to the largest
    section stiffness; zero (to round-off) for an objective element.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.arc_mesh(1.0, 1.0, 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> rigid_motion_residual(sr.Model([beam]), [0.3, -2.0, 1.0], [1, 2, 3]) < 1e-12
    True
    """
    comp = _Compiled(model)
    s0 = comp.initial
    q = rot.from_rotation_vector(np.asarray(rotation_vector, dtype=float))
    pos = rot.rotate(q[:, None], s0.positions) + np.asarray(translation, float)[:, None]
    quat = rot.multiply(q[:, None], s0.quaternions)
    s = State(pos, quat, s0.strains, s0.curvatures, s0.forces, s0.moments)
    r = _full_residual(comp, s, 0.0)
    return float(np.abs(r).max())


def _solve_elements(comp: _Compiled, state: State, lam: float, iterations: int = 30) -> State:
    """Solve the element equations for the element unknowns at fixed nodes."""
    for _ in range(iterations):
        g, _, _, X = comp.element_system(state, lam)
        if np.abs(g[:, 12:]).max() < 1e-13 * max(1.0, np.abs(g).max()):
            break
        dy = -X[:, :, 12]
        state = apply_increment(state, np.zeros((6, state.positions.shape[1])), dy.T)
    return state


def _reduced_system(comp: _Compiled, state: State, lam: float):
    # copies: the compiled kernel writes into the same arrays on its next call
    g, K, _, X = (a.copy() for a in comp.element_system(state, lam))
    R = comp.nodal_residual(g, comp.load_vector(lam, state))
    groups, _, _ = comp.interface_terms(state, X, None, K, R)
    if comp.follower_nodes.size:
        groups.insert(1, (comp.follower_dofs, comp.follower_tangent(state, lam)))
    return R, groups


def check_reduced_tangent(model, state: State | None = None, lam: float = 1.0,
                          h: float = 1e-6) -> float:
    """Condensed tangent against finite differences of the reduced residual.

    The reduced residual is the nodal residual (beams, interfaces, loads)
    with the element unknowns eliminated exactly: for each perturbed nodal
    state the element equations are solved again. Its derivative is what the
    6-per-node Newton system uses, so this checks the condensation and every
    interface term together.

    Returns
    -------
    float
        ``max |K - K_fd| / max |K_fd|`` over all dofs.
    """
    comp = _Compiled(model)
    state = _solve_elements(comp, comp.initial if state is None else state, lam)
    nd = model.ndofs
    _, groups = _reduced_system(comp, state, lam)
    K = np.zeros((nd, nd))
    for dofs, mats in groups:
        mats = np.asarray(mats)
        for e in range(dofs.shape[0]):
            K[np.ix_(dofs[e], dofs[e])] += mats[e]
    Kfd = np.zeros_like(K)
    for k in range(nd):
        cols = []
        for sgn in (1.0, -1.0):
            dx = np.zeros(nd)
            dx[k] = sgn * h
            s = apply_increment(state, dx.reshape(-1, 6).T, np.zeros((12, model.nelems)))
            s = _solve_elements(comp, s, lam)
            cols.append(_reduced_system(comp, s, lam)[0])
        Kfd[:, k] = (cols[0] - cols[1]) / (2.0 * h)
    return float(np.abs(K - Kfd).max() / np.abs(Kfd).max())


def check_law_tangent(law, gaps: np.ndarray, history=None, h: float = 1e-7) -> float:
    """Largest relative difference of a law's ``dt_dgap`` and central FD.

    Parameters
    ----------
    law : traction law (see :mod:`skfem_reissner.laws`)
    gaps : ndarray, shape (m, 3)
    history : optional history of the law
    h : float
        Finite-difference step (scaled by max(1, |gap|)).

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.laws import Linear
    >>> check_law_tangent(Linear([1.0, 2.0, 3.0]), np.ones((2, 3))) < 1e-8
    True
    """
    gaps = np.asarray(gaps, dtype=float)
    _, dt = law.traction(gaps, history)
    step = h * np.maximum(1.0, np.linalg.norm(gaps, axis=1))
    fd = np.zeros_like(dt)
    for j in range(3):
        e = np.zeros(3)
        e[j] = 1.0
        tp, _ = law.traction(gaps + step[:, None] * e, history)
        tm, _ = law.traction(gaps - step[:, None] * e, history)
        fd[:, :, j] = (tp - tm) / (2.0 * step[:, None])
    return float(np.abs(dt - fd).max() / max(np.abs(fd).max(), 1e-300))
