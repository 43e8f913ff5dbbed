"""Batched kernels of the strain-based quaternion beam element.

Pure numpy, no scikit-fem. Arrays here are *batch first*: vectors (n, 3),
quaternions (n, 4), matrices (n, 3, 3), so that stacked element matrices can
go straight to :func:`numpy.linalg.solve` and ``@``. The glue in
:mod:`skfem_reissner.model` converts to the component-first layout used at the
scikit-fem boundary.

Formulation (FORMULATION.md section 1)
--------------------------------------
Per element of reference length ``L`` the unknowns are the end positions
``r_a, r_b``, the end quaternions ``q_a, q_b`` (nodal) and the element state
``Gamma, kappa`` (constant strains, *material* basis) with the multipliers
``N, M`` (force and moment at end b, global basis). Inside the element the
rotation is exact for constant curvature,

    q(x) = q_a o exp(x Omega / 2),   Omega = kappa + K0,

and the translational strain is constant in the material basis,
``r'(x) = R(x) (E1 + c + Gamma)``. The element is the stationary point of

    L(...) = L/2 (Gamma . C_N Gamma + kappa . C_M kappa)
             + N . C_r + M . C_q

with the kinematic closure conditions (phi = L Omega)

    C_r = r_b - r_a - L R_a T(phi) (E1 + c + Gamma)      (position closure)
    C_q = 2 vec(q_b o (q_a o exp(phi/2))*)               (rotation closure)

where the quaternion mismatch is taken with non-negative scalar part, so that
the closure vanishes for both quaternions of the same rotation. Because the
strains stay unknowns (updated additively) and the closure is an equation,
``|phi|`` may be any size: an element may be wound by several full turns.
At a multiple of 2 pi the element is *locked*: its ``kappa`` rows normal to
``phi`` come from the end-moment form of the constitutive law, and the
condensation is regularised (:func:`closure_rank_loss` says why).

Stationarity in the element unknowns is the weak constitutive law
``L C_N Gamma = int R^T N dx`` and ``L C_M kappa = int R^T M(x) dx`` with the
equilibrium moment ``M(x) = M + (r_b - r(x)) x N``; stationarity in the nodal
unknowns gives the end forces: ``N, M`` at b and ``-N, -(M + (r_b - r_a) x N)``
at a. Variations of the rotations are spatial spins ``dtheta``
(``q <- exp(dtheta/2) o q``).

The 24 local unknowns are ordered ``x = [r_a, theta_a, r_b, theta_b]`` (nodal,
0:12) and ``y = [Gamma, kappa, N, M]`` (element, 12:24). Each Newton step
condenses ``y`` statically (:func:`condense`), leaving a 12 x 12 nodal
element matrix.

.. note:: Two bases for the constant translational strain
   (``ElementGeometry.global_strain`` per element, ``Beam(strain_basis=...)``):
   the **material** basis above (default: the strain energy does not depend
   on the rotations, and the compiled kernel and the interfaces use it), and
   the **global** basis of the abstract, ``r'(x) = gamma + R(x) (E1 + c)``,
   closure ``C_r = r_b - r_a - L gamma - L R_a T(phi) (E1 + c)``, with the
   energy ``L/2 gamma . R_m C_N R_m^T gamma`` at the mid-element rotation
   ``R_m = R_a exp(phi/2)``. Both are objective and exact for constant
   curvature.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import rotations as rot

__all__ = [
    "ElementGeometry",
    "closure_rank_loss",
    "condense",
    "element_equations",
    "element_geometry",
    "interior_point_kinematics",
    "interior_point_load",
    "lock_weight",
]

_I3 = np.eye(3)
_E1 = np.array([1.0, 0.0, 0.0])

#: Bounds on ``|sin(t/2) / (t/2)|`` (``t = |phi|``) of the locked elements:
#: below ``LOCK_FULL`` the kappa rows normal to ``phi`` are the end-moment
#: form of the constitutive law, up to ``LOCK_BAND`` a blend with the weak
#: form (:func:`lock_weight`), above it the weak form alone.
LOCK_FULL = 1e-3
LOCK_BAND = 1e-2


def _mT(a: np.ndarray) -> np.ndarray:
    """(3, 3, n) -> (n, 3, 3) or (3, n) -> (n, 3)."""
    return np.moveaxis(a, -1, 0)


def skew_b(v: np.ndarray) -> np.ndarray:
    """Batch-first skew matrices, (n, 3) -> (n, 3, 3) with S @ b = v x b."""
    s = np.zeros(v.shape[:-1] + (3, 3))
    s[..., 0, 1] = -v[..., 2]
    s[..., 0, 2] = v[..., 1]
    s[..., 1, 0] = v[..., 2]
    s[..., 1, 2] = -v[..., 0]
    s[..., 2, 0] = -v[..., 1]
    s[..., 2, 1] = v[..., 0]
    return s


def _mv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product (n, 3, 3) @ (n, 3) -> (n, 3)."""
    return np.einsum("nij,nj->ni", A, v)


