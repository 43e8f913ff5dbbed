"""The compiled passes of a Newton iteration over the arrays of a
:class:`~skfem_reissner.solvers.system.DiscreteSystem`: the element kernel's
inputs gathered from a state, the residual's sums and norms, the convergence
test, the scatter of nodal rows, the recovery of the element unknowns and the
update with the quaternions multiplied; and the whole Newton loop of one load
step of a small model of beams alone (:func:`_beam_newton`)."""

from __future__ import annotations

import numpy as np

from .._jit import _JIT, njit
from ..beam.element import _element_loop
from ..linalg.band_sweep import _sweep_back, _sweep_factor
from ..math.kernels import _coefficients, _qmul

#: Round-off allowance: a residual counts as at the floor of double precision
#: below this many machine epsilons times the magnitudes that enter it.
ROUNDOFF = 1e3 * np.finfo(float).eps
_TINY = float(np.finfo(float).tiny)  # the smallest normal double

# ---------------------------------------------------------------------------
# the rest of a Newton iteration: gathers, sums, norms and the update, each
# one compiled pass over preallocated arrays (solver.DiscreteSystem calls them)
# ---------------------------------------------------------------------------


@njit(**_JIT)
def _gather_ends(r, q, strain, curvature, force, moment, ea, eb, L, K0, tol,
                 r_a, q_a, r_b, q_b, Gamma, kappa_M, N_G, M_G,
                 locked):  # pragma: no cover - compiled
    """The element kernel's inputs from a state (component-first arrays):
    the end nodes' positions and quaternions and the element unknowns,
    element-first, and the elements whose closure map loses rank (what
    ``beam.geometry.closure_rank_loss`` computes: ``|sinc(|phi| / 2 pi)| < tol``)."""
    for e in range(ea.shape[0]):
        a, b = ea[e], eb[e]
        for i in range(3):
            r_a[e, i] = r[i, a]
            r_b[e, i] = r[i, b]
            Gamma[e, i] = strain[i, e]
            kappa_M[e, i] = curvature[i, e]
            N_G[e, i] = force[i, e]
            M_G[e, i] = moment[i, e]
        for i in range(4):
            q_a[e, i] = q[i, a]
            q_b[e, i] = q[i, b]
        t2 = 0.0
        for i in range(3):
            p = L[e] * (curvature[i, e] + K0[e, i])
            t2 += p * p
        y = np.pi * (np.sqrt(t2) / (2.0 * np.pi))
        if y == 0.0:
            y = np.pi * 1e-20  # numpy.sinc's substitute at 0
        locked[e] = abs(np.sin(y) / y) < tol


@njit(**_JIT)
def _scatter_rows(out, dofs, a, b, subtract):  # pragma: no cover - compiled
    """``out[dofs[e, j]] += a[e, j]`` (``- b[e, j]`` with ``subtract``) over the
    first ``dofs.shape[1]`` columns of ``a`` and ``b``, in place."""
    for e in range(dofs.shape[0]):
        for j in range(dofs.shape[1]):
            if subtract:
                out[dofs[e, j]] += a[e, j] - b[e, j]
            else:
                out[dofs[e, j]] += a[e, j]


@njit(**_JIT)
def _max_abs_at(v, best, at, i):  # pragma: no cover - compiled
    """Running largest ``|v|`` and its index; the first NaN sticks."""
    a = abs(v)
    if a > best or (np.isnan(a) and not np.isnan(best)):
        return a, i
    return best, at


