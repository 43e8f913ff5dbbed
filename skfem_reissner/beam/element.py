"""Compiled (numba) element kernel: equations and static condensation fused.

:func:`element_system` computes, element by element in one compiled loop,
exactly what ``element_equations`` (the numpy oracle in ``tests/numpy_beam.py``) (with the
tangent) followed by ``condense`` computes:
the element residual ``g`` (24) and, after condensation of the element
unknowns, the nodal matrix ``K`` (12 x 12), right-hand side ``f`` (12) and
the recovery matrix ``X`` (12 x 13). No 24 x 24 tangent is formed.

The rotation helpers (quaternion product, rotation matrix, exponential,
tangent map ``T``, its derivatives ``D`` and ``H`` and its inverse) are
scalar versions of those in :mod:`skfem_reissner.math.rotations`; they use the
same Taylor coefficients and switch points (taken from that module), so the
two agree to round-off on both sides of every switch.

Condensation
------------
With ``u = [Gamma, kappa]`` and ``v = [N, M]`` the element block of the
tangent is a saddle-point matrix::

    J_yy = [[A, C^T],      C = [[-L R_a T, -L^2 R_a D],
            [C, -S ]],          [0,        -P Q_k    ]]

(``S`` is zero, or the small compliance of a locked element). ``C`` is
block upper triangular with blocks ``-L R_a T`` and ``-L P R_e R_a T``,
whose inverses are known in closed form (``T^{-1}`` is the inverse tangent
map, ``P^{-1}`` and ``R^{-1}`` are explicit). For ``S = 0`` the system is
solved by block substitution, ``X_u = C^{-1} R_v``, ``X_v = C^{-T} (R_u -
A X_u)``, using only 3 x 3 products.

Locked elements
---------------
An element whose closure map loses rank (``locked``, from
:func:`~skfem_reissner.beam.geometry.closure_rank_loss`: ``|phi|`` near a
multiple of 2 pi, where ``T`` is singular in the plane normal to ``phi``)
takes another branch, and only it does extra work; the block path of the
other elements is unchanged:

* its ``kappa`` rows normal to ``phi`` are replaced by the blend ``w + chi P
  (s - w)`` of the weak rows ``w`` with the end-moment form ``s = L (C_M
  kappa - R_a^T Mbar)`` of the constitutive law (:func:`_locked_rows`, the
  twin of ``_locked_rows`` of :mod:`skfem_reissner.beam.geometry`). Without it, a section isotropic
  in that plane leaves the pure-moment solution a double root for every
  axis (the tilt of the curvature axis is free to first order), found only
  to ``sqrt(eps)``; these rows make it a simple root. They break the
  symmetry ``[[A, C^T], [C, -S]]`` that the block substitution uses;
* its closure rows are regularised with the compliance ``S`` (they keep
  their rank loss: the element locks the end rotations normal to ``phi``),
  and the 12 x 12 ``J_yy`` is solved with a dense LU with partial pivoting,
  all 13 right-hand sides at once.

For the block path ``det J_yy = det(C)^2``, so it fails exactly where a
dense solve would: at ``T`` singular (the locked elements, handled as above)
or at a closure mismatch of a half turn (``w_e = 0``, ``P`` singular), far
outside Newton's range. Near those states both solves lose digits in
proportion to the condition number and agree only to that accuracy.

numba is a core dependency: without it the package does not import (an
:class:`ImportError` says so); ``available`` stays, always True.
"""

from __future__ import annotations

import numpy as np

from .._jit import _JIT, njit, numba
from .._parallel import run_chunks
from ..linalg.blocks import (
    _get,
    _get_col,
    _lock_block,
    _lu_solve,
    _put,
    _put_col,
    _put_x,
    _solve_block,
    _solve_col,
)
from ..math.kernels import (
    _COEF,
    _XS,
    _ZERO33,
    _closure_mismatch,
    _coefficients,
    _cross,
    _dot,
    _madd,
    _mm,
    _msc,
    _msub,
    _mtv,
    _mv,
    _skew,
    _spin,
    _tangent_derivative,
    _tangent_second_derivative,
    _to_matrix,
    _tr,
    _vadd,
    _vneg,
    _vsub,
)

__all__ = ["element_system"]


@njit(**_JIT)
def _lock_weight(t, hs, band):
    """``chi`` and ``dchi/dt`` of geometry.lock_weight (``hs = sin(t/2) / t``)."""
    h = 2.0 * hs
    dh = np.cos(0.5 * t) / t - h / t
    xi = (abs(h) - band[0]) / (band[1] - band[0])
    if xi <= 0.0:
        return 1.0, 0.0
    if xi >= 1.0:
        return 0.0, 0.0
    sg = 1.0 if h > 0.0 else -1.0
    return 1.0 - xi * xi * (3.0 - 2.0 * xi), -6.0 * xi * (1.0 - xi) / (band[1] - band[0]) * sg * dh


