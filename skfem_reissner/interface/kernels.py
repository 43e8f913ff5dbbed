"""Compiled (numba) passes of the interface terms.

:class:`~skfem_reissner.interface.interfaces.CompiledInterface` evaluates, in every
Newton iteration,

1. the kinematics of its points (position, frame and, on request, their
   derivative with respect to the element unknowns), :func:`point_kinematics`;
2. per element of either layer, the tangent of the point forces, the end-force
   correction ``mu = B_s^{-T} P_s^T f`` with its geometric tangent ``G(mu)``,
   and their projection on the nodal unknowns through the condensation,
   :func:`element_terms`; while the element's condensation matrices are at
   hand, the same pass writes the rows ``Pc`` of its points into the factors
   of the pair blocks (:func:`pair_rows`);
3. per pair of facing elements, the force stiffness (as the factors of its
   blocks, formed by the band assembly while it sums them), residual and
   constants, :func:`pair_terms`.

The bond points move with the end points of their elements (see
:mod:`~skfem_reissner.interface.interfaces`): passes 1 and 2 run on the end points
(with the points' forces spread on them), and :func:`interpolate_rows`
forms the points' rows of the pair blocks from those of the end points.

Each pass is one compiled loop, run in chunks on threads
(:func:`~skfem_reissner._parallel.run_chunks`), that writes into arrays kept
between iterations. They compute what the numpy
oracle of the tests (``tests/numpy_interfaces.py``) computes, to round-off
(the tests compare both). The derivatives of a point are formed where they
are used, from its kinematics, not read from a stored ``Jp``. The 3 x 3 helpers are those of
:mod:`~skfem_reissner.math.kernels` and of the element kernel
(:mod:`~skfem_reissner.beam.element`), copied so that they compile with fused
multiply-adds; the per-element projection works on 3 x 3 blocks.
"""

from __future__ import annotations

import types

import numba
import numpy as np

from .. import _jit
from .._jit import _JIT, njit
from .._parallel import run_chunks, threads
from ..beam import element as element_kernels
from ..linalg import blocks as block_kernels
from ..linalg.assembly import FactoredBlocks
from ..math import kernels as math_kernels
from ..math.kernels import _COEF, _XS, _ZERO33, _coefficients

__all__ = ["element_terms", "interpolate_rows", "pair_rows", "pair_terms", "point_kinematics"]

# fused multiply-adds (one rounding instead of two; no other fast-math
# assumption) in the passes, whose small products dominate them; numpy's
# error model: a division by zero gives inf or nan instead of raising (no
# check at every division of the passes), and the wrappers turn non-finite
# results into a FloatingPointError (see _finite), which the solver takes as a
# failed iteration (it cuts the step)
_JITC = dict(_JIT, fastmath={"contract"}, error_model="numpy")

# The 3-vector and 3 x 3 tuple helpers of the kernels, copied to compile
# with the passes' flags: with the element kernel's (no contraction) their
# products and sums stay apart (measured: the per-element projection takes
# twice as long). Each copy is rebuilt on a namespace where the helpers it
# calls are the copies too. The copies are functions of their own, which LLVM
# inlines into the passes with their flags; inlined into numba's IR instead
# (``inline="always"``), they were typed again at every call, and the
# interface passes of a first run compiled 2.5 times as long (the shear test:
# 26 s against 10 s for the per-element pass with its callees).
_HELPERS = ("_cross", "_dot", "_vadd", "_vsub", "_vneg", "_mv", "_mtv", "_mm", "_tr", "_madd",
            "_msub", "_msc", "_skew", "_spin", "_to_matrix", "_qmul", "_closure_mismatch",
            "_tangent_derivative", "_tangent_second_derivative", "_get", "_closure_inverses",
            "_force_blocks", "_point_load_terms")


_SOURCES = (math_kernels, block_kernels, element_kernels)


def _original(name: str):
    """The helper ``name`` of the modules the copies are made from."""
    return next(getattr(m, name) for m in _SOURCES if hasattr(m, name))


def _copies(names: tuple[str, ...]) -> dict:
    """Copies of the helpers ``names`` of the element kernel and of the 3 x 3
    algebra compiled with the passes' flags (contracting, numpy's error model)."""
    ns = {k: v for m in _SOURCES for k, v in vars(m).items()}
    out = {}
    for name in names:
        f = _original(name).py_func
        g = types.FunctionType(f.__code__, ns, name, f.__defaults__, f.__closure__)
        # a name of its own for numba's on-disk cache, which keys a function by
        # file, name and line, not by its flags: under the original's name each
        # copy would load the other's compiled code
        g.__qualname__ = f"{name}_contracting"
        g.__module__ = __name__  # compiled with the interface passes (_jit.typed)
        sig = block_kernels._SIGNATURES.get(name)
        inline = _original(name).targetoptions.get("inline", "never")
        jit = _jit.typed(sig, **_JITC) if sig else njit(inline=inline, **_JITC)
        out[name] = ns[name] = jit(g)
    return out


_h = _copies(_HELPERS)
_closure_mismatch, _cross, _get, _madd, _mm = (_h["_closure_mismatch"], _h["_cross"],
                                               _h["_get"], _h["_madd"], _h["_mm"])
_msc, _msub, _mtv, _mv, _skew, _spin = (_h["_msc"], _h["_msub"], _h["_mtv"], _h["_mv"],
                                        _h["_skew"], _h["_spin"])
_tangent_derivative = _h["_tangent_derivative"]
_closure_inverses, _force_blocks = _h["_closure_inverses"], _h["_force_blocks"]
_point_load_terms = _h["_point_load_terms"]
_tangent_second_derivative = _h["_tangent_second_derivative"]
_to_matrix, _tr, _vadd, _vneg, _vsub = (_h["_to_matrix"], _h["_tr"], _h["_vadd"],
                                        _h["_vneg"], _h["_vsub"])
# the dense solve of the end-force correction (a zero pivot gives inf / nan)
_lu_solve = _copies(("_lu_solve",))["_lu_solve"]
del _h

# smallest singular value of T(phi) below which the closure blocks are solved
# by LU instead of their closed-form inverses (beam.geometry.closure_rank_loss)
_RANK_TOL = 1e-6


def _chunks(n: int) -> int:
    """Number of chunks for a loop of ``n`` items (one when small)."""
    return threads() if n >= 500 else 1


def _finite(what: str, *arrays: np.ndarray) -> None:
    """Raise :class:`FloatingPointError` if a pass produced inf or nan.

    The passes compute with numpy's error model (a division by zero gives
    inf or nan); this turns such a result into the error the solver treats
    as a failed iteration.
    """
    for a in arrays:
        if not np.isfinite(a).all():
            raise FloatingPointError(
                f"non-finite {what} in the compiled interface pass (a diverging iterate: a "
                "closure mismatch of half a turn, a singular end-force solve or an overflow)")