@njit(**_JIT)
def _residual_norms(F, R, free, force, moment, g, L, targets, out, where):
    # pragma: no cover - compiled
    """Largest entries for the convergence test of ``solver._residual_check``.

    ``out``: external force and moment, reaction force and moment (held
    dofs), element end force and moment, free-dof force and moment
    residuals, the element force, moment, position closure (over ``L``)
    rows and the rotation closure rows, the targets' translations and
    rotations; ``where`` the index of the six residuals (node or element
    times 3 plus the component, -1 if there is none). NaN propagates.
    """
    for i in range(out.shape[0]):
        out[i] = 0.0
    for i in range(where.shape[0]):
        where[i] = -1
    for k in range(6):
        out[6 + k] = -1.0
    nn = F.shape[0] // 6
    for n in range(nn):
        for c in range(6):
            d = 6 * n + c
            h = c // 3  # 0 translation, 1 rotation
            out[h], _ = _max_abs_at(F[d], out[h], 0, 0)
            out[10 + h], _ = _max_abs_at(targets[d], out[10 + h], 0, 0)
            # free dofs: the residual; held dofs: the reaction (0 in the other,
            # so that a NaN residual does not make the reaction scale NaN)
            rf = R[d] if free[d] else 0.0
            rc = 0.0 if free[d] else R[d]
            out[6 + h], where[h] = _max_abs_at(rf, out[6 + h], where[h], 3 * n + c - 3 * h)
            out[2 + h], _ = _max_abs_at(rc, out[2 + h], 0, 0)
    ne = g.shape[0]
    for e in range(ne):
        for c in range(3):
            out[4], _ = _max_abs_at(force[c, e], out[4], 0, 0)
            out[5], _ = _max_abs_at(moment[c, e], out[5], 0, 0)
            i = 3 * e + c
            out[8], where[2] = _max_abs_at(g[e, 12 + c] / L[e], out[8], where[2], i)
            out[9], where[3] = _max_abs_at(g[e, 15 + c] / L[e], out[9], where[3], i)
            out[12], where[4] = _max_abs_at(g[e, 18 + c] / L[e], out[12], where[4], i)
            out[13], where[5] = _max_abs_at(g[e, 21 + c], out[13], where[5], i)
    for k in (6, 7, 8, 9, 12, 13):
        if out[k] < 0.0:  # noqa: PLR1730 - nothing there (a NaN stays)
            out[k] = 0.0


@njit(**_JIT)
def _update_state(r, q, strain, curvature, force, moment, dx, X, dofs, rate, dlam, coef, xs,
                  r1, q1, strain1, curvature1, force1, moment1):  # pragma: no cover - compiled
    """Recovery of the element increments and the update of ``solver.apply_increment``.

    ``dy = -(X[:, :, 12] + X[:, :, :12] dx[dofs]) - dlam rate`` (``rate``
    (n, 12) or empty), positions and element unknowns added, the
    quaternions ``exp(dtheta / 2) o q`` renormalised, into the ``*1``
    arrays. Returns the largest position and rotation increments.
    """
    nn = r.shape[1]
    dr = 0.0
    dt = 0.0
    for n in range(nn):
        for i in range(3):
            v = dx[6 * n + i]
            r1[i, n] = r[i, n] + v
            a = abs(v)
            if a > dr or np.isnan(a):
                dr = a
        t = (dx[6 * n + 3], dx[6 * n + 4], dx[6 * n + 5])
        for i in range(3):
            a = abs(t[i])
            if a > dt or np.isnan(a):
                dt = a
        x = t[0] * t[0] + t[1] * t[1] + t[2] * t[2]
        hs = _coefficients(x, coef, xs)[1]
        p = _qmul((np.cos(0.5 * np.sqrt(x)), hs * t[0], hs * t[1], hs * t[2]),
                  (q[0, n], q[1, n], q[2, n], q[3, n]))
        s = np.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3])
        for i in range(4):
            q1[i, n] = p[i] / s
    with_rate = rate.shape[0] == dofs.shape[0] and dlam != 0.0
    for e in range(dofs.shape[0]):
        for i in range(12):
            v = X[e, i, 12]
            for j in range(12):
                v += X[e, i, j] * dx[dofs[e, j]]
            v = -v
            if with_rate:
                v -= dlam * rate[e, i]
            c = i % 3
            if i < 3:
                strain1[c, e] = strain[c, e] + v
            elif i < 6:
                curvature1[c, e] = curvature[c, e] + v
            elif i < 9:
                force1[c, e] = force[c, e] + v
            else:
                moment1[c, e] = moment[c, e] + v
    return dr, dt


@njit(**_JIT)
def _beam_residual(lam, F_dead, dofs, g, free, force, moment, L, targets, F, R, norms,
                   where):  # pragma: no cover - compiled
    """The loads, nodal residual and convergence norms of a model of beams alone
    (dead loads) after the element loop, in one call: ``F = lam F_dead``, ``R =
    sum g - F`` (``solver.DiscreteSystem.nodal_residual``) and the norms of
    ``_residual_check``, the same passes in the same order (so the same numbers
    to the bit). The element kernel is called apart: compiled into a caller,
    numba would optimise its code once more (seconds of a first run)."""
    for i in range(F.shape[0]):
        F[i] = lam * F_dead[i]
        R[i] = -F[i]
    _scatter_rows(R, dofs, g, g, False)
    _residual_norms(F, R, free, force, moment, g, L, targets, norms, where)