@njit(**_JIT)
def _locked_rows(L, phi, x, hs, band, CM, CMk, Ra, d, N, M, w, Jyy, Rs):
    """The kappa rows of a locked element (geometry._locked_rows).

    ``w`` are the weak rows (residual); ``Jyy`` and ``Rs`` hold ``J_yy`` and
    ``J_yx`` with the weak rows 3:6, replaced here by ``w + chi P (s - w)``,
    ``s = L (C_M kappa - R_a^T Mbar)``, ``Mbar = M + d x N / 2``, ``P = I -
    n n^T``, ``n = phi / |phi|``, ``chi`` from :func:`_lock_weight`. Returns
    the new residual rows.
    """
    t = np.sqrt(x)
    n = (phi[0] / t, phi[1] / t, phi[2] / t)
    chi, dchi = _lock_weight(t, hs, band)
    P0 = _spin(1.0, 0.0, -1.0, n)
    P = _msc(chi, P0)
    dN = _cross(d, N)
    Mbar = (M[0] + 0.5 * dN[0], M[1] + 0.5 * dN[1], M[2] + 0.5 * dN[2])
    RaTM = _mtv(Ra, Mbar)
    s = (L * (CMk[0] - RaTM[0]), L * (CMk[1] - RaTM[1]), L * (CMk[2] - RaTM[2]))
    ev = _vsub(s, w)
    RaT = _tr(Ra)
    SNh = _msc(0.5 * L, _mm(RaT, _skew(N)))
    # columns of J_yy: Gamma, kappa, N, M
    _lock_block(Jyy, 0, _ZERO33, P)
    _lock_block(Jyy, 3, _msc(L, CM), P)
    _lock_block(Jyy, 6, _msc(-0.5 * L, _mm(RaT, _skew(d))), P)
    _lock_block(Jyy, 9, _msc(-L, RaT), P)
    # columns of J_yx: r_a, theta_a, r_b, theta_b
    _lock_block(Rs, 0, _msc(-1.0, SNh), P)
    _lock_block(Rs, 3, _msc(-L, _mm(RaT, _skew(Mbar))), P)
    _lock_block(Rs, 6, SNh, P)
    _lock_block(Rs, 9, _ZERO33, P)
    # derivative of P at fixed e: -(L/t) (c I + n e^T) P
    c = _dot(n, ev)
    ne = (n[0] * ev[0], n[0] * ev[1], n[0] * ev[2], n[1] * ev[0], n[1] * ev[1], n[1] * ev[2],
          n[2] * ev[0], n[2] * ev[1], n[2] * ev[2])
    dP = _mm(_msc(-L / t, _madd((c, 0.0, 0.0, 0.0, c, 0.0, 0.0, 0.0, c), ne)), P)
    # and of chi: (P e) (dchi/dt L n)^T
    Pe = _mv(P0, ev)
    k = dchi * L
    dX = (Pe[0] * k * n[0], Pe[0] * k * n[1], Pe[0] * k * n[2],
          Pe[1] * k * n[0], Pe[1] * k * n[1], Pe[1] * k * n[2],
          Pe[2] * k * n[0], Pe[2] * k * n[1], Pe[2] * k * n[2])
    _put(Jyy, 3, 3, _madd(_get(Jyy, 3, 3), _madd(dP, dX)))
    return (w[0] + chi * Pe[0], w[1] + chi * Pe[1], w[2] + chi * Pe[2])


@njit(**_JIT)
def _point_load(x, Om, a, Ra, f, mu, material, coef, xs):
    """Dead force ``f`` and moment ``mu`` at the centroid, ``x`` from end a.

    The compiled ``interior_point_load`` (the numpy oracle in ``tests/numpy_beam.py``)
    (zero section offset) of one point of an element with the curvature
    ``Om = kappa + K0``, ``a = E1 + c (+ Gamma)`` and the rotation ``R_a``
    at end a; ``material`` says whether the translational strain is in the
    material basis (else global). Returns the residual rows ``theta_a``,
    ``Gamma``, ``kappa`` (the ``r_a`` rows are ``-f``) and the tangent
    blocks ``(theta_a, theta_a)``, ``(theta_a, Gamma)``, ``(theta_a,
    kappa)``, ``(Gamma, theta_a)``, ``(Gamma, kappa)``, ``(kappa,
    theta_a)``, ``(kappa, Gamma)``, ``(kappa, kappa)``; the others are zero.
    """
    phix = (x * Om[0], x * Om[1], x * Om[2])
    th2 = _dot(phix, phix)
    sinc, _hs, alpha, beta, a1, b1, a2, b2, _gm = _coefficients(th2, coef, xs)
    Tx = _spin(sinc, alpha, beta, phix)
    Dx = _tangent_derivative(phix, a, alpha, beta, a1, b1)
    RTx = _mm(Ra, Tx)
    RD = _mm(Ra, Dx)
    return _point_load_terms(x, a, Ra, RTx, RD, phix, th2, alpha, beta, a1, b1, a2, b2, f, mu,
                             material)


@njit(inline="always", **_JIT)
def _point_load_terms(x, a, Ra, RTx, RD, phix, th2, alpha, beta, a1, b1, a2, b2, f, mu,
                      material):  # pragma: no cover - compiled
    """:func:`_point_load` from the point's kinematics: ``R_a T_x`` (``RTx``),
    ``R_a D_x`` (``RD``), ``phix = x Omega`` with ``th2 = |phix|^2`` and its
    coefficients (the interfaces, which have them, call this directly)."""
    wx = _mv(RTx, a)
    arm = (x * wx[0], x * wx[1], x * wx[2])  # p - r_a, the part turning with theta_a
    x2 = x * x
    yf = _mtv(Ra, f)
    mphi = _vneg(phix)
    Sf = _skew(f)
    Tyf = _mtv(RTx, f)
    Dyf = _mtv(RD, f)
    am = _cross(arm, f)
    gta = (-am[0] - mu[0], -am[1] - mu[1], -am[2] - mu[2])
    H = _tangent_second_derivative(phix, a, yf, th2, beta, a1, b1, a2, b2)
    Qtata = _msc(-1.0, _mm(Sf, _skew(arm)))
    Qtak = _msc(x2, _mm(Sf, RD))
    Qkta = _msc(-x2, _mm(_tr(RD), Sf))
    Qkk = _msc(-x * x2, H)
    if mu[0] != 0.0 or mu[1] != 0.0 or mu[2] != 0.0:
        Tmu = _mtv(RTx, mu)
        gk = (-x2 * Dyf[0] - x * Tmu[0], -x2 * Dyf[1] - x * Tmu[1], -x2 * Dyf[2] - x * Tmu[2])
        Qkta = _msub(Qkta, _msc(x, _mm(_tr(RTx), _skew(mu))))
        Qkk = _madd(Qkk, _msc(x2, _tangent_derivative(mphi, _mtv(Ra, mu), alpha, beta, a1,
                                                      b1)))
    else:
        gk = (-x2 * Dyf[0], -x2 * Dyf[1], -x2 * Dyf[2])
    if material:
        gG = (-x * Tyf[0], -x * Tyf[1], -x * Tyf[2])
        Dmf = _tangent_derivative(mphi, yf, alpha, beta, a1, b1)
        QtaG = _msc(x, _mm(Sf, RTx))
        QGta = _msc(-x, _mm(_tr(RTx), Sf))
        QGk = _msc(x2, Dmf)
        QkG = _msc(x2, _tr(Dmf))
    else:  # r = r_a + x gamma + ...: the Gamma rows are -x f, at fixed f constant
        gG = (-x * f[0], -x * f[1], -x * f[2])
        QtaG = QGta = QGk = QkG = _ZERO33
    return gta, gG, gk, Qtata, QtaG, Qtak, QGta, QGk, Qkta, QkG, Qkk