def _buffer(store: dict, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """An array kept in ``store`` between calls (allocated on first use)."""
    a = store.get(name)
    if a is None or a.shape != shape:
        a = np.empty(shape)
        store[name] = a
    return a


def _jp_buffer(store: dict, m: int) -> np.ndarray:
    """The ``Jp`` array of :func:`point_kinematics`: its constant columns
    (``dp/dr_a = I``, ``dp/dr_b = dp/dtheta_b = 0``) are written once, on
    allocation; the kinematics pass writes the others."""
    a = store.get("Jp")
    if a is None or a.shape != (m, 3, 18):
        a = np.zeros((m, 3, 18))
        a[:, [0, 1, 2], [0, 1, 2]] = 1.0
        store["Jp"] = a
    return a


# ---------------------------------------------------------------------------
# 1. point kinematics
# ---------------------------------------------------------------------------


@njit(**_JIT)
def _rotation_and_chord(e, x, K0, cho, strains, curvatures):
    """``x Omega`` and ``a = E1 + c + Gamma`` of element ``e`` (material basis)."""
    phi = (x * (curvatures[0, e] + K0[e, 0]), x * (curvatures[1, e] + K0[e, 1]),
           x * (curvatures[2, e] + K0[e, 2]))
    a = (1.0 + cho[e, 0] + strains[0, e], cho[e, 1] + strains[1, e],
         cho[e, 2] + strains[2, e])
    return phi, a


@njit(**_JIT)
def _put3(A, B):
    for i in range(3):
        for j in range(3):
            A[i, j] = B[3 * i + j]


@njit(**_JITC)
def _kinematics_loop(elems, xi, offsets, L, K0, cho, glob, ea, r, q, strains, curvatures, coef,
                     xs, p, Rx, Jp, x_out, phix_out, a_out, Ra_out, Dx_out, ps_out, RTx_out,
                     cf_out, with_jp, frames, start, stop):  # pragma: no cover - compiled
    for n in range(start, stop):
        e = elems[n]
        node = ea[e]
        x = xi[n] * L[e]
        phix, a = _rotation_and_chord(e, x, K0, cho, strains, curvatures)
        if glob[e]:
            # global-basis strain: p = r_a + x gamma + x R_a T_x (E1 + c) + R_x s
            a = (1.0 + cho[e, 0], cho[e, 1], cho[e, 2])
        th2 = phix[0] * phix[0] + phix[1] * phix[1] + phix[2] * phix[2]
        sinc, _h, alpha, beta, a1, b1, a2, b2, _g = _coefficients(th2, coef, xs)
        cf = cf_out[n]
        cf[0], cf[1], cf[2], cf[3], cf[4], cf[5] = alpha, beta, a1, b1, a2, b2
        cf[6] = sinc
        Ra = _to_matrix((q[0, node], q[1, node], q[2, node], q[3, node]))
        Tx = _spin(sinc, alpha, beta, phix)
        # D_x only where it is kept or used (the interfaces form it again)
        Dx = _tangent_derivative(phix, a, alpha, beta, a1, b1) if frames or with_jp \
            else _ZERO33
        Ex = _spin(1.0 - alpha * th2, sinc, alpha, phix)
        R = _mm(Ra, Ex)
        s = (offsets[n, 0], offsets[n, 1], offsets[n, 2])
        ps = _mv(R, s)
        RTx = _mm(Ra, Tx)
        wx = _mv(RTx, a)
        arm = (x * wx[0] + ps[0], x * wx[1] + ps[1], x * wx[2] + ps[2])
        for i in range(3):
            p[n, i] = r[i, node] + arm[i]
        if glob[e]:
            for i in range(3):
                p[n, i] += x * strains[i, e]
        x_out[n] = x
        for i in range(3):
            phix_out[n, i] = phix[i]
            a_out[n, i] = a[i]
            ps_out[n, i] = ps[i]
        if frames:
            _put3(Rx[n], R)
            _put3(Ra_out[n], Ra)
            _put3(Dx_out[n], Dx)
            _put3(RTx_out[n], RTx)
        if not with_jp:
            continue
        # dp / d(r_a, theta_a, r_b, theta_b, Gamma, kappa)
        J = Jp[n]  # its columns r_a (I) and r_b, theta_b (0) are set once
        Sarm = _skew(arm)
        RaD = _mm(Ra, Dx)
        Sps_RTx = _mm(_skew(ps), RTx)
        x2 = x * x
        for i in range(3):
            for j in range(3):
                J[i, 3 + j] = -Sarm[3 * i + j]
                J[i, 12 + j] = x * RTx[3 * i + j]
                J[i, 15 + j] = x2 * RaD[3 * i + j] - x * Sps_RTx[3 * i + j]
        if glob[e]:
            for i in range(3):
                for j in range(3):
                    J[i, 12 + j] = x if i == j else 0.0


def point_kinematics(geometry, ea: np.ndarray, state, elems: np.ndarray, xi: np.ndarray,
                     offsets: np.ndarray, store: dict | None = None,
                     jacobian: bool = True, frames: bool = True) -> dict[str, np.ndarray]:
    """Kinematics of interior material points, compiled.

    A point sits at arc length ``x = xi L`` from end a of its element, at the
    offset ``s`` (material basis) from the centroid: ``p = r_a + x R_a
    T(x Omega) a + R_a exp(x Omega) s`` with ``a = E1 + c + Gamma`` (material
    basis strain), or ``p = r_a + x gamma + x R_a T(x Omega) (E1 + c) + R_a
    exp(x Omega) s`` for elements with the global-basis strain. The keys
    ``p``, ``Rx`` (the section rotation ``R_a exp(x Omega)``), ``Jp`` (the
    derivative of ``p`` with respect to ``r_a, theta_a, r_b, theta_b, Gamma,
    kappa``, (m, 3, 18): the multiplier columns, which are zero, are left
    out), ``x``, ``phix``, ``a``, ``Ra``, ``Dx``, ``ps`` (``R_x s``) and
    ``RaT_x`` are those of the numpy oracle ``interior_point_kinematics`` of
    the tests. One more key, ``coefficients`` (m, 7), keeps ``alpha, beta,
    a1, b1, a2, b2, sinc`` of ``|x Omega|^2`` for the per-element pass of
    the interfaces (whose beams have material-basis strains).

    Parameters
    ----------
    geometry : ElementGeometry
        Reference data of all elements of the model.
    ea : ndarray of int, shape (nelems,)
        Global node at end a of every element.
    state : State
        Nodal positions and quaternions, element strains and curvatures.
    elems, xi, offsets : ndarray, shapes (m,), (m,), (m, 3)
        Element, position along it (0 to 1) and section offset of each point.
    store : dict, optional
        Arrays kept between calls (the result lives in them).
    jacobian : bool
        Whether to form ``Jp``. The compiled passes do not read it (they form
        the derivatives they need from the other keys), so the interfaces
        leave it out.
    frames : bool
        Whether to keep the 3 x 3 matrices ``Rx``, ``Ra``, ``Dx`` and
        ``RaT_x``. The per-element pass forms ``Ra``, ``T_x`` and ``D_x``
        again from the quaternions, ``phix``, ``a`` and ``coefficients``
        (cheaper than writing and reading them back), so interfaces in the
        global frame, which need no point frame, leave them out.

    Returns
    -------
    dict of ndarray

    Examples
    --------
    >>> import numpy as np
    >>> import skfem_reissner as sr
    >>> from skfem_reissner import DiscreteSystem
    >>> beam = sr.Beam(sr.arc_mesh(1.0, 1.0, 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> comp = DiscreteSystem(sr.Model([beam]))
    >>> kin = point_kinematics(comp.geometry, comp.ea, comp.initial, np.array([1, 2]),
    ...                        np.array([0.5, 1.0]), np.zeros((2, 3)))
    >>> np.allclose(kin["p"][1], beam.mesh.p[:, 3])  # end b of element 2 is node 3
    True
    """
    store = {} if store is None else store
    m = elems.shape[0]
    out = {
        "p": _buffer(store, "p", (m, 3)), "x": _buffer(store, "x", (m,)),
        "phix": _buffer(store, "phix", (m, 3)), "a": _buffer(store, "a", (m, 3)),
        "ps": _buffer(store, "ps", (m, 3)),
        "coefficients": _buffer(store, "coefficients", (m, 7)),
    }
    names = ("Rx", "Ra", "Dx", "RaT_x")
    if frames:
        out.update({name: _buffer(store, name, (m, 3, 3)) for name in names})
    mats = [out[name] if frames else np.zeros((1, 3, 3)) for name in names]
    Jp = _jp_buffer(store, m) if jacobian else np.zeros((1, 3, 18))
    glob = np.ascontiguousarray(geometry.strain_is_global(), dtype=np.bool_)
    # one type per argument whoever calls (numba compiles a version per
    # combination of dtypes and memory layouts: 13 s for each one more)
    c = np.ascontiguousarray
    run_chunks(
        _kinematics_loop, m, _chunks(m), c(elems, dtype=np.int64), c(xi, dtype=float),
        c(offsets, dtype=float),
        geometry.length, geometry.curvature, geometry.chord_offset, glob, c(ea, dtype=np.int64),
        c(state.positions, dtype=float), c(state.quaternions, dtype=float),
        c(state.strains, dtype=float), c(state.curvatures, dtype=float), _COEF, _XS,
        out["p"], mats[0], Jp, out["x"], out["phix"], out["a"], mats[1], mats[2], out["ps"],
        mats[3], out["coefficients"], jacobian, frames)
    _finite("point kinematics", out["p"], out["coefficients"])
    if jacobian:
        out["Jp"] = Jp
    return out


# ---------------------------------------------------------------------------
# 2. per element: force tangent, end-force correction, projection
# ---------------------------------------------------------------------------


@njit(inline="always", **_JITC)
def _point_arm(n, x, a, ps, RTn):  # pragma: no cover - compiled
    """``arm = x R_a T_x a + p_s`` of point ``n``: ``p - r_a``."""
    wx = _mv(RTn, (a[n, 0], a[n, 1], a[n, 2]))
    xn = x[n]
    return (xn * wx[0] + ps[n, 0], xn * wx[1] + ps[n, 1], xn * wx[2] + ps[n, 2])


@njit(**_JITC)
def _sub_load_tangent(Q, v, n, x, phix, a, Ran, RTn, RD, ps, force,
                      cf):  # pragma: no cover - compiled
    """Subtract the tangent of the dead force ``force[n]`` at point ``n`` from
    ``Q`` and add ``P_s^T force[n]`` to ``v``.

    ``Q`` (12 x 12) is the block of the unknowns ``theta_a, theta_b, Gamma,
    kappa`` (compact indices 0, 3, 6, 9) of the tangent of
    ``interior_point_load`` (the numpy oracle in ``tests/numpy_beam.py``): the rows and
    columns of ``r_a`` and ``r_b`` are zero. The point's derivatives are
    formed from its kinematics (what :func:`point_kinematics` writes into
    ``Jp``): ``dp/dtheta_a = -[arm]``, ``dp/dGamma = x R_a T_x`` and
    ``dp/dkappa = x^2 R_a D_x - x [p_s] R_a T_x``, ``arm = x R_a T_x a +
    p_s``; ``Ran``, ``RTn`` and ``RD`` are ``R_a``, ``R_a T_x`` and ``R_a
    D_x`` of the point. The terms are those of the element's point load
    (:func:`~skfem_reissner.beam.element._point_load_terms`, the force at the
    centroid with its moment ``p_s x f``) plus the turn of that moment with
    the section.
    """
    xn = x[n]
    f = (force[n, 0], force[n, 1], force[n, 2])
    psn = (ps[n, 0], ps[n, 1], ps[n, 2])
    nu = _cross(psn, f)
    phi = (phix[n, 0], phix[n, 1], phix[n, 2])
    av = (a[n, 0], a[n, 1], a[n, 2])
    th2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    alpha, beta, a1, b1, a2, b2 = cf[n, 0], cf[n, 1], cf[n, 2], cf[n, 3], cf[n, 4], cf[n, 5]
    # the dead force at the centroid with the moment ps x f it has about it
    # (the element's point load), ...
    _, gG, gk, Qtata, QtaG, Qtak, QGta, QGk, Qkta, QkG, Qkk = _point_load_terms(
        xn, av, Ran, RTn, RD, phi, th2, alpha, beta, a1, b1, a2, b2, f, nu, True)
    # ... and the turn of that moment with the section: J^T [f][ps] J with
    # J = [I, x R_a T_x] the rotation of the section by theta_a and kappa
    B = _mm(_skew(f), _skew(psn))
    BRT = _mm(B, RTn)
    RTt = _tr(RTn)
    _add3(Q, 0, 0, 1.0, _msub(B, Qtata))
    _add3(Q, 0, 6, -1.0, QtaG)
    _add3(Q, 0, 9, 1.0, _msub(_msc(xn, BRT), Qtak))
    _add3(Q, 6, 0, -1.0, QGta)
    _add3(Q, 6, 9, -1.0, QGk)
    _add3(Q, 9, 0, 1.0, _msub(_msc(xn, _mm(RTt, B)), Qkta))
    _add3(Q, 9, 6, -1.0, QkG)
    _add3(Q, 9, 9, 1.0, _msub(_msc(xn * xn, _mm(RTt, BRT)), Qkk))
    # P_s^T f: minus the point load's Gamma and kappa rows
    for i in range(3):
        v[i] -= gG[i]
        v[3 + i] -= gk[i]


@_jit.typed((block_kernels._MAT, numba.int64, numba.int64, numba.float64,
                     block_kernels._T9), **_JITC)
def _add3(Q, r0, c0, s, B):
    """``Q[r0:r0+3, c0:c0+3] += s * B`` (B a 3x3 tuple)."""
    for i in range(3):
        for j in range(3):
            Q[r0 + i, c0 + j] += s * B[3 * i + j]


@njit(**_JITC)
def _end_force(Q, e, L_all, K0, cho, ea, eb, q, strains, curvatures, v, coef, xs, Bs, rhs,
               mu, mu_out):  # pragma: no cover - compiled
    """``mu = B_s^{-T} v`` into ``mu_out`` and ``Q -= G(mu)`` (see ``_end_force_terms``).

    ``Q`` is the compact 12 x 12 block of ``theta_a, theta_b, Gamma, kappa``.
    """
    L = L_all[e]
    L2 = L * L
    na, nb = ea[e], eb[e]
    qa = (q[0, na], q[1, na], q[2, na], q[3, na])
    qb = (q[0, nb], q[1, nb], q[2, nb], q[3, nb])
    phi, a = _rotation_and_chord(e, L, K0, cho, strains, curvatures)
    x = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    sinc, hs, alpha, beta, a1, b1, a2, b2, gam = _coefficients(x, coef, xs)
    Ra = _to_matrix(qa)
    T = _spin(sinc, alpha, beta, phi)
    RaT = _mm(Ra, T)
    eq = _closure_mismatch(qa, qb, phi, x, hs)
    we = eq[0]
    ve = (eq[1], eq[2], eq[3])
    P = (we, ve[2], -ve[1], -ve[2], we, ve[0], ve[1], -ve[0], we)  # we I - [ve]
    Re = _to_matrix(eq)
    D = _tangent_derivative(phi, a, alpha, beta, a1, b1)
    RaD = _mm(Ra, D)
    Qk = _msc(L, _mm(Re, RaT))
    # B_s^T mu = v with B_s = [[C11, C12], [0, C22]] = [[-L Ra T, -L^2 Ra D], [0, -P Qk]]
    C12 = _msc(-L2, RaD)
    t = np.sqrt(x)
    if t == 0.0 or abs(np.sin(0.5 * t) / (0.5 * t)) >= _RANK_TOL:
        # block back substitution with the closed-form inverses of the element
        # kernel
        E1, E2 = _closure_inverses(L, phi, x, gam, qa, Ra, Re, we, ve)
        mf = _mtv(E1, (v[0], v[1], v[2]))
        c = _mtv(C12, mf)
        mm = _mtv(E2, (v[3] - c[0], v[4] - c[1], v[5] - c[2]))
        for i in range(3):
            mu[i, 0] = mf[i]
            mu[3 + i, 0] = mm[i]
    else:  # T(phi) loses rank (|phi| near 2 pi k): the LU reports it (inf / nan)
        C11 = _msc(-L, RaT)
        C22 = _msc(-1.0, _mm(P, Qk))
        for i in range(6):
            for j in range(6):
                Bs[i, j] = 0.0
            rhs[i, 0] = v[i]
        for i in range(3):
            for j in range(3):
                Bs[i, j] = C11[3 * j + i]
                Bs[3 + i, j] = C12[3 * j + i]
                Bs[3 + i, 3 + j] = C22[3 * j + i]
        _lu_solve(Bs, rhs, mu, 6, 1)
    for i in range(6):
        mu_out[i] = mu[i, 0]
    force = (mu[0, 0], mu[1, 0], mu[2, 0])
    moment = (mu[3, 0], mu[4, 0], mu[5, 0])
    # Q -= G(mu): the blocks the end forces mu carry in the element's tangent
    w = _mv(RaT, a)
    ybar = _mtv(Ra, force)
    u = _vadd((we * moment[0], we * moment[1], we * moment[2]), _cross(ve, moment))
    z = _mtv(Re, u)
    mbar = _mtv(Ra, z)
    Z, Ktata, Ktatb, Ktbta, Jtak, Jtbk, JtaG, AGK, RG_ta, AKKf, Rk_ta, Rk_tb = _force_blocks(
        L, phi, a, x, alpha, beta, a1, b1, a2, b2, Ra, RaT, RaD, Re, Qk, P, ve, force, moment,
        w, ybar, u, z, mbar)
    ta, tb, sG, sk = 0, 3, 6, 9  # compact indices of Q
    _add3(Q, tb, tb, -1.0, Z)
    _add3(Q, tb, ta, -1.0, Ktbta)
    _add3(Q, tb, sk, -1.0, Jtbk)
    _add3(Q, ta, ta, -1.0, Ktata)
    _add3(Q, ta, sk, -1.0, Jtak)
    _add3(Q, ta, sG, -1.0, JtaG)
    _add3(Q, ta, tb, -1.0, Ktatb)
    _add3(Q, sG, sk, -1.0, AGK)
    _add3(Q, sG, ta, -1.0, RG_ta)
    _add3(Q, sk, sk, -1.0, AKKf)
    _add3(Q, sk, sG, -1.0, _tr(AGK))
    _add3(Q, sk, ta, -1.0, Rk_ta)
    _add3(Q, sk, tb, -1.0, Rk_tb)


@njit(**_JITC)
def _project(Q, Xe, Ke, cel):  # pragma: no cover - compiled
    """``Ke -= W^T Q W`` and ``cel = W^T Q[:, strains] X0``, by 3 x 3 blocks.

    ``Q`` is the compact 12 x 12 block (rows and columns ``theta_a, theta_b,
    Gamma, kappa``), ``W = [E; -X1]`` maps the nodal unknowns ``r_a, theta_a,
    r_b, theta_b`` on them (``E`` picks the nodal rotations; ``X1`` are the
    strain rows 0..5 of ``Xe``, ``X0`` its column 12). The strains depend on
    ``r_b - r_a`` only (``X1[:, r_a] = -X1[:, r_b]``), so the blocks of
    ``r_a`` are minus those of ``r_b``. The blocks ``(theta_b, Gamma)``,
    ``(Gamma, Gamma)`` and ``(Gamma, theta_b)`` of ``Q`` are zero (neither
    the point forces nor ``G(mu)`` have them) and are not read.
    """
    # Q blocks: compact 0 theta_a, 3 theta_b, 6 Gamma, 9 kappa
    q_aa, q_ab, q_aG, q_ak = _get(Q, 0, 0), _get(Q, 0, 3), _get(Q, 0, 6), _get(Q, 0, 9)
    q_ba, q_bb, q_bk = _get(Q, 3, 0), _get(Q, 3, 3), _get(Q, 3, 9)
    q_Ga, q_Gk = _get(Q, 6, 0), _get(Q, 6, 9)
    q_ka, q_kb, q_kG, q_kk = _get(Q, 9, 0), _get(Q, 9, 3), _get(Q, 9, 6), _get(Q, 9, 9)
    # strain rows of X: Gamma (0..2), kappa (3..5) by nodal column block
    xG_a, xG_r, xG_b = _get(Xe, 0, 3), _get(Xe, 0, 6), _get(Xe, 0, 9)
    xk_a, xk_r, xk_b = _get(Xe, 3, 3), _get(Xe, 3, 6), _get(Xe, 3, 9)
    x0G = (Xe[0, 12], Xe[1, 12], Xe[2, 12])
    x0k = (Xe[3, 12], Xe[4, 12], Xe[5, 12])
    # cel = W^T v, v = Q[:, strains] X0
    v_a = _vadd(_mv(q_aG, x0G), _mv(q_ak, x0k))
    v_b = _mv(q_bk, x0k)
    v_G = _mv(q_Gk, x0k)
    v_k = _vadd(_mv(q_kG, x0G), _mv(q_kk, x0k))
    c_a = _vsub(v_a, _vadd(_mtv(xG_a, v_G), _mtv(xk_a, v_k)))
    c_r = _vneg(_vadd(_mtv(xG_r, v_G), _mtv(xk_r, v_k)))
    c_b = _vsub(v_b, _vadd(_mtv(xG_b, v_G), _mtv(xk_b, v_k)))
    for i in range(3):
        cel[i] = -c_r[i]
        cel[3 + i] = c_a[i]
        cel[6 + i] = c_r[i]
        cel[9 + i] = c_b[i]
    # one nodal column block c at a time: M = Q W[:, c] (its four row blocks),
    # then the row blocks (W^T M)[n] for n = theta_a, r_b, theta_b
    for c in range(3):
        if c == 0:  # r_b
            xG, xk = xG_r, xk_r
            m_a = _msc(-1.0, _madd(_mm(q_aG, xG), _mm(q_ak, xk)))
            m_b = _msc(-1.0, _mm(q_bk, xk))
            m_G = _msc(-1.0, _mm(q_Gk, xk))
            m_k = _msc(-1.0, _madd(_mm(q_kG, xG), _mm(q_kk, xk)))
        elif c == 1:  # theta_a
            xG, xk = xG_a, xk_a
            m_a = _msub(q_aa, _madd(_mm(q_aG, xG), _mm(q_ak, xk)))
            m_b = _msub(q_ba, _mm(q_bk, xk))
            m_G = _msub(q_Ga, _mm(q_Gk, xk))
            m_k = _msub(q_ka, _madd(_mm(q_kG, xG), _mm(q_kk, xk)))
        else:  # theta_b
            xG, xk = xG_b, xk_b
            m_a = _msub(q_ab, _madd(_mm(q_aG, xG), _mm(q_ak, xk)))
            m_b = _msub(q_bb, _mm(q_bk, xk))
            m_G = _msc(-1.0, _mm(q_Gk, xk))
            m_k = _msub(q_kb, _madd(_mm(q_kG, xG), _mm(q_kk, xk)))
        b_a = _msub(m_a, _madd(_mm(_tr(xG_a), m_G), _mm(_tr(xk_a), m_k)))
        b_r = _msc(-1.0, _madd(_mm(_tr(xG_r), m_G), _mm(_tr(xk_r), m_k)))
        b_b = _msub(m_b, _madd(_mm(_tr(xG_b), m_G), _mm(_tr(xk_b), m_k)))
        c0 = 6 if c == 0 else (3 if c == 1 else 9)
        for i in range(3):
            for j in range(3):
                t = 3 * i + j
                Ke[i, c0 + j] += b_r[t]  # row r_a = -row r_b
                Ke[3 + i, c0 + j] -= b_a[t]
                Ke[6 + i, c0 + j] -= b_r[t]
                Ke[9 + i, c0 + j] -= b_b[t]
                if c == 0:  # column r_a = -column r_b
                    Ke[i, j] -= b_r[t]
                    Ke[3 + i, j] += b_a[t]
                    Ke[6 + i, j] += b_r[t]
                    Ke[9 + i, j] += b_b[t]


@njit(inline="always", **_JITC)
def _pair_slot(n, m, point_pair, point_slot):  # pragma: no cover - compiled
    """Where point ``n`` (side A below ``m``, B from ``m``) writes its rows:
    its pair, its first row, its first column (side A 0, B 12) and sign."""
    side = 1 if n >= m else 0
    pt = n - side * m
    return point_pair[pt], 3 * point_slot[pt], 12 * side, -1.0 if side else 1.0


@njit(**_JITC)
def _pair_rows(n, Xe, x, RTn, RD, arm, ps, left, cp, point_pair, point_slot,
               m):  # pragma: no cover - compiled
    """Rows ``Pc`` of point ``n`` (side A below ``m``, B from ``m``) in the
    factor ``left`` of its pair, and the constant part ``cp[n]`` of its
    displacement.

    ``Pt = P_x - P_s X1`` (3 x 12, the nodal columns of the element ``Xe``
    belongs to) and ``cp = -P_s X0``; side A's rows hold ``Pt`` in the
    columns 0..11, side B's ``-Pt`` in 12..23. ``P_x`` and ``P_s`` are
    formed from the kinematics as in :func:`_sub_load_tangent`.
    """
    k, r0, c0, sg = _pair_slot(n, m, point_pair, point_slot)
    row = left[k]
    xn = x[n]
    psn = (ps[n, 0], ps[n, 1], ps[n, 2])
    JG = _msc(xn, RTn)
    Jk = _msub(_msc(xn * xn, RD), _msc(xn, _mm(_skew(psn), RTn)))
    for cb in range(4):  # nodal column blocks r_a, theta_a, r_b, theta_b
        P = _msc(-1.0, _madd(_mm(JG, _get(Xe, 0, 3 * cb)), _mm(Jk, _get(Xe, 3, 3 * cb))))
        if cb == 0:
            P = _madd(P, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0))
        elif cb == 1:
            P = _msub(P, _skew(arm))
        for i in range(3):
            for j in range(3):
                row[r0 + i, c0 + 3 * cb + j] = sg * P[3 * i + j]
    c = _vadd(_mv(JG, (Xe[0, 12], Xe[1, 12], Xe[2, 12])),
              _mv(Jk, (Xe[3, 12], Xe[4, 12], Xe[5, 12])))
    for i in range(3):
        cp[n, i] = -c[i]