@njit(**_JIT)
def _larger(a, b):  # pragma: no cover - compiled
    """The larger of two numbers, NaN if either is."""
    if np.isnan(a) or a > b:
        return a
    return b


@njit(**{**_JIT, "error_model": "numpy"})
def _residual_test(v, lam, dl_force_scale, dl_moment_scale, size, force_tol, moment_tol,
                   displacement_tol, rotation_tol, kitf, xmax, Lmin,
                   parts):  # pragma: no cover - compiled
    """The convergence test of ``iteration._residual_check`` on the largest entries
    ``v`` of :func:`_residual_norms`: returns ``(scaled, at_floor, targets_ok,
    worst)`` and the six scaled residuals in ``parts`` (force, moment, element
    force, element moment, position closure, rotation closure; ``worst`` the
    first largest of them, or the first whose own residual is NaN). NaN
    anywhere gives a NaN ``scaled``.

    The scales: ``F_s`` the largest external force, reaction, element end force
    or distributed force (times ``|lam|``), ``M_s`` the same of the moments, with
    ``F_s >= M_s / size`` and ``M_s >= F_s size``. The round-off floors (when
    ``scaled > 1``): ``ROUNDOFF`` times the magnitudes a row sums, ``kitf |x|``
    added for penalty-like interfaces of stiffness ``kitf``, ``xmax`` the
    coordinate scale, ``Lmin`` the shortest element.
    """
    fscale = _larger(_larger(v[0], v[2]), _larger(v[4], abs(lam) * dl_force_scale))
    mscale = _larger(_larger(v[1], v[3]), _larger(v[5], abs(lam) * dl_moment_scale))
    fscale = _larger(_larger(fscale, mscale / size), 1e-300)
    mscale = _larger(mscale, fscale * size)
    # a tolerance far below double precision must not underflow to zero (0 / 0)
    tol_f = _larger(force_tol * fscale, _TINY)
    tol_m = _larger(moment_tol * mscale, _TINY)
    parts[0] = v[6] / tol_f
    parts[1] = v[7] / tol_m
    parts[2] = v[8] / tol_f
    parts[3] = v[9] / tol_m
    parts[4] = v[12] / displacement_tol
    parts[5] = v[13] / rotation_tol
    # the worst part: the first whose own residual is NaN (where the NaN came
    # from, rather than a scale it made NaN), else the first largest (a NaN first)
    raw = (v[6], v[7], v[8], v[9], v[12], v[13])
    worst = -1
    for k in range(6):
        if np.isnan(raw[k]):
            worst = k
            break
    if worst < 0:
        worst = 0
        for k in range(1, 6):
            if parts[k] > parts[worst] or (np.isnan(parts[k]) and not np.isnan(parts[worst])):
                worst = k
    scaled = parts[worst]
    targets_ok = v[10] <= displacement_tol * size and v[11] <= rotation_tol
    at_floor = scaled <= 1.0
    if scaled > 1.0 and np.isfinite(scaled):
        floor_f = ROUNDOFF * (fscale + kitf * xmax)
        floor_m = ROUNDOFF * (mscale + (fscale + kitf * xmax) * xmax)
        at_floor = (parts[0] * tol_f <= max(tol_f, floor_f)
                    and parts[1] * tol_m <= max(tol_m, floor_m)
                    and parts[2] * tol_f <= max(tol_f, floor_f)
                    and parts[3] * tol_m <= max(tol_m, floor_m)
                    and parts[4] * displacement_tol <= max(displacement_tol,
                                                           ROUNDOFF * xmax / Lmin)
                    and parts[5] * rotation_tol <= max(rotation_tol, ROUNDOFF))
    return scaled, at_floor, targets_ok, worst


@njit(**_JIT)
def _accepted(scaled, at_floor, dr, dt, displacement_tol, rotation_tol, size,
              xmax):  # pragma: no cover - compiled
    """The acceptance of ``iteration._accept`` after an increment of largest
    position ``dr`` and rotation ``dt``: the increment at round-off, or below its
    tolerances with the residual within its own (``scaled <= 1``) or at its floor."""
    if dr <= ROUNDOFF * xmax and dt <= ROUNDOFF:
        return True
    small = (dr <= max(displacement_tol * size, ROUNDOFF * xmax)
             and dt <= max(rotation_tol, ROUNDOFF))
    return small and (scaled <= 1.0 or at_floor)