@njit(**_JIT)
def _element_loads(L, Om, a, Ra, material, p0, p1, dl_x, dl_f, dl_m, coef, xs):
    """Sums of :func:`_point_load` over the points ``p0:p1`` of an element
    (load factor 1): the ``r_a`` rows, the residual rows ``theta_a, Gamma,
    kappa`` and the eight tangent blocks, in the order of ``_point_load``."""
    lr = lta = lG = lk = (0.0, 0.0, 0.0)
    Ltata = LtaG = Ltak = LGta = LGk = Lkta = LkG = Lkk = _ZERO33
    for k in range(p0, p1):
        fk = (dl_f[k, 0], dl_f[k, 1], dl_f[k, 2])
        mk = (dl_m[k, 0], dl_m[k, 1], dl_m[k, 2])
        gta, gG, gk, Qtata, QtaG, Qtak, QGta, QGk, Qkta, QkG, Qkk = _point_load(
            dl_x[k] * L, Om, a, Ra, fk, mk, material, coef, xs)
        lr = _vsub(lr, fk)
        lta = _vadd(lta, gta)
        lG = _vadd(lG, gG)
        lk = _vadd(lk, gk)
        Ltata = _madd(Ltata, Qtata)
        LtaG = _madd(LtaG, QtaG)
        Ltak = _madd(Ltak, Qtak)
        LGta = _madd(LGta, QGta)
        LGk = _madd(LGk, QGk)
        Lkta = _madd(Lkta, Qkta)
        LkG = _madd(LkG, QkG)
        Lkk = _madd(Lkk, Qkk)
    return lr, lta, lG, lk, Ltata, LtaG, Ltak, LGta, LGk, Lkta, LkG, Lkk


@njit(**_JIT)
def _global_terms(L, phi, x, Ra, CN, Gamma, coef, xs):
    """The energy terms of an element with the global-basis strain.

    Energy ``L/2 gamma . K_m gamma``, ``K_m = R_m C_N R_m^T`` at the
    mid-element rotation ``R_m = R_a exp(phi/2)``; the mid-section spins with
    ``theta_a + Smk kappa``, ``Smk = L/2 R_a T(phi/2)`` (the numpy oracle's
    ``_global_strain_terms``). Returns ``N_m = K_m gamma``, ``v = N_m x
    gamma``, ``Smk^T v`` (residual), the blocks ``A_GG, A_Gk, A_kG`` of
    ``J_yy``, ``J_(Gamma, theta_a)``, ``J_(theta_a, Gamma)`` and the terms
    added to ``J_(theta_a, theta_a)``, ``J_(theta_a, kappa)``,
    ``J_(kappa, theta_a)``, ``A_kk``.
    """
    L2 = L * L
    half = (0.5 * phi[0], 0.5 * phi[1], 0.5 * phi[2])
    xh = 0.25 * x
    sh, _hh, alh, beh, a1h, b1h, _a2h, _b2h, _gh = _coefficients(xh, coef, xs)
    Rm = _mm(Ra, _spin(1.0 - alh * xh, sh, alh, half))
    Km = _mm(_mm(Rm, CN), _tr(Rm))
    Nm = _mv(Km, Gamma)
    v = _cross(Nm, Gamma)
    Th = _spin(sh, alh, beh, half)
    Smk = _msc(0.5 * L, _mm(Ra, Th))
    Smkv = _mtv(Smk, v)
    Sg = _skew(Gamma)
    SNm = _skew(Nm)
    A = _msub(_mm(Km, Sg), SNm)  # dN_m / dtheta_m
    B1 = _madd(_msc(-1.0, _mm(Sg, Km)), SNm)  # dv / dgamma
    GA = _msc(-1.0, _mm(Sg, A))
    SmkT = _tr(Smk)
    GAS = _mm(GA, Smk)
    dSv_ta = _msc(0.5 * L, _mm(_tr(Th), _mm(_tr(Ra), _skew(v))))
    dSv_k = _msc(-0.25 * L2, _tangent_derivative((-half[0], -half[1], -half[2]),
                                                 _mtv(Ra, v), alh, beh, a1h, b1h))
    return (Nm, v, Smkv, _msc(L, Km), _msc(L, _mm(A, Smk)), _msc(L, _mm(SmkT, B1)),
            _msc(L, A), _msc(L, B1), _msc(L, GA), _msc(L, GAS),
            _msc(L, _madd(dSv_ta, _mm(SmkT, GA))), _msc(L, _madd(dSv_k, _mm(SmkT, GAS))))