@njit(**_JITC)
def _element_loop(uel, ptr, order, x, phix, a, ps, cf, force, L, K0, cho, ea, eb, q, strains,
                  curvatures, X, coef, xs, K, cel, mu_out, rows, left, cp, point_pair,
                  point_slot, m, start, stop):  # pragma: no cover - compiled
    Q = np.empty((12, 12))
    Bs = np.empty((6, 6))
    rhs = np.empty((6, 1))
    mu = np.empty((6, 1))
    v = np.empty(6)
    for kk in range(start, stop):
        e = uel[kk]
        Xe = X[e]
        for i in range(12):
            for j in range(12):
                Q[i, j] = 0.0
        for i in range(6):
            v[i] = 0.0
        na = ea[e]
        Ran = _to_matrix((q[0, na], q[1, na], q[2, na], q[3, na]))
        for t in range(ptr[kk], ptr[kk + 1]):
            n = order[t]
            # T_x and D_x of the point (what point_kinematics forms) from its
            # phix, a and coefficients
            phi = (phix[n, 0], phix[n, 1], phix[n, 2])
            alpha, beta = cf[n, 0], cf[n, 1]
            RTn = _mm(Ran, _spin(cf[n, 6], alpha, beta, phi))
            RD = _mm(Ran, _tangent_derivative(phi, (a[n, 0], a[n, 1], a[n, 2]), alpha,
                                              beta, cf[n, 2], cf[n, 3]))
            arm = _point_arm(n, x, a, ps, RTn)
            _sub_load_tangent(Q, v, n, x, phix, a, Ran, RTn, RD, ps, force, cf)
            if rows:
                _pair_rows(n, Xe, x, RTn, RD, arm, ps, left, cp, point_pair, point_slot,
                           m)
        # Q = -d(P^T f) - G(mu): the element's share of the point forces
        _end_force(Q, e, L, K0, cho, ea, eb, q, strains, curvatures, v, coef, xs, Bs,
                   rhs, mu, mu_out[kk])
        _project(Q, Xe, K[e], cel[kk])


