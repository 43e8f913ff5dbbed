"""Conformance checks that users can run on their own models and sections.

* :func:`check_element_tangent`: the compiled element's condensed tangent
  against central finite differences of its residual, on any state.
* :func:`check_model_tangent`: the whole model (elements, interior loads,
  follower forces) against finite differences, with the multiplicative
  rotation update used by the solver.
* :func:`check_reduced_tangent`: the condensed tangent with the interfaces,
  the element unknowns solved again at each perturbed state.
* :func:`rigid_motion_residual`: the residual of a rigidly moved unloaded
  model, which must vanish for an objective formulation.
"""

from __future__ import annotations

import numpy as np

from .beam import element as element_kernels
from .beam.geometry import ElementGeometry, closure_rank_loss
from .math import rotations as rot
from .solvers.state import State, apply_increment
from .solvers.system import DiscreteSystem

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


def _condense(J: np.ndarray, locked: np.ndarray, compliance: np.ndarray):
    """``K = J_xx - J_xy J_yy^-1 J_yx`` and ``X = J_yy^-1 J_yx`` of (n, 24, 24)
    tangents, with the compliance of the compiled kernel on the closure rows
    of locked elements (a plain dense solve: the reference of the checks)."""
    Jyy = J[:, 12:, 12:].copy()
    for e in np.flatnonzero(locked):
        Jyy[e, 6:9, 6:9] -= compliance[e, 0] * np.eye(3)
        Jyy[e, 9:12, 9:12] -= compliance[e, 1] * np.eye(3)
    X = np.linalg.solve(Jyy, J[:, 12:, :12])
    return J[:, :12, :12] - J[:, :12, 12:] @ X, X


def _compliance(geometry: ElementGeometry, C_N: np.ndarray, C_M: np.ndarray) -> np.ndarray:
    """The closure compliance of locked elements, as the solver sets it."""
    n = geometry.length.size
    C_N = np.broadcast_to(C_N, (n, 3, 3))
    C_M = np.broadcast_to(C_M, (n, 3, 3))
    return 1e-8 * geometry.length[:, None] / np.stack(
        [np.linalg.norm(C_N, axis=(1, 2)), np.linalg.norm(C_M, axis=(1, 2))], axis=1)


def check_element_tangent(
    geometry: ElementGeometry,
    C_N: np.ndarray,
    C_M: np.ndarray,
    state: dict,
    h: float = 1e-6,
) -> float:
    """Condensed element tangent of the compiled kernel against central FD.

    The compiled kernel (:func:`~skfem_reissner.beam.element.element_system`)
    returns the element residual ``g`` (24 rows) and, condensed, the nodal
    element matrix ``K`` and the recovery matrix ``X``; it forms no 24 x 24
    tangent. This check differentiates ``g`` by central differences (the
    rotations by spins, as the solver updates them) and condenses that
    tangent by a dense solve: ``K`` and ``X`` must match it.

    Parameters
    ----------
    geometry : ElementGeometry
    C_N, C_M : ndarray, shape (3, 3) or (n, 3, 3)
    state : dict
        Batch-first arrays ``r_a, q_a, r_b, q_b`` (end positions and
        quaternions), ``strain, curvature`` (material basis, or the global
        strain for elements with ``geometry.global_strain``) and ``force,
        moment`` (the multipliers: force and moment at end b, global basis).
    h : float
        Step of the central differences (rotations: spin angle).

    Returns
    -------
    float
        The larger of ``max |K - K_fd| / max |K_fd|`` and the same for the
        strain and multiplier columns ``X[..., :12]``.

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.beam.geometry import ElementGeometry
    >>> g = ElementGeometry(np.ones(1), np.array([[0.1, 0.2, 0.3]]), np.zeros((1, 3)))
    >>> s = dict(r_a=np.zeros((1, 3)), q_a=np.array([[1.0, 0, 0, 0]]),
    ...          r_b=np.array([[1.0, 0.1, 0]]), q_b=np.array([[1.0, 0, 0, 0]]),
    ...          strain=np.zeros((1, 3)), curvature=np.zeros((1, 3)),
    ...          force=np.array([[1.0, 2, 3]]), moment=np.array([[0.5, 0, 1]]))
    >>> check_element_tangent(g, np.eye(3), np.eye(3), s) < 1e-7
    True
    """
    names = ["r_a", "q_a", "r_b", "q_b", "strain", "curvature", "force", "moment"]
    locked = closure_rank_loss(geometry, state["curvature"])
    compliance = _compliance(geometry, C_N, C_M)

    def run(st):
        out = element_kernels.element_system(geometry, C_N, C_M, *(st[k] for k in names),
                                          locked, compliance)
        return [a.copy() for a in out]

    _, K, _, X = run(state)
    n = geometry.length.size
    Jfd = np.zeros((n, 24, 24))
    for k in range(24):
        gp = run(_perturb_local(state, k, h))[0]
        gm = run(_perturb_local(state, k, -h))[0]
        Jfd[:, :, k] = (gp - gm) / (2.0 * h)
    Kfd, Xfd = _condense(Jfd, locked, compliance)
    return float(max(np.abs(K - Kfd).max() / np.abs(Kfd).max(),
                     np.abs(X[..., :12] - Xfd).max() / np.abs(Xfd).max()))