@njit(inline="always", **_JIT)
def _closure_inverses(L, phi, x, gam, qa, Ra, Re, we, ve):  # pragma: no cover - compiled
    """``E1 = C11^-1`` and ``E2 = C22^-1`` of a material-basis element in
    closed form: ``C11 = -L Ra T`` and ``C22 = -L P Re Ra T``, so
    ``C11^-1 = -T^-1 Ra^-1 / L`` and ``C22^-1 = C11^-1 Re^-1 P^-1`` with
    ``P^-1 = (we^2 I + we [ve] + ve ve^T) / (we |eq|^2)`` (the element kernel
    and the end-force correction of the interfaces)."""
    Tinv = _spin(1.0 - gam * x, -0.5, gam, phi)
    na = qa[0] * qa[0] + qa[1] * qa[1] + qa[2] * qa[2] + qa[3] * qa[3]
    ne = we * we + ve[0] * ve[0] + ve[1] * ve[1] + ve[2] * ve[2]
    Rai = _msc(1.0 / (na * na), _tr(Ra))
    Rei = _msc(1.0 / (ne * ne), _tr(Re))
    Pi = _msc(1.0 / (we * ne), _spin(we * we, we, 1.0, ve))
    E1 = _msc(-1.0 / L, _mm(Tinv, Rai))
    return E1, _mm(E1, _mm(Rei, Pi))


@njit(inline="always", **_JIT)
def _force_blocks(L, phi, a, x, alpha, beta, a1, b1, a2, b2, Ra, RaT, RaD, Re, Qk, P, ve, N, M,
                  w, ybar, u, z, mbar):  # pragma: no cover - compiled
    """The blocks of the tangent of a material-basis element that its end
    force ``N`` and moment ``M`` (global basis) carry: ``G(N, M)``.

    The element kernel adds them to its constitutive and linear blocks; the
    interfaces subtract them, at the end-force correction ``mu``, from the
    tangent of their point forces. Returned: ``Z`` (theta_b theta_b),
    ``K_tata, K_tatb, K_tbta``, ``J_tak, J_tbk, J_taG``, ``A_GK``,
    ``R_G,ta``, ``A_KK - L C_M``, ``R_k,ta``, ``R_k,tb`` (the names of
    :func:`_element`).
    """
    L2 = L * L
    SN = _skew(N)
    Sw = _skew(w)
    Mv = (M[0] * ve[0], M[0] * ve[1], M[0] * ve[2], M[1] * ve[0], M[1] * ve[1], M[1] * ve[2],
          M[2] * ve[0], M[2] * ve[1], M[2] * ve[2])
    Z = _msc(-0.5, _madd(Mv, _mm(_skew(M), P)))
    Y = _mm(_tr(Re), _madd(_skew(u), Z))
    mphi = _vneg(phi)
    Dmy = _tangent_derivative(mphi, ybar, alpha, beta, a1, b1)
    Dmm = _tangent_derivative(mphi, mbar, alpha, beta, a1, b1)
    H = _tangent_second_derivative(phi, a, ybar, x, beta, a1, b1, a2, b2)
    TtRaT = _tr(RaT)
    TtRaTY = _mm(TtRaT, Y)
    AKKf = _madd(_msc(-L2 * L, H), _madd(_msc(L2, Dmm), _msc(L, _mm(TtRaTY, Qk))))
    Rk_ta = _madd(_madd(_msc(-L2, _mm(_tr(RaD), SN)), _msc(-L, _mm(TtRaT, _skew(z)))),
                  _msc(L, _mm(TtRaTY, Re)))
    Rk_tb = _msc(-L, TtRaTY)
    Jtak = _madd(_msc(L2, _mm(SN, RaD)), _mm(Y, Qk))
    Jtbk = _msc(-1.0, _mm(Z, Qk))
    JtaG = _msc(L, _mm(SN, RaT))
    Ktata = _madd(_msc(-L, _mm(SN, Sw)), _mm(Y, Re))
    Ktatb = _msc(-1.0, Y)
    Ktbta = _msc(-1.0, _mm(Z, Re))
    AGK = _msc(L2, Dmy)
    RG_ta = _msc(-L, _mm(TtRaT, SN))
    return Z, Ktata, Ktatb, Ktbta, Jtak, Jtbk, JtaG, AGK, RG_ta, AKKf, Rk_ta, Rk_tb