def pair_rows(ptr: np.ndarray, order: np.ndarray, two_sided: bool,
              store: dict | None = None) -> dict[str, np.ndarray]:
    """Arrays that :func:`element_terms` fills for :func:`pair_terms`.

    Parameters
    ----------
    ptr, order : ndarray of int
        The points of pair ``q`` are ``order[ptr[q]:ptr[q + 1]]`` (indices
        into side A's points).
    two_sided : bool
        Pairs of two layers (24 columns) or of a foundation (12).
    store : dict, optional
        Arrays kept between calls.

    Returns
    -------
    dict
        ``left`` (npairs, 3 maxpts, nc): the rows ``Pc`` of each pair's
        points, three per point (zeros past a pair's points, written once);
        ``cp`` (npoints of both sides, 3): constant part of each point's
        displacement; ``point_pair`` and ``point_slot``: the pair of each
        point of side A and its place in it.

    Examples
    --------
    >>> import numpy as np
    >>> rows = pair_rows(np.array([0, 2, 3]), np.array([2, 0, 1]), True)
    >>> rows["left"].shape, rows["point_pair"].tolist(), rows["point_slot"].tolist()
    ((2, 6, 24), [0, 1, 0], [1, 0, 0])
    """
    store = {} if store is None else store
    npairs = ptr.shape[0] - 1
    counts = np.diff(ptr)
    maxpts = int(np.max(counts, initial=0))
    nc = 24 if two_sided else 12
    shape = (npairs, 3 * max(maxpts, 1), nc)
    if store.get("pair_left") is None or store["pair_left"].shape != shape:
        # zeros once: the rows past a pair's points are never written
        store["pair_left"] = np.zeros(shape)
        store.pop("pair_right", None)
        store.pop("pair_middle", None)
        m = order.shape[0]
        pp = np.empty(m, dtype=np.int64)
        sl = np.empty(m, dtype=np.int64)
        pp[order] = np.repeat(np.arange(npairs), counts)
        sl[order] = np.arange(m) - np.repeat(ptr[:-1], counts)
        store["point_pair"], store["point_slot"] = pp, sl
    nsides = 2 if two_sided else 1
    return {"left": store["pair_left"],
            "cp": _buffer(store, "pair_cp", (nsides * order.shape[0], 3)),
            "point_pair": store["point_pair"], "point_slot": store["point_slot"]}


