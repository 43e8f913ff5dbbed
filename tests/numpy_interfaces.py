"""The numpy interface passes: the oracle of the compiled ones.

The solver evaluates the interface terms with the compiled passes of
:mod:`skfem_reissner.interface.kernels` only. These numpy versions (formerly
``interfaces.COMPILED = False``) compute the same, with the point tangents
and the end-force correction ``G(mu)`` formed as arrays; the tests compare
both. :func:`contribute` has the signature of
``CompiledInterface.contribute`` (with the interface first), so that a test
can put it in place of the compiled one.
"""

from __future__ import annotations

import numpy as np

from skfem_reissner.beam.geometry import _E1, _mT, _tr, skew_b
from skfem_reissner.interface.kernels import point_kinematics
from skfem_reissner.math import rotations as rot

__all__ = ["contribute"]


def _point_load_tangent(kin: dict[str, np.ndarray], force: np.ndarray) -> np.ndarray:
    """Tangent of dead point forces at interior points, nodal and strain block.

    The leading (m, 18, 18) block (unknowns ``r_a, theta_a, r_b, theta_b,
    Gamma, kappa``) of the tangent of
    ``interior_point_load`` (the numpy oracle in ``tests/numpy_beam.py``) without moments;
    the multiplier rows and columns are zero.
    """
    m = force.shape[0]
    x = kin["x"]
    xm = x[:, None, None]
    x2 = xm * xm
    Ra, Dx, ps, phix, a, RTx = (kin[k] for k in ("Ra", "Dx", "ps", "phix", "a", "RaT_x"))
    yf = np.einsum("nji,nj->ni", Ra, force)
    nu = np.cross(ps, force)
    ynu = np.einsum("nji,nj->ni", Ra, nu)
    Sf = skew_b(force)
    RTxT = _tr(RTx)  # T_x^T R_a^T
    mphi = -phix.T
    Dm_f = _mT(rot.tangent_map_derivative(mphi, yf.T))
    Dm_nu = _mT(rot.tangent_map_derivative(mphi, ynu.T))
    H = _mT(rot.tangent_map_second_derivative(phix.T, a.T, yf.T))
    RTxT_Sf = RTxT @ Sf
    dnu_ta = Sf @ skew_b(ps)
    Jt = np.zeros((m, 18, 18))
    # theta_a row: [f] d(p - r_a)
    Jt[:, 3:6, 3:18] = Sf @ kin["Jp"][:, :, 3:18]
    # Gamma row
    Jt[:, 12:15, 15:18] = x2 * Dm_f
    Jt[:, 12:15, 3:6] = -xm * RTxT_Sf
    # kappa row
    Jt[:, 15:18, 15:18] = -(xm * x2 * H) + x2 * Dm_nu - x2 * (RTxT @ dnu_ta @ RTx)
    Jt[:, 15:18, 12:15] = x2 * _tr(Dm_f)
    Jt[:, 15:18, 3:6] = -(x2 * (_tr(Dx) @ Ra.transpose(0, 2, 1) @ Sf)
                          + xm * (RTxT @ (skew_b(nu) + dnu_ta)))
    return Jt


def _project(Q, X, uel):
    """``Kg = -W^T Q W`` and ``const = W^T Q[:, 12:18] X0`` with ``W = [I; -X1]``."""
    Xu = X[uel, 0:6, :]
    X1u, X0u = Xu[:, :, :12], Xu[:, :, 12]
    X1uT = np.swapaxes(X1u, 1, 2)
    QW = Q[:, :, :12] - Q[:, :, 12:18] @ X1u
    v = np.einsum("nij,nj->ni", Q[:, :, 12:18], X0u)
    return (X1uT @ QW[:, 12:18] - QW[:, :12],
            v[:, :12] - np.einsum("nij,nj->ni", X1uT, v[:, 12:18]))


