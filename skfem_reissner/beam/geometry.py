"""The strain-based quaternion beam element: formulation and reference data.

The element's reference geometry (:class:`ElementGeometry`,
:func:`element_geometry`) and the rank-loss test of wound elements
(:func:`closure_rank_loss`, :func:`lock_weight`), pure numpy. The element
equations and their condensation are computed by the compiled kernel
(:func:`skfem_reissner.beam.element.element_system`); the numpy oracle
that the tests compare it with lives in ``tests/numpy_beam.py``. Arrays here
are *batch first*: vectors (n, 3), quaternions (n, 4), matrices (n, 3, 3).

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
condenses ``y`` statically, leaving a 12 x 12 nodal element matrix.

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

from ..math import rotations as rot

__all__ = [
    "ElementGeometry",
    "closure_rank_loss",
    "element_geometry",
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


def closure_rank_loss(geometry: ElementGeometry, curvature: np.ndarray,
                      tol: float = LOCK_BAND) -> np.ndarray:
    """Elements whose closure map loses rank: ``|phi|`` near a multiple of 2 pi.

    The smallest singular value of ``T(phi)`` is ``sigma = |sin(t/2) /
    (t/2)|``, ``t = |phi|``; it vanishes at ``t = 2 pi k``, ``k >= 1``, in
    the plane normal to ``phi`` (at ``t = 2 pi k``, ``T = n n^T``, ``n =
    phi / t``). Elements with ``sigma < tol`` are *locked*, and two things
    are done for them:

    * **Equations** (``element._locked_rows``). A full turn averages the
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
    * **Condensation** (``element._element``). The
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