@njit(**_JITC)
def _interpolate_rows_loop(end_left, end_cp, first, c, m, point_pair, point_slot, left, cp,
                           start, stop):  # pragma: no cover - compiled
    for n in range(start, stop):
        v = first[n]
        t = c[n]
        s = 1.0 - t
        k, r0, c0, sg = _pair_slot(n, m, point_pair, point_slot)
        row = left[k]
        for i in range(3):
            for j in range(12):
                row[r0 + i, c0 + j] = sg * (s * end_left[v, i, j] + t * end_left[v + 1, i, j])
            cp[n, i] = s * end_cp[v, i] + t * end_cp[v + 1, i]


def interpolate_rows(ends: dict, rows: dict, first: np.ndarray, c: np.ndarray, m: int) -> None:
    """The rows ``Pc`` of the bond points and their constants, from their end points.

    A bond point ``n`` at ``c[n]`` of its element moves as ``(1 - c) p_0 + c
    p_1`` of the end points ``first[n]`` and ``first[n] + 1``
    (:class:`~skfem_reissner.interface.interfaces._EndPoints`), so its rows are that
    combination of theirs: ``Pt`` in the columns 0..11 of its pair block on
    side A (points below ``m``), ``-Pt`` in 12..23 on side B; the constants
    ``cp`` likewise.

    Parameters
    ----------
    ends : dict
        The end points' rows: ``left`` (nv, 3, 12) and ``cp`` (nv, 3), as
        :func:`element_terms` writes them with one point per block.
    rows : dict
        :func:`pair_rows` of the bond points (written in place).
    first : ndarray of int, shape (npoints,)
        The end point at ``xi = 0`` of each bond point's element (the other
        is the next one).
    c : ndarray, shape (npoints,)
        Position of each bond point along its element (0 to 1).
    m : int
        Number of bond points of side A (the first ``m``).

    Examples
    --------
    >>> import numpy as np
    >>> ends = {"left": np.stack([np.full((3, 12), 1.0), np.full((3, 12), 3.0)]),
    ...         "cp": np.array([[1.0, 1.0, 1.0], [3.0, 3.0, 3.0]])}
    >>> rows = pair_rows(np.array([0, 1]), np.array([0]), False)
    >>> interpolate_rows(ends, rows, np.array([0]), np.array([0.25]), 1)
    >>> float(rows["left"][0, 0, 0]), float(rows["cp"][0, 0])
    (1.5, 1.5)
    """
    npts = first.shape[0]
    run_chunks(_interpolate_rows_loop, npts, _chunks(npts), ends["left"], ends["cp"],
               np.ascontiguousarray(first, dtype=np.int64), np.ascontiguousarray(c, dtype=float),
               m, rows["point_pair"], rows["point_slot"], rows["left"], rows["cp"])