def _full_residual(comp: DiscreteSystem, state: State, lam: float) -> np.ndarray:
    g = comp.element_system(state, lam)[0].copy()
    R = comp.nodal_residual(g, comp.load_vector(lam, state))
    return np.concatenate([R, g[:, 12:].ravel()])


def check_model_tangent(model, state: State | None = None, lam: float = 1.0,
                        h: float = 1e-6) -> float:
    """Condensed model tangent against the condensation of central FD.

    The unknowns are all nodal increments ``[dr, dtheta]`` (rotations
    updated multiplicatively, as in the solver) and all element unknowns; the
    residual is the assembled nodal residual (internal minus external forces)
    followed by the element equations, both from the compiled kernel. Its
    central-difference tangent, condensed on the nodal unknowns by a dense
    solve, must match the matrix the solver assembles (the compiled element
    matrices, interior loads included, and the follower-load tangent).
    Interfaces act through the condensed system and are checked by
    :func:`check_reduced_tangent`.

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
        ``max |K - K_fd| / max |K_fd|`` over the nodal dofs.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.arc_mesh(1.0, 1.0, 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam])
    >>> model.distributed_force(beam, [0.0, 0.0, 0.5])
    >>> check_model_tangent(model) < 1e-6
    True
    """
    comp = DiscreteSystem(model)
    state = comp.initial if state is None else state
    nd = model.ndofs
    ne = model.nelems
    K = np.zeros((nd, nd))
    Ke = comp.element_system(state, lam)[1]
    for e in range(ne):
        K[np.ix_(comp.edofs[e], comp.edofs[e])] += Ke[e]
    if comp.follower_nodes.size:
        Kf = comp.follower_tangent(state, lam)
        for i, node in enumerate(comp.follower_nodes):
            d = 6 * node + np.arange(6)
            K[np.ix_(d, d)] += Kf[i]
    for dofs, mats in comp.form_load_groups(state, lam):
        for e in range(dofs.shape[0]):
            K[np.ix_(dofs[e], dofs[e])] += mats[e]
    n_un = nd + 12 * ne
    Jfd = np.zeros((n_un, n_un))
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
        Jfd[:, k] = (cols[0] - cols[1]) / (2.0 * h)
    Jyy = Jfd[nd:, nd:].copy()
    locked = closure_rank_loss(comp.geometry, state.curvatures.T)
    for e in np.flatnonzero(locked):
        d = nd + 12 * e + np.arange(6, 12)
        Jyy[d - nd, d - nd] -= np.repeat(comp.compliance[e], 3)
    Kfd = Jfd[:nd, :nd] - Jfd[:nd, nd:] @ np.linalg.solve(Jyy, Jfd[nd:, :nd])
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
    comp = DiscreteSystem(model)
    s0 = comp.initial
    q = rot.from_rotation_vector(np.asarray(rotation_vector, dtype=float))
    pos = rot.rotate(q[:, None], s0.positions) + np.asarray(translation, float)[:, None]
    quat = rot.multiply(q[:, None], s0.quaternions)
    s = State(pos, quat, s0.strains, s0.curvatures, s0.forces, s0.moments)
    r = _full_residual(comp, s, 0.0)
    return float(np.abs(r).max())


def _solve_elements(comp: DiscreteSystem, state: State, lam: float, iterations: int = 30) -> State:
    """Solve the element equations for the element unknowns at fixed nodes."""
    for _ in range(iterations):
        g, _, _, X = comp.element_system(state, lam)
        if np.abs(g[:, 12:]).max() < 1e-13 * max(1.0, np.abs(g).max()):
            break
        dy = -X[:, :, 12]
        state = apply_increment(state, np.zeros((6, state.positions.shape[1])), dy.T)
    return state


def _reduced_system(comp: DiscreteSystem, state: State, lam: float, form_tangents: bool = True):
    # copies: the compiled kernel writes into the same arrays on its next call
    g, K, _, X = (a.copy() for a in comp.element_system(state, lam))
    R = comp.nodal_residual(g, comp.load_vector(lam, state))
    groups, _, _ = comp.interface_terms(state, X, None, K, R)
    if comp.follower_nodes.size:
        groups.insert(1, (comp.follower_dofs, comp.follower_tangent(state, lam)))
    if comp.form_loads and form_tangents:
        groups += comp.form_load_groups(state, lam)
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
    comp = DiscreteSystem(model)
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
            cols.append(_reduced_system(comp, s, lam, form_tangents=False)[0])
        Kfd[:, k] = (cols[0] - cols[1]) / (2.0 * h)
    return float(np.abs(K - Kfd).max() / np.abs(Kfd).max())


def check_law_tangent(law, gaps: np.ndarray, history=None, h: float = 1e-7) -> float:
    """Largest relative difference of a law's ``dt_dgap`` and central FD.

    Parameters
    ----------
    law : traction law (see :mod:`skfem_reissner.interface.laws`)
    gaps : ndarray, shape (m, 3)
    history : optional history of the law
    h : float
        Finite-difference step (scaled by max(1, |gap|)).

    Examples
    --------
    >>> import numpy as np
    >>> from skfem_reissner.interface.laws import Linear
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