@njit(**_JIT)
def _element(e, L_all, K0, cho, CN_all, CM_all, r_a, q_a, r_b, q_b, Gamma_all, kappa_M_all,
             N_G_all, M_G_all, locked, compliance, g_out, K_out, f_out, X_out, coef, xs, band, Rs, Jyy,
             glob, dl_ptr, dl_x, dl_f, dl_m, lam, rate, fr_out, Z_out, Xw):
    L = L_all[e]
    L2 = L * L
    CN = (CN_all[e, 0, 0], CN_all[e, 0, 1], CN_all[e, 0, 2], CN_all[e, 1, 0], CN_all[e, 1, 1],
          CN_all[e, 1, 2], CN_all[e, 2, 0], CN_all[e, 2, 1], CN_all[e, 2, 2])
    CM = (CM_all[e, 0, 0], CM_all[e, 0, 1], CM_all[e, 0, 2], CM_all[e, 1, 0], CM_all[e, 1, 1],
          CM_all[e, 1, 2], CM_all[e, 2, 0], CM_all[e, 2, 1], CM_all[e, 2, 2])
    # the element unknowns: strain Gamma (material basis, global where glob[e]),
    # curvature kappa_M, end force N_G and moment M_G (global basis)
    Gamma = (Gamma_all[e, 0], Gamma_all[e, 1], Gamma_all[e, 2])
    kappa_M = (kappa_M_all[e, 0], kappa_M_all[e, 1], kappa_M_all[e, 2])
    N_G = (N_G_all[e, 0], N_G_all[e, 1], N_G_all[e, 2])
    M_G = (M_G_all[e, 0], M_G_all[e, 1], M_G_all[e, 2])
    qa = (q_a[e, 0], q_a[e, 1], q_a[e, 2], q_a[e, 3])
    qb = (q_b[e, 0], q_b[e, 1], q_b[e, 2], q_b[e, 3])

    Om = (kappa_M[0] + K0[e, 0], kappa_M[1] + K0[e, 1], kappa_M[2] + K0[e, 2])
    phi = (L * Om[0], L * Om[1], L * Om[2])
    material = not glob[e]
    if material:
        a = ((1.0 + cho[e, 0]) + Gamma[0], (0.0 + cho[e, 1]) + Gamma[1],
             (0.0 + cho[e, 2]) + Gamma[2])
    else:  # global-basis strain: r' = gamma + R (E1 + c)
        a = (1.0 + cho[e, 0], 0.0 + cho[e, 1], 0.0 + cho[e, 2])
    x = _dot(phi, phi)
    sinc, hs, alpha, beta, a1, b1, a2, b2, gam = _coefficients(x, coef, xs)

    Ra = _to_matrix(qa)
    T = _spin(sinc, alpha, beta, phi)
    RaT = _mm(Ra, T)
    w = _mv(Ra, _mv(T, a))
    eq = _closure_mismatch(qa, qb, phi, x, hs)
    we = eq[0]
    ve = (eq[1], eq[2], eq[3])
    ybar = _mtv(Ra, N_G)
    u = _vadd((we * M_G[0], we * M_G[1], we * M_G[2]), _cross(ve, M_G))
    Re = _to_matrix(eq)
    z = _mtv(Re, u)
    mbar = _mtv(Ra, z)
    D = _tangent_derivative(phi, a, alpha, beta, a1, b1)

    # ---- residual
    g = g_out[e]
    Nw = _cross(N_G, w)
    TtY = _mtv(T, ybar)
    CMk = _mv(CM, kappa_M)
    DtY = _mtv(D, ybar)
    TtM = _mtv(T, mbar)
    for i in range(3):
        g[i] = -N_G[i]
        g[3 + i] = L * Nw[i] - z[i]
        g[6 + i] = N_G[i]
        g[9 + i] = u[i]
        g[15 + i] = L * (CMk[i] - L * DtY[i] - TtM[i])
        g[18 + i] = r_b[e, i] - r_a[e, i] - L * w[i]
        g[21 + i] = 2.0 * ve[i]
    # the global-basis strain's blocks (set for those elements only)
    GAGG = GAGK = GAKG = GRG_ta = GJtaG = dKtata = dJtak = dRk_ta = dAKK = _ZERO33
    if material:
        CNG = _mv(CN, Gamma)
        for i in range(3):
            g[12 + i] = L * (CNG[i] - TtY[i])
    else:
        Nm, v, Smkv, GAGG, GAGK, GAKG, GRG_ta, GJtaG, dKtata, dJtak, dRk_ta, dAKK = \
            _global_terms(L, phi, x, Ra, CN, Gamma, coef, xs)
        for i in range(3):
            g[12 + i] = L * (Nm[i] - N_G[i])
            g[3 + i] += L * v[i]
            g[15 + i] += L * Smkv[i]
            g[18 + i] -= L * Gamma[i]

    # ---- tangent blocks
    P = (we, ve[2], -ve[1], -ve[2], we, ve[0], ve[1], -ve[0], we)  # we I - [ve]
    PT = _tr(P)
    Sw = _skew(w)
    RaD = _mm(Ra, D)
    Qk = _msc(L, _mm(Re, RaT))
    # the blocks its end forces carry (shared with the interfaces' end-force pass)
    Z, Ktata, Ktatb, Ktbta, Jtak, Jtbk, JtaG, AGK, RG_ta, AKKf, Rk_ta, Rk_tb = _force_blocks(
        L, phi, a, x, alpha, beta, a1, b1, a2, b2, Ra, RaT, RaD, Re, Qk, P, ve, N_G, M_G, w, ybar,
        u, z, mbar)
    # element block [[A, C^T], [C, -S]]
    AKK = _madd(_msc(L, CM), AKKf)
    C12 = _msc(-L2, RaD)
    # right-hand side blocks (J_yx) of the theta_a and theta_b columns
    RN_ta = _msc(L, Sw)
    RM_ta = _msc(-1.0, _mm(P, Re))
    # nodal rows: J_xy (theta rows) and J_xx
    JtaN = _msc(-L, Sw)
    JtaM = _msc(-1.0, _mm(_tr(Re), PT))
    JtbM = PT
    if material:
        AGG = _msc(L, CN)
        AKG = _tr(AGK)
        C11 = _msc(-L, RaT)
    else:
        AGG, AGK, AKG, RG_ta, JtaG = GAGG, GAGK, GAKG, GRG_ta, GJtaG
        C11 = (-L, 0.0, 0.0, 0.0, -L, 0.0, 0.0, 0.0, -L)
        Ktata = _madd(Ktata, dKtata)
        Jtak = _madd(Jtak, dJtak)
        Rk_ta = _madd(Rk_ta, dRk_ta)
        AKK = _madd(AKK, dAKK)

    # ---- distributed loads: dead forces and moments at the points of the
    # element (quadrature weights included), linear in the load factor. Their
    # sums at load factor 1 are the rate (derivative by the load factor).
    p0, p1 = dl_ptr[e], dl_ptr[e + 1]
    loaded = p1 > p0 and (lam != 0.0 or rate)
    lr = lta = lG = lk = (0.0, 0.0, 0.0)
    Ltata = LtaG = Ltak = LGta = LGk = Lkta = LkG = Lkk = _ZERO33
    if loaded:
        lr, lta, lG, lk, Ltata, LtaG, Ltak, LGta, LGk, Lkta, LkG, Lkk = _element_loads(
            L, Om, a, Ra, material, p0, p1, dl_x, dl_f, dl_m, coef, xs)
        for i in range(3):
            g[i] += lam * lr[i]
            g[3 + i] += lam * lta[i]
            g[12 + i] += lam * lG[i]
        # nodal rows (both branches); the element rows of a locked element
        # after its end-moment rows (as geometry adds the loads to the
        # element equations)
        Ktata = _madd(Ktata, _msc(lam, Ltata))
        JtaG = _madd(JtaG, _msc(lam, LtaG))
        Jtak = _madd(Jtak, _msc(lam, Ltak))
        if not locked[e]:
            for i in range(3):
                g[15 + i] += lam * lk[i]
            RG_ta = _madd(RG_ta, _msc(lam, LGta))
            Rk_ta = _madd(Rk_ta, _msc(lam, Lkta))
            AGK = _madd(AGK, _msc(lam, LGk))
            AKG = _madd(AKG, _msc(lam, LkG))
            AKK = _madd(AKK, _msc(lam, Lkk))
    gG = (g[12], g[13], g[14])
    gk = (g[15], g[16], g[17])
    gN = (g[18], g[19], g[20])
    gM = (g[21], g[22], g[23])

    X = X_out[e]
    Zr = Z_out[e]
    if locked[e]:
        # dense LU of the regularised J_yy; all 13 (14 with the rate)
        # right-hand sides
        for i in range(12):
            for j in range(12):
                Jyy[i, j] = 0.0
            for j in range(14):
                Rs[i, j] = 0.0
        C22 = _msc(-1.0, _mm(P, Qk))
        _put(Jyy, 0, 0, AGG)
        _put(Jyy, 0, 3, AGK)
        _put(Jyy, 3, 0, AKG)
        _put(Jyy, 3, 3, AKK)
        _put(Jyy, 6, 0, C11)
        _put(Jyy, 6, 3, C12)
        _put(Jyy, 9, 3, C22)
        _put(Jyy, 0, 6, _tr(C11))
        _put(Jyy, 3, 6, _tr(C12))
        _put(Jyy, 3, 9, _tr(C22))
        for i in range(3):
            Jyy[6 + i, 6 + i] -= compliance[e, 0]
            Jyy[9 + i, 9 + i] -= compliance[e, 1]
            Rs[6 + i, i] = -1.0
            Rs[6 + i, 6 + i] = 1.0
        _put(Rs, 0, 3, RG_ta)
        _put(Rs, 3, 3, Rk_ta)
        _put(Rs, 6, 3, RN_ta)
        _put(Rs, 9, 3, RM_ta)
        _put(Rs, 3, 9, Rk_tb)
        _put(Rs, 9, 9, P)
        _put_col(Rs, 0, 12, gG)
        _put_col(Rs, 6, 12, gN)
        _put_col(Rs, 9, 12, gM)
        chord = _vsub((r_b[e, 0], r_b[e, 1], r_b[e, 2]), (r_a[e, 0], r_a[e, 1], r_a[e, 2]))
        gk = _locked_rows(L, phi, x, hs, band, CM, CMk, Ra, chord, N_G, M_G, gk, Jyy, Rs)
        if loaded:
            gk = (gk[0] + lam * lk[0], gk[1] + lam * lk[1], gk[2] + lam * lk[2])
            _put(Jyy, 0, 3, _madd(_get(Jyy, 0, 3), _msc(lam, LGk)))
            _put(Jyy, 3, 0, _madd(_get(Jyy, 3, 0), _msc(lam, LkG)))
            _put(Jyy, 3, 3, _madd(_get(Jyy, 3, 3), _msc(lam, Lkk)))
            _put(Rs, 0, 3, _madd(_get(Rs, 0, 3), _msc(lam, LGta)))
            _put(Rs, 3, 3, _madd(_get(Rs, 3, 3), _msc(lam, Lkta)))
        for i in range(3):
            g[15 + i] = gk[i]
        _put_col(Rs, 3, 12, gk)
        ncol = 13
        if rate:
            ncol = 14
            _put_col(Rs, 0, 13, lG)
            _put_col(Rs, 3, 13, lk)
        _lu_solve(Jyy, Rs, Xw, 12, ncol)
        for i in range(12):
            for j in range(13):
                X[i, j] = Xw[i, j]
            if rate:
                Zr[i] = Xw[i, 13]
    else:
        E1, E2 = _closure_inverses(L, phi, x, gam, qa, Ra, Re, we, ve)
        if not material:  # C11 = -L I
            E1 = (-1.0 / L, 0.0, 0.0, 0.0, -1.0 / L, 0.0, 0.0, 0.0, -1.0 / L)
        # columns r_b (R_N = I, the other blocks zero); columns r_a are minus these
        XN = _msc(-1.0, _mm(_tr(E1), _mm(AGG, E1)))
        XM = _mm(_tr(E2), _msub(_msc(-1.0, _mm(AKG, E1)), _mm(_tr(C12), XN)))
        _put_x(X, 6, E1, _ZERO33, XN, XM)
        _put_x(X, 0, _msc(-1.0, E1), _ZERO33, _msc(-1.0, XN), _msc(-1.0, XM))
        # columns theta_a
        XG, Xk, XN, XM = _solve_block(RG_ta, Rk_ta, RN_ta, RM_ta, E1, E2, C12, AGG, AGK, AKG,
                                      AKK)
        _put_x(X, 3, XG, Xk, XN, XM)
        # columns theta_b (R_G = R_N = 0)
        Xk = _mm(E2, P)
        XG = _msc(-1.0, _mm(E1, _mm(C12, Xk)))
        WG = _msc(-1.0, _madd(_mm(AGG, XG), _mm(AGK, Xk)))
        Wk = _msub(_msub(Rk_tb, _mm(AKG, XG)), _mm(AKK, Xk))
        XN = _mm(_tr(E1), WG)
        XM = _mm(_tr(E2), _msub(Wk, _mm(_tr(C12), XN)))
        _put_x(X, 9, XG, Xk, XN, XM)
        # residual column
        XG, Xk, XN, XM = _solve_col(gG, gk, gN, gM, E1, E2, C12, AGG, AGK, AKG, AKK)
        _put_col(X, 0, 12, XG)
        _put_col(X, 3, 12, Xk)
        _put_col(X, 6, 12, XN)
        _put_col(X, 9, 12, XM)
        if rate:  # the rate column: R_N = R_M = 0
            XG, Xk, XN, XM = _solve_col(lG, lk, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), E1, E2, C12,
                                        AGG, AGK, AKG, AKK)
            for i in range(3):
                Zr[i] = XG[i]
                Zr[3 + i] = Xk[i]
                Zr[6 + i] = XN[i]
                Zr[9 + i] = XM[i]

    # ---- condensed nodal matrix K = J_xx - J_xy X and f = g_x - J_xy X_g
    # J_xy has the rows [0, 0, -I, 0] (r_a), [0, 0, I, 0] (r_b),
    # [JtaG, Jtak, JtaN, JtaM] (theta_a) and [0, Jtbk, 0, JtbM] (theta_b);
    # J_xx is zero but for the theta-theta blocks.
    K = K_out[e]
    f = f_out[e]
    for c0 in (3, 6, 9):
        XG, Xk, XN, XM = _get(X, 0, c0), _get(X, 3, c0), _get(X, 6, c0), _get(X, 9, c0)
        if c0 == 3:
            bta, btb = Ktata, Ktbta
        elif c0 == 9:
            bta, btb = Ktatb, Z
        else:
            bta, btb = _ZERO33, _ZERO33
        kta = _msub(bta, _madd(_madd(_mm(JtaG, XG), _mm(Jtak, Xk)),
                               _madd(_mm(JtaN, XN), _mm(JtaM, XM))))
        ktb = _msub(btb, _madd(_mm(Jtbk, Xk), _mm(JtbM, XM)))
        _put(K, 0, c0, XN)
        _put(K, 3, c0, kta)
        _put(K, 6, c0, _msc(-1.0, XN))
        _put(K, 9, c0, ktb)
        if c0 == 6:  # columns r_a: J_xx is zero there and X_ra = -X_rb
            _put(K, 0, 0, _msc(-1.0, XN))
            _put(K, 3, 0, _msc(-1.0, kta))
            _put(K, 6, 0, XN)
            _put(K, 9, 0, _msc(-1.0, ktb))
    XG, Xk = _get_col(X, 0, 12), _get_col(X, 3, 12)
    XN, XM = _get_col(X, 6, 12), _get_col(X, 9, 12)
    kta = _vsub((g[3], g[4], g[5]), _vadd(_vadd(_mv(JtaG, XG), _mv(Jtak, Xk)),
                                          _vadd(_mv(JtaN, XN), _mv(JtaM, XM))))
    ktb = _vsub((g[9], g[10], g[11]), _vadd(_mv(Jtbk, Xk), _mv(JtbM, XM)))
    for i in range(3):
        f[i] = g[i] + XN[i]
        f[3 + i] = kta[i]
        f[6 + i] = g[6 + i] - XN[i]
        f[9 + i] = ktb[i]
    if rate:  # f_rate = rate_x - J_xy Z (rate_x: the r_a and theta_a rows)
        fr = fr_out[e]
        XG, Xk = (Zr[0], Zr[1], Zr[2]), (Zr[3], Zr[4], Zr[5])
        XN, XM = (Zr[6], Zr[7], Zr[8]), (Zr[9], Zr[10], Zr[11])
        kta = _vsub(lta, _vadd(_vadd(_mv(JtaG, XG), _mv(Jtak, Xk)),
                               _vadd(_mv(JtaN, XN), _mv(JtaM, XM))))
        ktb = _vneg(_vadd(_mv(Jtbk, Xk), _mv(JtbM, XM)))
        for i in range(3):
            fr[i] = lr[i] + XN[i]
            fr[3 + i] = kta[i]
            fr[6 + i] = -XN[i]
            fr[9 + i] = ktb[i]