def element_terms(kin: dict, force: np.ndarray, ptr: np.ndarray, order: np.ndarray,
                  uel: np.ndarray, geometry, ea: np.ndarray, eb: np.ndarray, state,
                  X: np.ndarray, K: np.ndarray, store: dict | None = None,
                  rows: dict | None = None):
    """Geometric tangent (added to ``K``), constants and end-force corrections.

    Parameters
    ----------
    kin : dict
        :func:`point_kinematics` of the points (both sides stacked).
    force : ndarray, shape (m, 3)
        Force on each point (global basis, quadrature weight included).
    ptr, order : ndarray of int
        The points of element ``uel[k]`` are ``order[ptr[k]:ptr[k + 1]]``.
    uel : ndarray of int, shape (k,)
        Elements with points (each once).
    geometry, ea, eb, state
        Reference data of all elements, their end nodes, the state.
    X : ndarray, shape (nelems, 12, 13)
        Condensation output of all elements.
    K : ndarray, shape (nelems, 12, 12), C-contiguous
        Condensed element matrices; ``-W^T Q W`` of every element in ``uel``
        is added in place.
    store : dict, optional
        Arrays kept between calls.
    rows : dict, optional
        :func:`pair_rows` of the interface: the rows ``Pc`` of every point
        and the constants ``cp`` are written into it while the element's
        condensation matrices are at hand (``pair_terms`` reads them).

    Returns
    -------
    cel : ndarray, shape (k, 12)
        Right-hand-side constants on the element dofs.
    mu : ndarray, shape (k, 6)
        End-force corrections ``lambda = lambda' + mu``.

    Examples
    --------
    No force, no correction and no tangent:

    >>> import numpy as np
    >>> import skfem_reissner as sr
    >>> from skfem_reissner import DiscreteSystem
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1))
    >>> comp = DiscreteSystem(sr.Model([beam]))
    >>> _, K, _, X = comp.element_system(comp.initial, 1.0)
    >>> K = K.copy()
    >>> elems, xi = np.array([0, 1]), np.array([0.5, 0.5])
    >>> kin = point_kinematics(comp.geometry, comp.ea, comp.initial, elems, xi, np.zeros((2, 3)))
    >>> cel, mu = element_terms(kin, np.zeros((2, 3)), np.array([0, 1, 2]), np.array([0, 1]),
    ...                         elems, comp.geometry, comp.ea, comp.eb, comp.initial, X, K)
    >>> float(np.abs(mu).max()), float(np.abs(cel).max())
    (0.0, 0.0)
    """
    store = {} if store is None else store
    k = uel.shape[0]
    if not (K.flags.c_contiguous and K.dtype == np.float64):
        raise ValueError("K must be a C-contiguous float64 array (it is updated in place)")
    cel = _buffer(store, "cel", (k, 12))
    mu = _buffer(store, "mu", (k, 6))
    if rows is None:
        left, cp = np.zeros((1, 3, 12)), np.zeros((1, 3))
        pp = sl = np.zeros(1, dtype=np.int64)
        m = 0
    else:
        left, cp, pp, sl = rows["left"], rows["cp"], rows["point_pair"], rows["point_slot"]
        m = pp.shape[0]
    run_chunks(_element_loop, k, _chunks(k), uel, ptr, order, kin["x"], kin["phix"], kin["a"],
               kin["ps"], kin["coefficients"], np.ascontiguousarray(force),
               geometry.length, geometry.curvature, geometry.chord_offset, ea, eb,
               state.quaternions, state.strains, state.curvatures, X, _COEF, _XS,
               K, cel, mu, rows is not None, left, cp, pp, sl, m)
    _finite("end-force correction", cel, mu)
    return cel, mu


