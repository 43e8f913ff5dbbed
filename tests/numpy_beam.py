"""The numpy beam element: the oracle of the compiled kernel's tests.

The solver runs the compiled element kernel only
(:func:`skfem_reissner.beam.element.element_system`, distributed loads and
the global strain basis included). These batched numpy functions are the
former reference implementation, written from the formulation in
:mod:`skfem_reissner.beam.geometry` with the full 24 x 24 tangent: the tests
compare the compiled kernel with them, and check them in turn against finite
differences (:func:`fd_element_tangent`) and closed forms. Arrays are batch
first (vectors (n, 3), quaternions (n, 4), matrices (n, 3, 3)).
"""

from __future__ import annotations

import numpy as np

from skfem_reissner.beam.geometry import (
    _E1,
    _I3,
    ElementGeometry,
    _mT,
    _mtv,
    _mv,
    _tr,
    closure_rank_loss,
    lock_weight,
    skew_b,
)
from skfem_reissner.math import rotations as rot
from skfem_reissner.testing import _perturb_local  # the same perturbation as the compiled check

__all__ = ["condense", "element_equations", "fd_element_tangent", "interior_point_kinematics",
           "interior_point_load"]


def element_equations(
    geometry: ElementGeometry,
    C_N: np.ndarray,
    C_M: np.ndarray,
    r_a: np.ndarray,
    q_a: np.ndarray,
    r_b: np.ndarray,
    q_b: np.ndarray,
    strain: np.ndarray,
    curvature: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    tangent: bool = True,
    locked: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Residual and consistent tangent of the element equations.

    Parameters
    ----------
    geometry : ElementGeometry
        Reference data of the n elements.
    C_N, C_M : ndarray, shape (3, 3) or (n, 3, 3)
        Translational and rotational section stiffness (material basis).
    r_a, r_b : ndarray, shape (n, 3)
        Current end positions (global basis).
    q_a, q_b : ndarray, shape (n, 4)
        Current end quaternions.
    strain : ndarray, shape (n, 3)
        Translational strain ``Gamma`` (material basis).
    curvature : ndarray, shape (n, 3)
        Curvature change ``kappa`` (material basis).
    force, moment : ndarray, shape (n, 3)
        Multipliers ``N, M``: force and moment at end b (global basis).
    tangent : bool
        Also return the tangent.
    locked : ndarray of bool, shape (n,), optional
        Elements wound by (nearly) a multiple of 2 pi (default:
        :func:`closure_rank_loss`); their ``kappa`` rows normal to ``phi``
        blend in the end-moment form of the constitutive law (see
        :func:`closure_rank_loss`).

    Returns
    -------
    g : ndarray, shape (n, 24)
        Residual, ordered ``[r_a, theta_a, r_b, theta_b, Gamma, kappa, N, M]``:
        the nodal rows are the element's forces on its nodes (global basis),
        the ``Gamma, kappa`` rows the weak constitutive law, the ``N, M`` rows
        the closure conditions.
    J : ndarray, shape (n, 24, 24) or None
        Derivative of ``g`` with respect to ``[dr_a, dtheta_a, dr_b,
        dtheta_b, dGamma, dkappa, dN, dM]`` (spatial spins).
    """
    n = r_a.shape[0]
    L = geometry.length
    Lc = L[:, None]
    Lm = L[:, None, None]
    e = _E1 + geometry.chord_offset
    phi = Lc * (curvature + geometry.curvature)
    gl = geometry.strain_is_global()
    anyg = bool(np.any(gl))
    mat = (~gl)[:, None]
    a = e + np.where(mat, strain, 0.0)

    Ra = _mT(rot.to_matrix(q_a.T))
    T = _mT(rot.tangent_map(phi.T))
    w = np.einsum("nij,njk,nk->ni", Ra, T, a)
    p = rot.multiply(q_a.T, rot.from_rotation_vector(phi.T))
    eq = rot.multiply(q_b.T, rot.conjugate(p))
    eq = np.where(eq[0] < 0.0, -eq, eq)
    we = eq[0]
    ve = _mT(eq[1:])
    ybar = _mtv(Ra, force)
    # P^T M with P = w_e I - [v_e]
    u = we[:, None] * moment + np.cross(ve, moment)
    Re = _mT(rot.to_matrix(eq))
    z = _mtv(Re, u)
    mbar = _mtv(Ra, z)
    D = _mT(rot.tangent_map_derivative(phi.T, a.T))

    g = np.empty((n, 24))
    g[:, 0:3] = -force
    g[:, 3:6] = Lc * np.cross(force, w) - z
    g[:, 6:9] = force
    g[:, 9:12] = u
    g[:, 12:15] = Lc * (_mv(np.broadcast_to(C_N, (n, 3, 3)), strain) - _mtv(T, ybar))
    g[:, 15:18] = Lc * (
        _mv(np.broadcast_to(C_M, (n, 3, 3)), curvature)
        - Lc * _mtv(D, ybar)
        - _mtv(T, mbar)
    )
    g[:, 18:21] = r_b - r_a - Lc * w
    g[:, 21:24] = 2.0 * ve
    if anyg:
        # global-basis strain: energy L/2 gamma . R_m C_N R_m^T gamma with the
        # mid-element rotation R_m = R_a exp(phi/2), closure - L gamma
        ix = np.flatnonzero(gl)
        gm = _global_strain_terms(L[ix], phi[ix], Ra[ix], strain[ix],
                                  np.broadcast_to(C_N, (n, 3, 3))[ix], tangent)
        g[ix, 12:15] = Lc[ix] * (gm["Nm"] - force[ix])
        g[ix, 3:6] += Lc[ix] * gm["v"]
        g[ix, 15:18] += Lc[ix] * _mtv(gm["Smk"], gm["v"])
        g[ix, 18:21] -= Lc[ix] * strain[ix]
    if locked is None:
        locked = closure_rank_loss(geometry, curvature)
    il = np.flatnonzero(locked)
    if il.size:
        lk = _locked_rows(L[il], phi[il], np.broadcast_to(C_M, (n, 3, 3))[il], Ra[il],
                          r_b[il] - r_a[il], curvature[il], force[il], moment[il],
                          g[il, 15:18])
        g[il, 15:18] += lk["chi"][:, None] * _mv(lk["P"], lk["e"])
    if not tangent:
        return g, None

    I3 = np.broadcast_to(_I3, (n, 3, 3))
    P = we[:, None, None] * I3 - skew_b(ve)
    PT = _tr(P)
    Sw = skew_b(w)
    SN = skew_b(force)
    Sz = skew_b(z)
    RaT = _tr(Ra)
    ReT = _tr(Re)
    TT = _tr(T)
    RaD = Ra @ D
    RaT_ = Ra @ T
    Qk = Lm * (Re @ RaT_)
    Z = -0.5 * (moment[:, :, None] * ve[:, None, :] + skew_b(moment) @ P)
    Y = ReT @ (skew_b(u) + Z)
    Dm_y = _mT(rot.tangent_map_derivative(-phi.T, ybar.T))
    Dm_m = _mT(rot.tangent_map_derivative(-phi.T, mbar.T))
    H = _mT(rot.tangent_map_second_derivative(phi.T, a.T, ybar.T))
    TtRaT = TT @ RaT
    TtRaTY = TtRaT @ Y

    J = np.zeros((n, 24, 24))
    ra, ta, rb, tb = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
    sG, sk, sN, sM = slice(12, 15), slice(15, 18), slice(18, 21), slice(21, 24)
    # nodal rows
    J[:, ra, sN] = -I3
    J[:, rb, sN] = I3
    J[:, tb, tb] = Z
    J[:, tb, ta] = -Z @ Re
    J[:, tb, sk] = -Z @ Qk
    J[:, tb, sM] = PT
    J[:, ta, sN] = -Lm * Sw
    J[:, ta, ta] = -Lm * (SN @ Sw) + Y @ Re
    J[:, ta, sk] = Lm * Lm * (SN @ RaD) + Y @ Qk
    J[:, ta, sG] = Lm * (SN @ RaT_)
    J[:, ta, tb] = -Y
    J[:, ta, sM] = -ReT @ PT
    # constitutive rows
    J[:, sG, sG] = Lm * np.broadcast_to(C_N, (n, 3, 3))
    J[:, sG, sk] = Lm * Lm * Dm_y
    J[:, sG, sN] = -Lm * TtRaT
    J[:, sG, ta] = -Lm * (TtRaT @ SN)
    J[:, sk, sk] = (
        Lm * np.broadcast_to(C_M, (n, 3, 3))
        - Lm**3 * H
        + Lm * Lm * Dm_m
        + Lm * (TtRaTY @ Qk)
    )
    J[:, sk, sG] = Lm * Lm * _tr(Dm_y)
    J[:, sk, sN] = -Lm * Lm * (_tr(D) @ RaT)
    J[:, sk, ta] = -Lm * Lm * (_tr(D) @ RaT @ SN) - Lm * (TtRaT @ Sz - TtRaTY @ Re)
    J[:, sk, tb] = -Lm * TtRaTY
    J[:, sk, sM] = -Lm * (TtRaT @ ReT @ PT)
    # closure rows
    J[:, sN, rb] = I3
    J[:, sN, ra] = -I3
    J[:, sN, ta] = Lm * Sw
    J[:, sN, sk] = -Lm * Lm * RaD
    J[:, sN, sG] = -Lm * RaT_
    J[:, sM, tb] = P
    J[:, sM, ta] = -P @ Re
    J[:, sM, sk] = -P @ Qk
    if anyg:
        Li = Lm[ix]
        I3g = np.broadcast_to(_I3, (ix.size, 3, 3))
        A, B1, Smk = gm["A"], gm["B1"], gm["Smk"]
        SmkT = _tr(Smk)
        GA = -skew_b(strain[ix]) @ A
        J[ix, sG, sG] = Li * gm["Km"]
        J[ix, sG, sk] = Li * (A @ Smk)
        J[ix, sG, sN] = -Li * I3g
        J[ix, sG, ta] = Li * A
        J[ix, sk, sG] = Li * (SmkT @ B1)
        J[ix, ta, sG] = Li * B1
        J[ix, sN, sG] = -Li * I3g
        J[ix, ta, ta] += Li * GA
        J[ix, ta, sk] += Li * (GA @ Smk)
        J[ix, sk, ta] += Li * (gm["dSv_ta"] + SmkT @ GA)
        J[ix, sk, sk] += Li * (gm["dSv_k"] + SmkT @ GA @ Smk)
    if il.size:
        # kappa rows of locked elements: w + chi P (s - w), P = I - n n^T
        chi = lk["chi"][:, None, None]
        Js = lk["Js"]  # derivative of s, (m, 3, 24)
        Jw = J[il, sk, :]
        Jr = Jw + chi * (lk["P"] @ (Js - Jw))
        Jr[:, :, sk] += chi * lk["dP"] + _mv(lk["P"], lk["e"])[:, :, None] * lk["dchi"][:, None, :]
        J[il, sk, :] = Jr
    return g, J


def _locked_rows(L, phi, C_M, Ra, d, kappa, N, M, w):
    """Constitutive rows of elements wound by a multiple of 2 pi (batch first).

    ``s = L (C_M kappa - R_a^T Mbar)``, ``Mbar = M + (r_b - r_a) x N / 2``:
    the constitutive law at the end sections (both have the rotation ``R_a``
    at a full turn) with the mean of the end moments. The rows used are
    ``w + chi P (s - w)`` (``w`` the weak rows, ``P = I - n n^T``, ``n = phi
    / |phi|``, ``chi`` from :func:`lock_weight`); returns ``P``, ``e = s -
    w``, the derivative ``Js`` of ``s`` (m, 3, 24), ``dP`` the derivative of
    ``P e`` with respect to kappa at fixed ``e``, ``chi`` and its derivative
    ``dchi`` with respect to kappa.
    """
    m = L.size
    Lm = L[:, None, None]
    t = np.linalg.norm(phi, axis=1)
    nv = phi / t[:, None]
    P = np.eye(3) - nv[:, :, None] * nv[:, None, :]
    Mbar = M + 0.5 * np.cross(d, N)
    RaT = _tr(Ra)
    s = L[:, None] * (_mv(C_M, kappa) - _mtv(Ra, Mbar))
    e = s - w
    Js = np.zeros((m, 3, 24))
    SNh = 0.5 * Lm * (RaT @ skew_b(N))
    Js[:, :, 0:3] = -SNh
    Js[:, :, 3:6] = -Lm * (RaT @ skew_b(Mbar))
    Js[:, :, 6:9] = SNh
    Js[:, :, 15:18] = Lm * C_M
    Js[:, :, 18:21] = -0.5 * Lm * (RaT @ skew_b(d))
    Js[:, :, 21:24] = -Lm * RaT
    # d(P e) / dkappa at fixed e: dP = -(dn n^T + n dn^T), dn = L/t P dkappa
    c = np.einsum("ni,ni->n", nv, e)
    dP = -(L / t)[:, None, None] * (
        (c[:, None, None] * np.eye(3) + nv[:, :, None] * e[:, None, :]) @ P)
    chi, dchi_dt = lock_weight(t)
    return {"P": P, "e": e, "Js": Js, "dP": dP, "chi": chi,
            "dchi": (dchi_dt * L)[:, None] * nv}


def _global_strain_terms(L, phi, Ra, gamma, C_N, tangent):
    """Energy terms of the global-basis strain variant (per element, batch first).

    With ``R_m = R_a exp(phi/2)``, ``K_m = R_m C_N R_m^T``, ``N_m = K_m gamma``,
    ``v = N_m x gamma`` and the spin of the mid-section
    ``dtheta_m = dtheta_a + Smk dkappa``, ``Smk = L/2 R_a T(phi/2)``: the
    energy gradient is ``L N_m`` (gamma), ``L v`` (theta_a), ``L Smk^T v``
    (kappa); the blocks below are its derivatives.
    """
    half = 0.5 * phi
    Lh = (0.5 * L)[:, None, None]
    Rm = Ra @ _mT(rot.exp_matrix(half.T))
    Km = Rm @ C_N @ _tr(Rm)
    Nm = _mv(Km, gamma)
    v = np.cross(Nm, gamma)
    Th = _mT(rot.tangent_map(half.T))
    Smk = Lh * (Ra @ Th)
    out = {"Nm": Nm, "v": v, "Smk": Smk}
    if not tangent:
        return out
    Sg = skew_b(gamma)
    SN = skew_b(Nm)
    out["Km"] = Km
    out["A"] = Km @ Sg - SN  # dN_m / dtheta_m
    out["B1"] = -Sg @ Km + SN  # d v / d gamma
    yv = _mtv(Ra, v)
    ThT = _tr(Th)
    out["dSv_ta"] = Lh * (ThT @ _tr(Ra) @ skew_b(v))
    out["dSv_k"] = -Lh * Lh * _mT(rot.tangent_map_derivative(-half.T, yv.T))
    return out


def condense(
    g: np.ndarray,
    J: np.ndarray,
    regularize: np.ndarray | None = None,
    compliance: np.ndarray | None = None,
    rate: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """Static condensation of the element unknowns from one Newton step.

    Solves ``J_yy dy = -(g_y + J_yx dx)`` for the element unknowns and
    returns the nodal element matrix and right-hand side.

    Parameters
    ----------
    g : ndarray, shape (n, 24)
    J : ndarray, shape (n, 24, 24)
    regularize : ndarray of bool, shape (n,), optional
        Locked elements, whose closure map is (nearly) singular (see
        :func:`closure_rank_loss`; their rows in ``g`` and ``J`` are already
        those of :func:`element_equations` for locked elements).
    compliance : ndarray, shape (n, 2), optional
        Compliance added to the force and moment closure rows of those
        elements (length / stiffness units).
    rate : ndarray, shape (n, 24), optional
        Derivative of ``g`` with respect to the load factor, condensed in the
        same solve: ``f_rate`` and ``Z`` are then returned too.

    Returns
    -------
    K : ndarray, shape (n, 12, 12)
        ``J_xx - J_xy J_yy^{-1} J_yx``.
    f : ndarray, shape (n, 12)
        ``g_x - J_xy J_yy^{-1} g_y``.
    X : ndarray, shape (n, 12, 13)
        ``J_yy^{-1} [J_yx, g_y]`` for the recovery
        ``dy = -(X[..., 12] + X[..., :12] @ dx)``.
    f_rate : ndarray, shape (n, 12)
        With ``rate``: ``rate_x - J_xy J_yy^{-1} rate_y``.
    Z : ndarray, shape (n, 12)
        With ``rate``: ``J_yy^{-1} rate_y``.
    """
    Jyy = J[:, 12:, 12:]
    if regularize is not None and np.any(regularize):
        # perturbed Lagrangian on the closure rows of locked elements: these
        # are wound by (nearly) a multiple of 2 pi, where T(phi) loses rank
        # in the plane normal to phi and the element locks the two end
        # rotations normal to phi (infinite stiffness). The end-moment
        # kappa rows of element_equations remove the free tilt of the
        # curvature axis, but not this rank loss of the closure rows: a tiny
        # compliance keeps the linear step finite (the same for any axis:
        # a multiple of the identity on the force and on the moment rows).
        # The residual, and so the solution, is unchanged.
        Jyy = Jyy.copy()
        idx = np.flatnonzero(regularize)
        scale_N = compliance[idx, 0][:, None]
        scale_M = compliance[idx, 1][:, None]
        d = np.arange(6, 12)
        Jyy[idx[:, None], d[:3], d[:3]] -= scale_N
        Jyy[idx[:, None], d[3:], d[3:]] -= scale_M
    columns = [J[:, 12:, :12], g[:, 12:, None]]
    if rate is not None:
        columns.append(rate[:, 12:, None])
    X = np.linalg.solve(Jyy, np.concatenate(columns, axis=2))
    Jxy = J[:, :12, 12:]
    K = J[:, :12, :12] - Jxy @ X[:, :, :12]
    f = g[:, :12] - np.einsum("nij,nj->ni", Jxy, X[:, :, 12])
    if rate is None:
        return K, f, X
    Z = X[:, :, 13]
    return K, f, X[:, :, :13], rate[:, :12] - np.einsum("nij,nj->ni", Jxy, Z), Z


def interior_point_kinematics(
    geometry: ElementGeometry,
    elements: np.ndarray,
    xi: np.ndarray,
    offset: np.ndarray,
    r_a: np.ndarray,
    q_a: np.ndarray,
    strain: np.ndarray,
    curvature: np.ndarray,
) -> dict[str, np.ndarray]:
    """Position of interior material points and its derivative.

    A point sits at arc length ``x = xi L`` from end a of its element, at the
    offset ``s`` (material basis) from the centroid:
    ``p = r_a + x R_a T(x Omega) (E1 + c + Gamma) + R_a exp(x Omega) s``.

    Parameters
    ----------
    geometry : ElementGeometry
        Reference data of all elements.
    elements : ndarray of int, shape (m,)
        Element of each point.
    xi : ndarray, shape (m,)
        Position along the element, 0 at end a, 1 at end b.
    offset : ndarray, shape (m, 3)
        Section offset ``s`` (material basis).
    r_a, q_a, strain, curvature : ndarray, shape (m, 3) / (m, 4)
        State of each point's element (gathered per point).

    Returns
    -------
    dict
        ``p`` (m, 3) positions; ``Jp`` (m, 3, 24) derivative of ``p`` with
        respect to the element's 24 local unknowns (nonzero in the
        ``r_a, theta_a, Gamma, kappa`` columns); intermediate arrays used by
        :func:`interior_point_load`.
    """
    m = elements.size
    L = geometry.length[elements]
    x = xi * L
    xc = x[:, None]
    xm = x[:, None, None]
    Omega = curvature + geometry.curvature[elements]
    phix = xc * Omega
    gl = geometry.strain_is_global(elements)
    a = _E1 + geometry.chord_offset[elements] + np.where(gl[:, None], 0.0, strain)
    Ra = _mT(rot.to_matrix(q_a.T))
    Tx = _mT(rot.tangent_map(phix.T))
    Dx = _mT(rot.tangent_map_derivative(phix.T, a.T))
    Rx = Ra @ _mT(rot.exp_matrix(phix.T))
    ps = _mv(Rx, offset)
    wx = np.einsum("nij,njk,nk->ni", Ra, Tx, a)
    glc = gl[:, None]
    # global-basis strain: r(x) = r_a + x gamma + x R_a T(x Omega) (E1 + c)
    p = r_a + xc * wx + ps + np.where(glc, xc * strain, 0.0)
    RaT_x = Ra @ Tx
    Sps = skew_b(ps)
    Jp = np.zeros((m, 3, 24))
    Jp[:, :, 0:3] = np.eye(3)
    arm = xc * wx + ps  # the part of p - r_a that turns with theta_a
    Jp[:, :, 3:6] = -skew_b(arm)
    Jp[:, :, 12:15] = np.where(gl[:, None, None], xm * np.eye(3), xm * RaT_x)
    Jp[:, :, 15:18] = xm * xm * (Ra @ Dx) - xm * (Sps @ RaT_x)
    return {
        "p": p, "Jp": Jp, "x": x, "phix": phix, "a": a, "Ra": Ra, "Tx": Tx,
        "Dx": Dx, "ps": ps, "RaT_x": RaT_x, "arm": arm, "Rx": Rx, "global": gl,
    }


def interior_point_load(
    kin: dict[str, np.ndarray],
    force: np.ndarray,
    moment: np.ndarray | None = None,
    tangent: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Residual and tangent of dead point loads at interior material points.

    Parameters
    ----------
    kin : dict
        Output of :func:`interior_point_kinematics` for m points.
    force : ndarray, shape (m, 3)
        Force at each point (global basis), e.g. a distributed load times
        its quadrature weight.
    moment : ndarray, shape (m, 3), optional
        Moment at each point (global basis).
    tangent : bool
        Also return the tangent at fixed ``force`` and ``moment``.

    Returns
    -------
    g : ndarray, shape (m, 24)
        Contribution to the element residual (minus the virtual work).
    J : ndarray, shape (m, 24, 24) or None
        Its derivative with respect to the element's local unknowns.
    """
    m = force.shape[0]
    x = kin["x"]
    xc = x[:, None]
    xm = x[:, None, None]
    Ra, Tx, Dx, ps, phix, a = (kin[k] for k in ("Ra", "Tx", "Dx", "ps", "phix", "a"))
    mu = np.zeros((m, 3)) if moment is None else moment
    yf = _mtv(Ra, force)
    nu = np.cross(ps, force) + mu
    ynu = _mtv(Ra, nu)
    g = np.zeros((m, 24))
    g[:, 0:3] = -force
    g[:, 3:6] = -(np.cross(kin["arm"], force) + mu)
    glob = kin["global"][:, None]
    g[:, 12:15] = np.where(glob, -xc * force, -xc * _mtv(Tx, yf))
    g[:, 15:18] = -(xc * xc * _mtv(Dx, yf) + xc * _mtv(Tx, ynu))
    if not tangent:
        return g, None
    Jp = kin["Jp"]
    Sf = skew_b(force)
    Sps = skew_b(ps)
    TxT = _tr(Tx)
    RaT = _tr(Ra)
    Dm_f = _mT(rot.tangent_map_derivative(-phix.T, yf.T))
    Dm_nu = _mT(rot.tangent_map_derivative(-phix.T, ynu.T))
    H = _mT(rot.tangent_map_second_derivative(phix.T, a.T, yf.T))
    J = np.zeros((m, 24, 24))
    # theta_a row: -d[(p - r_a) x f] = [f] d(p - r_a)
    J[:, 3:6, :] = Sf @ Jp
    J[:, 3:6, 0:3] = 0.0
    # the arm does not depend on a global-basis strain
    J[:, 3:6, 12:15] = np.where(kin["global"][:, None, None], 0.0, J[:, 3:6, 12:15])
    # Gamma row (zero at fixed force for the global-basis strain)
    mat3 = ~kin["global"][:, None, None]
    J[:, 12:15, 15:18] = np.where(mat3, xm * xm * Dm_f, 0.0)
    J[:, 12:15, 3:6] = np.where(mat3, -xm * (TxT @ RaT @ Sf), 0.0)
    # kappa row
    dnu_ta = Sf @ Sps
    dnu_k = xm * (dnu_ta @ kin["RaT_x"])
    J[:, 15:18, 15:18] = -(xm**3 * H) + xm * xm * Dm_nu - xm * (TxT @ RaT @ dnu_k)
    J[:, 15:18, 12:15] = np.where(mat3, xm * xm * _tr(Dm_f), 0.0)
    J[:, 15:18, 3:6] = -(
        xm * xm * (_tr(Dx) @ RaT @ Sf)
        + xm * (TxT @ RaT @ skew_b(nu))
        + xm * (TxT @ RaT @ dnu_ta)
    )
    return g, J


def fd_element_tangent(geometry: ElementGeometry, C_N, C_M, state: dict,
                       h: float = 1e-6) -> float:
    """``max |J - J_fd| / max |J_fd|`` of :func:`element_equations` (central
    differences, rotations by spins)."""
    _, J = element_equations(geometry, C_N, C_M, **state)
    Jfd = np.zeros_like(J)
    for k in range(24):
        gp, _ = element_equations(geometry, C_N, C_M, **_perturb_local(state, k, h),
                                  tangent=False)
        gm, _ = element_equations(geometry, C_N, C_M, **_perturb_local(state, k, -h),
                                  tangent=False)
        Jfd[:, :, k] = (gp - gm) / (2.0 * h)
    return float(np.abs(J - Jfd).max() / np.abs(Jfd).max())