def _mtv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched transposed product A^T v, (n, 3, 3), (n, 3) -> (n, 3)."""
    return np.einsum("nji,nj->ni", A, v)


def _tr(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


@dataclass(frozen=True)
class ElementGeometry:
    """Reference data of the elements, derived from the initial state.

    Attributes
    ----------
    length : ndarray, shape (n,)
        Reference arc length ``L`` of each element.
    curvature : ndarray, shape (n, 3)
        Initial curvature and twist ``K0`` (material basis).
    chord_offset : ndarray, shape (n, 3)
        The constant ``c`` (material basis) with ``r0_b - r0_a =
        L R0_a T(L K0) (E1 + c)``; zero for arcs with tangent frames.
    global_strain : ndarray of bool, shape (n,), optional
        Elements whose translational strain is constant in the *global*
        basis (the abstract's choice: ``r' = gamma + R(x) (E1 + c)``, energy
        with the mid-element rotation); default: material basis
        (``r' = R(x) (E1 + c + Gamma)``).
    """

    length: np.ndarray
    curvature: np.ndarray
    chord_offset: np.ndarray
    global_strain: np.ndarray | None = None

    def strain_is_global(self, elements: np.ndarray | None = None) -> np.ndarray:
        """Per element (or for ``elements``): translational strain in the global basis."""
        n = self.length.size if elements is None else np.asarray(elements).size
        if self.global_strain is None:
            return np.zeros(n, dtype=bool)
        return self.global_strain if elements is None else self.global_strain[elements]


def element_geometry(
    r_a: np.ndarray, r_b: np.ndarray, q_a: np.ndarray, q_b: np.ndarray
) -> ElementGeometry:
    """Reference length, curvature and chord offset of elements.

    The relative rotation of the end frames fixes ``phi0 = L K0`` (shortest
    branch); the length is chosen so that the chord has the length of the
    constant-curvature arc through the end frames, ``|r0_b - r0_a| =
    L |T(phi0) E1|``, and ``c`` absorbs any misalignment of chord and frames.

    Parameters
    ----------
    r_a, r_b : ndarray, shape (n, 3)
        Initial end positions.
    q_a, q_b : ndarray, shape (n, 4)
        Initial end quaternions.

    Returns
    -------
    ElementGeometry

    Examples
    --------
    >>> import numpy as np
    >>> g = element_geometry(np.zeros((1, 3)), np.array([[2.0, 0, 0]]),
    ...                      np.array([[1.0, 0, 0, 0]]), np.array([[1.0, 0, 0, 0]]))
    >>> float(g.length[0])
    2.0
    """
    rel = rot.multiply(rot.conjugate(q_a.T), q_b.T)
    phi0 = _mT(rot.to_rotation_vector(rel, shortest=True))
    chord_m = _mT(rot.rotate_inverse(q_a.T, (r_b - r_a).T))
    t = _mT(rot.tangent_map_apply(phi0.T, np.broadcast_to(_E1, phi0.shape).T))
    length = np.linalg.norm(chord_m, axis=1) / np.linalg.norm(t, axis=1)
    Tinv = _mT(rot.tangent_map_inverse(phi0.T))
    c = _mv(Tinv, chord_m / length[:, None]) - _E1
    return ElementGeometry(length, phi0 / length[:, None], c)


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


def lock_weight(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weight ``chi`` of the end-moment rows of a locked element, and ``dchi/dt``.

    ``chi = 1`` for ``sigma = |sin(t/2) / (t/2)| <= LOCK_FULL``, 0 for
    ``sigma >= LOCK_BAND`` (the bound of :func:`closure_rank_loss`), a cubic
    smoothstep in ``sigma`` between: the element equations stay
    continuously differentiable in the curvature.

    Examples
    --------
    >>> import numpy as np
    >>> chi, _ = lock_weight(np.array([2 * np.pi, 2 * np.pi * 0.9]))
    >>> chi.tolist()
    [1.0, 0.0]
    """
    t = np.asarray(t, dtype=float)
    h = 2.0 * np.sin(0.5 * t) / t
    dh = np.cos(0.5 * t) / t - h / t
    xi = np.clip((np.abs(h) - LOCK_FULL) / (LOCK_BAND - LOCK_FULL), 0.0, 1.0)
    chi = 1.0 - xi * xi * (3.0 - 2.0 * xi)
    dchi = -6.0 * xi * (1.0 - xi) / (LOCK_BAND - LOCK_FULL) * np.sign(h) * dh
    return chi, dchi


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


def closure_rank_loss(geometry: ElementGeometry, curvature: np.ndarray,
                      tol: float = LOCK_BAND) -> np.ndarray:
    """Elements whose closure map loses rank: ``|phi|`` near a multiple of 2 pi.

    The smallest singular value of ``T(phi)`` is ``sigma = |sin(t/2) /
    (t/2)|``, ``t = |phi|``; it vanishes at ``t = 2 pi k``, ``k >= 1``, in
    the plane normal to ``phi`` (at ``t = 2 pi k``, ``T = n n^T``, ``n =
    phi / t``). Elements with ``sigma < tol`` are *locked*, and two things
    are done for them:

    * **Equations** (:func:`element_equations`). A full turn averages the
      moment normal to the axis out of the weak constitutive law (``int R^T
      dx = L n n^T``), and the closure does not see a tilt of the curvature
      axis at fixed ``|phi|``. For a section isotropic in the plane normal
      to ``n`` the pure-moment solution is then a double root of the element
      equations: two zero singular values of the Jacobian for *every* axis,
      the tilt fixed only by ``1 - cos`` of the tilt angle, i.e. to
      ``sqrt(eps)``. (Moments along G2 or G3 converged only because the
      planar symmetry keeps the null components exactly zero in floating
      point; an axis tilted by 1e-9 did not.) The ``kappa`` rows normal to
      ``phi`` are therefore ``w + chi P (s - w)``: ``w`` the weak rows, ``P
      = I - n n^T``, ``s = L (C_M kappa - R_a^T Mbar)`` the constitutive law
      at the end sections (at a full turn both have the rotation ``R_a``)
      with the mean end moment ``Mbar = M + (r_b - r_a) x N / 2``, and
      ``chi`` (:func:`lock_weight`) 1 for ``sigma <= LOCK_FULL``, blending
      to 0 at ``sigma = LOCK_BAND``. Every constant-curvature pure-moment
      state satisfies both forms, so roll-ups stay exact, and the root is
      simple for any axis. The band is wide enough to hold the Newton
      transients of a locked element (1e-5 relative in ``|phi|`` were seen,
      more than a band of 1e-6), and the blend keeps the equations
      continuously differentiable.
    * **Condensation** (:func:`condense`, ``fast_kernels._element``). The
      closure rows keep their rank loss, so ``J_yy`` stays singular (the
      element locks the end rotations normal to ``n``): a compliance on the
      closure rows keeps the linear step finite, solved by a dense LU.

    Parameters
    ----------
    geometry : ElementGeometry
    curvature : ndarray, shape (n, 3)
        Curvature change ``kappa`` (material basis).
    tol : float
        Threshold on the smallest singular value (default ``LOCK_BAND``).

    Returns
    -------
    ndarray of bool, shape (n,)

    Examples
    --------
    >>> import numpy as np
    >>> g = ElementGeometry(np.ones(2), np.zeros((2, 3)), np.zeros((2, 3)))
    >>> closure_rank_loss(g, np.array([[0, 0, 2 * np.pi], [0, 0, 3.0]])).tolist()
    [True, False]
    """
    phi = geometry.length[:, None] * (curvature + geometry.curvature)
    t = np.sqrt(np.einsum("ni,ni->n", phi, phi))
    return np.abs(np.sinc(t / (2.0 * np.pi))) < tol