@njit(**_JIT)
def _beam_newton(state, gather, loop, loop_tail, residual, F, R, norms, parts, sweep_head,
                 xt, sweep_tail, back_sizes, back_ring, fd, rhs, dx, update, lam, test,
                 max_iterations, history):  # pragma: no cover - compiled
    """The Newton loop of one load step of a small model of beams alone, compiled
    whole: ``iteration._FusedIteration``'s passes (``_gather_ends``, the element
    loop, :func:`_beam_residual` with the test of :func:`_residual_test`; the
    right-hand side, the planned band sweep, the recovery and update of
    :func:`_update_state`) and the acceptance of :func:`_accepted`, in the
    order of ``newton._newton``; it calls the kernels the general path calls
    (so that a first run finds them compiled, by it or by the compile helper).

    ``state`` the six arrays of the state to start from (left as they are),
    ``test`` the scalars of :func:`_residual_test` from ``dl_force_scale`` to
    ``Lmin`` (``kitf`` zero) and ``history`` at least ``max_iterations + 1``
    long, given the scaled residuals. Returns ``(status, iterations, dr, dt,
    info, worst, state)``: status 0 converged (``state`` the accepted one,
    ``R`` its nodal residual), else 1 non-finite residual, 2 zero pivot
    (``info`` of the sweep), 3 non-finite solution, 4 no convergence in
    ``max_iterations`` (``state`` the last iterate); ``worst`` the part of the
    last test's largest scaled residual (``parts`` and ``norms`` hold that test).
    """
    r, q, strain, curvature, force, moment = state
    L = loop[0]
    dl_f, dl_m, size, force_tol, moment_tol, displacement_tol, rotation_tol, xmax, Lmin = test
    F_dead, dofs, g, free, targets = residual
    f, X = loop[17], loop[18]  # after the static (5), ends (9), compliance, g, K
    _, no_rate, coef, xs = update
    dr = 0.0
    dt = 0.0
    for it in range(max_iterations + 1):
        _gather_ends(r, q, strain, curvature, force, moment, *gather)
        _element_loop(*loop, lam, *loop_tail)
        _beam_residual(lam, F_dead, dofs, g, free, force, moment, L, targets, F, R, norms[0],
                       norms[1])
        scaled, at_floor, targets_ok, worst = _residual_test(
            norms[0], lam, dl_f, dl_m, size, force_tol, moment_tol, displacement_tol,
            rotation_tol, 0.0, xmax, Lmin, parts)
        history[it] = scaled
        state = (r, q, strain, curvature, force, moment)
        if not np.isfinite(scaled):
            return 1, it, dr, dt, 0, worst, state
        if it > 0 and targets_ok and _accepted(scaled, at_floor, dr, dt, displacement_tol,
                                               rotation_tol, size, xmax):
            return 0, it, dr, dt, 0, worst, state
        if it == max_iterations:
            return 4, it, dr, dt, 0, worst, state
        # the right-hand side of iteration._increment without prescribed
        # increments, -R + sum (g - f), its free rows into xt[0]
        for i in range(R.shape[0]):
            rhs[i] = -R[i]
        _scatter_rows(rhs, dofs, g, f, True)
        for i in range(fd.shape[0]):
            xt[0, i] = rhs[fd[i]]
        info = _sweep_factor(*sweep_head, xt, *sweep_tail)
        if info != 0:
            return 2, it, dr, dt, info, worst, state
        _sweep_back(*back_sizes, xt, *back_ring)
        for i in range(fd.shape[0]):
            if not np.isfinite(xt[0, i]):
                return 3, it, dr, dt, 0, worst, state
        for i in range(dx.shape[0]):
            dx[i] = 0.0
        for i in range(fd.shape[0]):
            dx[fd[i]] = xt[0, i]
        # the recovery and update of iteration._recover
        r1, q1 = np.empty_like(r), np.empty_like(q)
        strain1, curvature1 = np.empty_like(strain), np.empty_like(curvature)
        force1, moment1 = np.empty_like(force), np.empty_like(moment)
        dr, dt = _update_state(r, q, strain, curvature, force, moment, dx, X, dofs, no_rate,
                               0.0, coef, xs, r1, q1, strain1, curvature1, force1, moment1)
        r, q, strain, curvature, force, moment = r1, q1, strain1, curvature1, force1, moment1
    return 4, max_iterations, dr, dt, 0, 0, (r, q, strain, curvature, force, moment)