def _end_force_terms(itf, comp, state, PsTf, J):
    """End-force corrections and their geometric tangent on the interface elements.

    ``mu = B_s^{-T} P_s^T f`` (k, 6) and ``G(mu)`` (k, 18, 18): the
    derivative of the element's nodal and constitutive rows at end forces
    ``mu`` and zero section stiffness, i.e. the leading block of
    ``element_equations`` (the numpy oracle in ``tests/numpy_beam.py``) with
    ``C_N = C_M = 0`` (linear in ``mu``). ``B_s`` (closure rows, strain
    columns) is read from ``J`` when given, else formed here: it is block
    triangular, ``[[-L R_a T, -L^2 R_a D], [0, -P Q_k]]``.
    """
    uel = itf.group.unique
    geom = itf._geo
    L = geom.length
    k = uel.size
    Lc = L[:, None]
    Lm = L[:, None, None]
    phi = Lc * (state.curvatures[:, uel].T + geom.curvature)
    a = _E1 + geom.chord_offset + state.strains[:, uel].T
    qa = state.quaternions[:, comp.ea[uel]]
    qb = state.quaternions[:, comp.eb[uel]]
    Ra = _mT(rot.to_matrix(qa))
    T = _mT(rot.tangent_map(phi.T))
    RaT_ = Ra @ T
    p = rot.multiply(qa, rot.from_rotation_vector(phi.T))
    eq = rot.multiply(qb, rot.conjugate(p))
    eq = np.where(eq[0] < 0.0, -eq, eq)
    we = eq[0]
    ve = eq[1:].T
    P = we[:, None, None] * np.eye(3) - skew_b(ve)
    Re = _mT(rot.to_matrix(eq))
    D = _mT(rot.tangent_map_derivative(phi.T, a.T))
    RaD = Ra @ D
    Qk = Lm * (Re @ RaT_)
    if J is not None:
        Bs = J[uel, 18:24, 12:18]
    else:
        Bs = np.zeros((k, 6, 6))
        Bs[:, :3, :3] = -Lm * RaT_
        Bs[:, :3, 3:] = -Lm * Lm * RaD
        Bs[:, 3:, 3:] = -(P @ Qk)
    mu = np.linalg.solve(np.swapaxes(Bs, 1, 2), PsTf[:, :, None])[:, :, 0]
    force, moment = mu[:, :3], mu[:, 3:]
    w = np.einsum("nij,nj->ni", RaT_, a)
    RaT = _tr(Ra)
    ReT = _tr(Re)
    ybar = np.einsum("nij,nj->ni", RaT, force)
    u = we[:, None] * moment + np.cross(ve, moment)
    z = np.einsum("nij,nj->ni", ReT, u)
    mbar = np.einsum("nij,nj->ni", RaT, z)
    SN = skew_b(force)
    Z = -0.5 * (moment[:, :, None] * ve[:, None, :] + skew_b(moment) @ P)
    Y = ReT @ (skew_b(u) + Z)
    Dm_y = _mT(rot.tangent_map_derivative(-phi.T, ybar.T))
    Dm_m = _mT(rot.tangent_map_derivative(-phi.T, mbar.T))
    H = _mT(rot.tangent_map_second_derivative(phi.T, a.T, ybar.T))
    TtRaT = _tr(RaT_)
    TtRaTY = TtRaT @ Y
    DtRaT = _tr(RaD)
    G = np.zeros((k, 18, 18))
    ta, tb = slice(3, 6), slice(9, 12)
    sG, sk = slice(12, 15), slice(15, 18)
    G[:, tb, tb] = Z
    G[:, tb, ta] = -Z @ Re
    G[:, tb, sk] = -Z @ Qk
    G[:, ta, ta] = -Lm * (SN @ skew_b(w)) + Y @ Re
    G[:, ta, sk] = Lm * Lm * (SN @ RaD) + Y @ Qk
    G[:, ta, sG] = Lm * (SN @ RaT_)
    G[:, ta, tb] = -Y
    G[:, sG, sk] = Lm * Lm * Dm_y
    G[:, sG, ta] = -Lm * (TtRaT @ SN)
    G[:, sk, sk] = -Lm**3 * H + Lm * Lm * Dm_m + Lm * (TtRaTY @ Qk)
    G[:, sk, sG] = Lm * Lm * _tr(Dm_y)
    G[:, sk, ta] = (-Lm * Lm * (DtRaT @ SN)
                    - Lm * (TtRaT @ skew_b(z) - TtRaTY @ Re))
    G[:, sk, tb] = -Lm * TtRaTY
    return mu, G