# ---------------------------------------------------------------------------
# 3. per element pair: force stiffness, residual, constants
# ---------------------------------------------------------------------------


@njit(**_JITC)
def _pair_loop(X, elems, m, two_sided, K_G, f_A_G, local, RxT, Cth, ptr, order, left, cp,
               right, middle, res, const, start, stop):  # pragma: no cover - compiled
    nc = 24 if two_sided else 12
    dd = np.empty(3)
    rhs = np.empty(3)
    for q in range(start, stop):
        # the rows Pc of the pair's points (from the per-element pass), and
        # K_G of each point (global frame: the block is Pc^T K_G Pc) or DP
        # (interface frame: K_G Pc - [Cth St, 0]; the block is left^T right)
        PcS = left[q]
        for i in range(nc):
            res[q, i] = 0.0
            const[q, i] = 0.0
        for t in range(ptr[q], ptr[q + 1]):
            n = order[t]
            Pc = PcS[3 * (t - ptr[q]) : 3 * (t - ptr[q]) + 3]
            for i in range(3):  # Delta varies by -Pc dx + dd
                dd[i] = cp[n + m, i] - cp[n, i] if two_sided else -cp[n, i]
            for i in range(3):
                rhs[i] = K_G[n, i, 0] * dd[0] + K_G[n, i, 1] * dd[1] + K_G[n, i, 2] * dd[2]
            if not local:
                Mq = middle[q, t - ptr[q]]
                for i in range(3):
                    for j in range(3):
                        Mq[i, j] = K_G[n, i, j]
            else:
                DP = right[q, 3 * (t - ptr[q]) : 3 * (t - ptr[q]) + 3]
                for i in range(3):
                    for j in range(nc):
                        DP[i, j] = K_G[n, i, 0] * Pc[0, j] + K_G[n, i, 1] * Pc[1, j] \
                            + K_G[n, i, 2] * Pc[2, j]
                e = elems[n]
                for i in range(3):
                    # St = [0 I 0 0] - RxT X[3:6, :12],  cth = -RxT X[3:6, 12]
                    for j in range(12):
                        acc = 0.0
                        for r in range(3):
                            st = 0.0
                            for s in range(3):
                                st -= RxT[n, r, s] * X[e, 3 + s, j]
                            if j == 3 + r:
                                st += 1.0
                            acc += Cth[n, i, r] * st
                        DP[i, j] -= acc
                    acc = 0.0
                    for r in range(3):
                        ct = 0.0
                        for s in range(3):
                            ct -= RxT[n, r, s] * X[e, 3 + s, 12]
                        acc += Cth[n, i, r] * ct
                    rhs[i] += acc
            f0, f1, f2 = f_A_G[n, 0], f_A_G[n, 1], f_A_G[n, 2]
            for i in range(nc):
                p0, p1, p2 = Pc[0, i], Pc[1, i], Pc[2, i]
                res[q, i] -= p0 * f0 + p1 * f1 + p2 * f2
                const[q, i] -= p0 * rhs[0] + p1 * rhs[1] + p2 * rhs[2]