@njit(**_JIT)
def _element_loop(L, K0, cho, CN, CM, r_a, q_a, r_b, q_b, Gamma, kappa_M, N_G, M_G, locked,
                  compliance, g, K, f, X, coef, xs, band, glob, dl_ptr, dl_x, dl_f, dl_m, lam,
                  rate, fr, Z, start, stop):
    Rs = np.empty((12, 14))
    Jyy = np.empty((12, 12))
    Xw = np.empty((12, 14))
    for e in range(start, stop):
        _element(e, L, K0, cho, CN, CM, r_a, q_a, r_b, q_b, Gamma, kappa_M, N_G, M_G, locked,
                 compliance, g, K, f, X, coef, xs, band, Rs, Jyy, glob, dl_ptr, dl_x, dl_f, dl_m,
                 lam, rate, fr, Z, Xw)


def _band():
    """``[LOCK_FULL, LOCK_BAND]`` of beam.geometry (an argument, like the tables)."""
    from .geometry import LOCK_BAND, LOCK_FULL

    return np.array([LOCK_FULL, LOCK_BAND])


def _as(a, shape):
    """``a`` broadcast to ``shape`` as a writable C-ordered float64 array (copied when
    needed): the flags of the arrays that solver.DiscreteSystem passes, so that the
    kernels compile one version for both callers (numba types read-only arrays
    apart)."""
    out = np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape))
    return out if out.flags.writeable else out.copy()