def _pairs(itf, Jp, X, m, K_G, f_A_G, RxT, Cth):
    """Numpy version of :func:`~skfem_reissner.interface.kernels.pair_terms`."""
    Xp = X[itf._elems, 0:6, :]
    Ps = Jp[:, :, 12:18]
    Pt = Jp[:, :, :12] - Ps @ Xp[:, :, :12]  # total derivative dp/dx
    cp = -np.einsum("nij,nj->ni", Ps, Xp[:, :, 12])  # constant part of dp
    # Pc = [PtA, -PtB]: Delta varies by -Pc dx + dd
    if itf.foundation:
        Pc = Pt
        dd = -cp
    else:
        Pc = np.concatenate([Pt[:m], -Pt[m:]], axis=2)
        dd = cp[m:] - cp[:m]
    DP = K_G @ Pc
    rhs = np.einsum("nij,nj->ni", K_G, dd)
    if RxT is not None:
        St = -RxT @ X[itf.elem_a, 3:6, :12]
        St[:, :, 3:6] += np.eye(3)
        cth = -np.einsum("nij,nj->ni", RxT, X[itf.elem_a, 3:6, 12])
        DP[:, :, :12] -= Cth @ St
        rhs += np.einsum("nij,nj->ni", Cth, cth)
    PcT = np.swapaxes(Pc, 1, 2)
    s = itf._pairing.sum
    return (s(PcT @ DP), s(-np.einsum("nki,nk->ni", Pc, f_A_G)),
            s(-np.einsum("nki,nk->ni", Pc, rhs)))


def contribute(itf, comp, state, X, J, K=None):
    """Residual, tangents and right-hand-side constants of the interface.

    Parameters
    ----------
    comp : the compiled model
    state : State
    X : ndarray, shape (nelems, 12, 13)
        Condensation output of all elements (see ``condense``).
    J : ndarray, shape (nelems, 24, 24), or None
        Element tangents (their closure rows give ``B_s``); when not
        given, ``B_s`` is formed from the state.
    K : ndarray, shape (nelems, 12, 12), optional
        Condensed element matrices. When given, the geometric tangent is
        added to them in place (``geo`` is then empty).

    Returns
    -------
    dict
        ``res`` (npairs, 12 or 24) nodal residual on ``pair_dofs`` (one
        row per element pair); ``pair`` (npairs, 24, 24) or (npairs, 12,
        12) force stiffness on ``pair_dofs`` (an array, or from the
        compiled pass a :class:`~skfem_reissner.linalg.assembly.FactoredBlocks`,
        which the band assembly multiplies out as it sums); ``pair_const``
        (npairs, 12 or 24) residual
        constants of the linear step; ``geo`` and ``const_elem``: lists of
        (element indices, (k, 12, 12) tangents / (k, 12) constants) on the
        element dofs; ``mu``: list of (element indices, (k, 6)) end-force
        corrections ``lambda = lambda' + mu``.
    """
    gap, d, _, kA, _ = itf._gaps(comp, state)
    # the end points' kinematics with their derivative Jp and frames (the
    # compiled point kinematics; these passes read Jp, the compiled ones form
    # what they need themselves)
    e = itf.ends
    kin = point_kinematics(comp.geometry, comp.ea, state, e.elems, e.xi, e.offsets)
    t_law, dt_law = itf.law.traction(gap, itf.history)
    w = itf.weight[:, None]
    if itf.local:
        RA = kA["Rx"]
        t = np.einsum("nij,nj->ni", RA, t_law)
        Kt = RA @ dt_law @ np.swapaxes(RA, 1, 2)
    else:
        t, Kt = t_law, dt_law
    f_A_G = w * t
    K_G = itf.weight[:, None, None] * Kt
    m = itf.npoints
    # both sides at once: points of A, then of B (force -f_A_G), spread on
    # the end points of their elements
    f = f_A_G if itf.foundation else np.concatenate([f_A_G, -f_A_G])
    fe = itf.ends.spread(f)
    # per element: Q = d(P^T f) - G(mu), Kg = -W^T Q W, W = [I; -X1]
    grouping = itf.group
    uel = grouping.unique
    if itf.local:
        # rotation of the frame of A: d(w t) = K_G dd + Cth dtheta_A
        RxT = kA["x"][:, None, None] * kA["RaT_x"]
        Cth = K_G @ skew_b(d) - w[:, :, None] * skew_b(t)
    else:
        RxT = Cth = None
    Ps = kin["Jp"][:, :, 12:18]
    Q = -grouping.sum(_point_load_tangent(kin, fe))
    PsTf = grouping.sum(np.einsum("nik,ni->nk", Ps, fe))
    mu, G = _end_force_terms(itf, comp, state, PsTf, J)
    Q -= G
    Kg, cel = _project(Q, X, uel)
    geo = [(uel, Kg)]
    Jp = itf.ends.interpolate(kin["Jp"][:, :, :18])
    pair, res, const = _pairs(itf, Jp, X, m, K_G, f_A_G, RxT, Cth)
    return {"geo": geo, "const_elem": [(uel, cel)], "mu": [(uel, mu)],
            "pair": pair, "res": res, "pair_const": const}