def pair_terms(rows: dict, X: np.ndarray, elems: np.ndarray, m: int, two_sided: bool,
               K_G: np.ndarray, f_A_G: np.ndarray, RxT: np.ndarray | None, Cth: np.ndarray | None,
               ptr: np.ndarray, order: np.ndarray, store: dict | None = None):
    """Force stiffness, residual and constants of every element pair.

    Per point: ``Pc = [PtA, -PtB]`` with ``Pt = P_x - P_s X1`` on each side
    (the rows that :func:`element_terms` wrote into ``rows``), ``pair =
    Pc^T (K_G Pc - [Cth St, 0])``, ``res = -Pc^T f_A_G`` and ``const = -Pc^T (K_G
    dd + Cth cth)`` with ``dd = cp_B - cp_A`` (the frame terms with ``RxT``
    and ``Cth``, the interface frame only), summed over the points
    ``order[ptr[q]:ptr[q + 1]]`` of pair ``q``. The blocks are returned as
    their factors: ``pair[q] = PcS^T DPS`` over the stacked rows ``Pc`` and
    ``K_G Pc - [Cth St, 0]`` of the pair's points, which the band assembly
    multiplies out while it sums them (half the data of the blocks for two
    points per pair). In the global frame ``DPS`` is ``K_G Pc``: ``K_G`` of each
    point is kept instead (a ``FactoredBlocks`` with a ``middle``, an eighth
    of the data of ``DPS``), and the band assembly multiplies it in.

    Parameters
    ----------
    rows : dict
        :func:`pair_rows` of ``ptr, order``, filled by :func:`element_terms`.
    X : ndarray, shape (nelems, 12, 13)
        Condensation output of all elements (the interface frame reads it).
    elems : ndarray of int
        Element of each point (side A, then side B).
    m : int
        Number of points of side A.
    two_sided : bool
        Two layers, or a foundation.
    K_G, f_A_G : ndarray, shapes (m, 3, 3), (m, 3)
        Force stiffness and force on side A of each point (global basis,
        quadrature weight included).
    RxT, Cth : ndarray (m, 3, 3) or None
        The frame terms (interface frame), else None.
    ptr, order : ndarray of int
        The points of pair ``q``.
    store : dict, optional
        Arrays kept between calls.

    Returns
    -------
    pair : FactoredBlocks, shape (npairs, nc, nc)
        ``numpy.asarray(pair)`` forms the blocks.
    res, const : ndarray, shape (npairs, nc)
        ``nc`` is 24 for two layers, 12 for a foundation.

    Examples
    --------
    A foundation point at the middle of the only element, unit stiffness: it
    moves with the mean translation of the two nodes, so each translational
    node-node block is ``I / 4`` and a rigid translation meets a unit force.

    >>> import numpy as np
    >>> import skfem_reissner as sr
    >>> from skfem_reissner import DiscreteSystem
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 1), sr.Section(1, 1, 1, 1, 1, 1))
    >>> comp = DiscreteSystem(sr.Model([beam]))
    >>> _, K, _, X = comp.element_system(comp.initial, 1.0)
    >>> K, X = K.copy(), np.ascontiguousarray(X)
    >>> e, xi, ptr = np.array([0]), np.array([0.5]), np.array([0, 1])
    >>> kin = point_kinematics(comp.geometry, comp.ea, comp.initial, e, xi, np.zeros((1, 3)))
    >>> rows = pair_rows(ptr, np.array([0]), False)
    >>> _ = element_terms(kin, np.zeros((1, 3)), ptr, np.array([0]), e, comp.geometry,
    ...                   comp.ea, comp.eb, comp.initial, X, K, rows=rows)
    >>> pair, res, const = pair_terms(rows, X, e, 1, False, np.eye(3)[None], np.zeros((1, 3)),
    ...                               None, None, ptr, np.array([0]))
    >>> P = np.asarray(pair)[0]
    >>> bool(np.allclose(P[:3, :3], np.eye(3) / 4) and np.allclose(P[:3, 6:9], np.eye(3) / 4))
    True
    """
    store = {} if store is None else store
    npairs = ptr.shape[0] - 1
    nc = 24 if two_sided else 12
    left = rows["left"]
    maxpts = left.shape[1] // 3
    local = RxT is not None
    # the interface frame needs DP (its block is not Pc^T K_G Pc); the global
    # frame keeps K_G of each point, 1/8 of the data of DP
    name, rshape = ("pair_right", left.shape) if local else \
        ("pair_middle", (npairs, maxpts, 3, 3))
    if store.get(name) is None or store[name].shape != rshape:
        store[name] = np.zeros(rshape)
    right = store[name] if local else np.zeros((1, 3, nc))
    middle = store[name] if not local else np.zeros((1, 1, 3, 3))
    res = _buffer(store, "res", (npairs, nc))
    const = _buffer(store, "const", (npairs, nc))
    if not local:
        RxT = Cth = np.zeros((1, 3, 3))
    run_chunks(_pair_loop, npairs, _chunks(npairs), X, elems, m, two_sided,
               np.ascontiguousarray(K_G), np.ascontiguousarray(f_A_G), local,
               np.ascontiguousarray(RxT), np.ascontiguousarray(Cth), ptr, order, left,
               rows["cp"], right, middle, res, const)
    _finite("pair residual", res, const)
    if local:
        return FactoredBlocks(left, right), res, const
    return FactoredBlocks(left, middle=middle), res, const