def element_system(geometry, C_N, C_M, r_a, q_a, r_b, q_b, strain, curvature, force, moment,
                   locked=None, compliance=None, *, loads=None, load_factor=0.0, rate=False,
                   parallel=None, out=None):
    """Element residual and condensed system in one compiled pass.

    Same as ``g, J = element_equations(geometry, C_N, C_M, r_a, q_a, r_b, q_b,
    strain, curvature, force, moment)`` (plus the distributed loads)
    followed by ``K, f, X = condense(g, J, locked, compliance)``, without
    forming ``J``.

    Parameters
    ----------
    geometry : ElementGeometry
        ``length`` (n,), ``curvature`` (n, 3), ``chord_offset`` (n, 3) and
        ``global_strain`` (the elements whose translational strain is in the
        global basis).
    C_N, C_M : ndarray, shape (3, 3) or (n, 3, 3)
    r_a, r_b : ndarray, shape (n, 3)
    q_a, q_b : ndarray, shape (n, 4)
    strain, curvature, force, moment : ndarray, shape (n, 3)
    locked : ndarray of bool, shape (n,), optional
        Elements whose closure map is singular (regularised with
        ``compliance``); none if omitted.
    compliance : ndarray, shape (n, 2), optional
        Required when ``locked`` has a True entry.
    loads : tuple of 4 arrays, optional
        Dead point loads at the centroid inside the elements, at load factor
        1 (a distributed load times its quadrature weights): ``(ptr, xi,
        point_force, point_moment)`` with the points of element ``e`` at
        ``ptr[e]:ptr[e + 1]`` (int64, (n + 1,)), their position along the
        element ``xi`` (m,) from 0 (end a) to 1 (end b), force and moment
        (m, 3), global basis.
    load_factor : float
        Multiplies ``loads``.
    rate : bool
        Also return the derivative with respect to the load factor,
        condensed in the same solve (what ``condense(..., rate=)`` returns).
    parallel : bool, optional
        Use the multi-threaded loop (default: when there are at least 256
        elements and numba has more than one thread).
    out : tuple of arrays, optional
        ``(g, K, f, X)`` (and ``f_rate, Z`` with ``rate``) buffers of the
        right shapes to write into (reused across Newton iterations); the
        arrays returned are these.

    Returns
    -------
    g : ndarray, shape (n, 24)
    K : ndarray, shape (n, 12, 12)
    f : ndarray, shape (n, 12)
    X : ndarray, shape (n, 12, 13)
    f_rate, Z : ndarray, shape (n, 12)
        With ``rate``: ``rate_x - J_xy J_yy^{-1} rate_y`` and ``J_yy^{-1}
        rate_y`` (``rate`` the derivative of ``g`` by the load factor).

    Examples
    --------
    One straight element at rest: no residual, and the condensed stiffness
    of a clamped end against a tip force is ``L / EA`` axially.

    >>> import numpy as np
    >>> from skfem_reissner.beam.geometry import ElementGeometry
    >>> geom = ElementGeometry(np.ones(1), np.zeros((1, 3)), np.zeros((1, 3)))
    >>> z, q = np.zeros((1, 3)), np.array([[1.0, 0, 0, 0]])
    >>> g, K, f, X = element_system(geom, 2.0 * np.eye(3), np.eye(3), z, q,
    ...                             np.array([[1.0, 0, 0]]), q, z, z, z, z)
    >>> float(abs(g).max()), round(float(1.0 / K[0, 6, 6]), 12)
    (0.0, 0.5)
    """
    L = np.ascontiguousarray(geometry.length, dtype=float)
    n = L.shape[0]
    v3 = (n, 3)
    args = [
        L,
        _as(geometry.curvature, v3),
        _as(geometry.chord_offset, v3),
        _as(C_N, (n, 3, 3)),
        _as(C_M, (n, 3, 3)),
        _as(r_a, v3),
        _as(q_a, (n, 4)),
        _as(r_b, v3),
        _as(q_b, (n, 4)),
        _as(strain, v3),
        _as(curvature, v3),
        _as(force, v3),
        _as(moment, v3),
    ]
    if locked is None:
        locked = np.zeros(n, dtype=np.bool_)
    locked = np.ascontiguousarray(locked, dtype=np.bool_)
    if compliance is None:
        if locked.any():
            raise ValueError("compliance is required for locked elements")
        compliance = np.zeros((n, 2))
    compliance = _as(compliance, (n, 2))
    glob = np.ascontiguousarray(geometry.strain_is_global(), dtype=np.bool_)
    if loads is None:
        loads = (np.zeros(n + 1, dtype=np.int64), np.zeros(0), np.zeros((0, 3)),
                 np.zeros((0, 3)))
    ptr, xi, pf, pm = loads
    m = xi.shape[0]
    ptr = np.ascontiguousarray(ptr, dtype=np.int64)
    if ptr.shape != (n + 1,) or ptr[0] != 0 or ptr[-1] != m:
        raise ValueError(f"loads: ptr must have {n + 1} entries from 0 to {m}")
    loads = (ptr, np.ascontiguousarray(xi, dtype=float), _as(pf, (m, 3)), _as(pm, (m, 3)))
    size = 6 if rate else 4
    if out is not None and len(out) == size and out[0].shape == (n, 24):
        bufs = out  # reused buffers: no fresh pages on every call
    else:
        bufs = (np.empty((n, 24)), np.empty((n, 12, 12)), np.empty((n, 12)),
                np.empty((n, 12, 13)))
        if rate:
            bufs += (np.empty((n, 12)), np.empty((n, 12)))
    g, K, f, X = bufs[:4]
    fr, Z = bufs[4:] if rate else (np.empty((1, 12)), np.empty((1, 12)))
    lam = float(load_factor)
    nthreads = numba.get_num_threads()
    if parallel is None:
        parallel = n >= 256 and nthreads > 1
    tail = (g, K, f, X, _COEF, _XS, _band(), glob, *loads, lam, bool(rate), fr, Z)
    try:
        run_chunks(_element_loop, n, nthreads if parallel else 1, *args, locked,
                   compliance, *tail)
    except ZeroDivisionError as err:
        # a zero pivot (the dense solve of a locked element) or a half-turn
        # closure mismatch: reported like numpy.linalg.solve of the reference
        raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
    return bufs
