"""Batched kernels for unit quaternions, rotation vectors and the SO(3) tangent map.

Conventions
-----------
* Quaternions are scalar-first, ``q = [w, x, y, z]``.
* Arrays are component-first with any batch shape trailing: a quaternion has
  shape ``(4, ...)``, a vector ``(3, ...)``, a matrix ``(3, 3, ...)`` or
  ``(4, 4, ...)``.  Every function accepts a single item (e.g. shape ``(4,)``) or
  a batch (e.g. ``(4, n)`` or ``(4, n, m)``); batch shapes of several arguments
  are broadcast against each other.
* A rotation vector ``phi`` (shape ``(3, ...)``) is the rotation by the angle
  ``|phi|`` about the axis ``phi / |phi|``.  Its quaternion is
  ``exp(phi / 2) = [cos(|phi|/2), sin(|phi|/2) phi / |phi|]``.
* A vector is rotated as ``R(q) a = q o a o q*``.

Functions of rotation vectors (``from_rotation_vector``, ``exp_matrix``, the
``tangent_map*`` family) and ``to_rotation_vector`` never call ``np.abs`` or
``np.conj`` on their inputs (masks only look at real parts);
the angle is ``sqrt(phi . phi)`` and every coefficient is an even function of it,
so they accept complex input and can be differentiated by the complex step.
Near ``|phi| = 0`` the coefficients are evaluated by explicit Taylor series in
``theta**2``; the switch points are chosen such that series and closed form
agree to about 1e-15 relative.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from math import comb, factorial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "axial",
    "conjugate",
    "exp_matrix",
    "from_matrix",
    "from_rotation_vector",
    "multiply",
    "normalize",
    "phi_left",
    "phi_right",
    "rotate",
    "rotate_inverse",
    "rotation_matrix_4x4",
    "skew",
    "tangent_map",
    "tangent_map_apply",
    "tangent_map_derivative",
    "tangent_map_inverse",
    "tangent_map_second_derivative",
    "tangent_map_transpose_apply",
    "to_matrix",
    "to_rotation_vector",
]

Array = NDArray[Any]


# ---------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------


def _stack(*comps: Any) -> Array:
    """Stack components (broadcast against each other) along a new first axis."""
    arrs = [np.asarray(c) for c in comps]
    shape = np.broadcast_shapes(*(a.shape for a in arrs))
    out = np.empty((len(arrs),) + shape, dtype=np.result_type(*arrs, 1.0))
    for i, a in enumerate(arrs):
        out[i] = a
    return out


def _matrix(rows: list[list[Any]]) -> Array:
    """Assemble a (k, k, ...) array from a nested list of component arrays."""
    arrs = [[np.asarray(c) for c in row] for row in rows]
    flat = [a for row in arrs for a in row]
    shape = np.broadcast_shapes(*(a.shape for a in flat))
    out = np.empty((len(arrs), len(arrs[0])) + shape, dtype=np.result_type(*flat, 1.0))
    for i, row in enumerate(arrs):
        for j, a in enumerate(row):
            out[i, j] = a
    return out


def _vec(v: ArrayLike, name: str = "v", n: int = 3) -> Array:
    arr = np.asarray(v)
    if arr.ndim < 1 or arr.shape[0] != n:
        raise ValueError(f"{name} must have shape ({n}, ...), got {arr.shape}")
    return arr


def _dot(a: Array, b: Array) -> Array:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Array, b: Array) -> Array:
    return _stack(
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def _batch(*arrays: tuple[Array, int]) -> tuple[Array, ...]:
    """Broadcast the trailing batch shapes of ``(array, n_leading_axes)`` pairs."""
    shape = np.broadcast_shapes(*(a.shape[k:] for a, k in arrays))
    out = []
    for a, k in arrays:
        # insert unit axes between the component axes and the batch axes first
        a = a.reshape(a.shape[:k] + (1,) * (len(shape) + k - a.ndim) + a.shape[k:])
        out.append(np.broadcast_to(a, a.shape[:k] + shape))
    return tuple(out)


def _spin_matrix(diag: Array, k_skew: Array, k_outer: Array, phi: Array) -> Array:
    """``diag I + k_skew [phi]x + k_outer phi phi^T``, shape (3, 3, ...)."""
    p0, p1, p2 = phi[0], phi[1], phi[2]
    o01 = k_outer * p0 * p1
    o02 = k_outer * p0 * p2
    o12 = k_outer * p1 * p2
    s0, s1, s2 = k_skew * p0, k_skew * p1, k_skew * p2
    return _matrix(
        [
            [diag + k_outer * p0 * p0, o01 - s2, o02 + s1],
            [o01 + s2, diag + k_outer * p1 * p1, o12 - s0],
            [o02 - s1, o12 + s0, diag + k_outer * p2 * p2],
        ]
    )


# ---------------------------------------------------------------------------
# scalar coefficient functions of x = theta**2 (series near 0, closed form else)
# ---------------------------------------------------------------------------


def _bernoulli(n: int) -> list[Fraction]:
    """Bernoulli numbers B_0 ... B_n (B_1 = -1/2)."""
    b = [Fraction(1)]
    for m in range(1, n + 1):
        b.append(-sum(comb(m + 1, k) * b[k] for k in range(m)) / Fraction(m + 1))
    return b


_B = _bernoulli(80)


def _alpha_term(k: int) -> Fraction:
    return Fraction((-1) ** k, factorial(2 * k + 2))


def _beta_term(k: int) -> Fraction:
    return Fraction((-1) ** k, factorial(2 * k + 3))


# name -> (exact Taylor coefficient of x**k, switch angle theta_s)
_TERMS: dict[str, tuple[Callable[[int], Fraction], float]] = {
    # sin(theta) / theta
    "sinc": (lambda k: Fraction((-1) ** k, factorial(2 * k + 1)), 0.5),
    # sin(theta / 2) / theta
    "half_sinc": (lambda k: Fraction((-1) ** k, 2 ** (2 * k + 1) * factorial(2 * k + 1)), 0.5),
    # (1 - cos theta) / theta**2
    "alpha": (_alpha_term, 0.5),
    # (theta - sin theta) / theta**3
    "beta": (_beta_term, 1.5),
    # alpha'(theta) / theta = 2 d alpha / dx
    "a1": (lambda k: 2 * (k + 1) * _alpha_term(k + 1), 2.0),
    # beta'(theta) / theta
    "b1": (lambda k: 2 * (k + 1) * _beta_term(k + 1), 2.5),
    # a1'(theta) / theta = 4 d^2 alpha / dx^2
    "a2": (lambda k: 4 * (k + 1) * (k + 2) * _alpha_term(k + 2), 3.5),
    # b1'(theta) / theta
    "b2": (lambda k: 4 * (k + 1) * (k + 2) * _beta_term(k + 2), 4.5),
    # (1 - (theta/2) cot(theta/2)) / theta**2  (radius of convergence 2 pi)
    "gamma": (lambda k: -((-1) ** (k + 1)) * _B[2 * k + 2] / factorial(2 * k + 2), 1.5),
}


def _build_series() -> dict[str, tuple[tuple[float, ...], float]]:
    """Truncate each series where the next term is below 2**-64 of the first."""
    table: dict[str, tuple[tuple[float, ...], float]] = {}
    for name, (term, theta_s) in _TERMS.items():
        xs = Fraction(theta_s) ** 2
        c0 = abs(term(0))
        coeffs = [term(0)]
        k = 1
        while abs(term(k)) * xs**k >= c0 / 2**64:
            coeffs.append(term(k))
            k += 1
        table[name] = (tuple(float(c) for c in coeffs), float(xs))
    return table


#: name -> (Taylor coefficients in x = theta**2, switch value of x).
_SERIES = _build_series()


class _Trig:
    """Lazily evaluated trigonometric values of ``theta = sqrt(x)``."""

    def __init__(self, x: Array) -> None:
        self.x = x
        self.t = np.sqrt(x)
        self._cache: dict[str, Array] = {}

    def _get(self, key: str, fn: Callable[[], Array]) -> Array:
        if key not in self._cache:
            self._cache[key] = fn()
        return self._cache[key]

    @property
    def s(self) -> Array:  # sin(theta) = 2 sin(theta/2) cos(theta/2)
        return self._get("s", lambda: 2.0 * self.h * self.hc)

    @property
    def c(self) -> Array:  # cos(theta) = (cos(theta/2) - sin(theta/2)) (cos + sin)
        return self._get("c", lambda: (self.hc - self.h) * (self.hc + self.h))

    @property
    def h(self) -> Array:  # sin(theta / 2)
        return self._get("h", lambda: np.sin(0.5 * self.t))

    @property
    def hc(self) -> Array:  # cos(theta / 2)
        return self._get("hc", lambda: np.cos(0.5 * self.t))


_CLOSED: dict[str, Callable[[_Trig], Array]] = {
    "sinc": lambda g: g.s / g.t,
    "half_sinc": lambda g: g.h / g.t,
    "alpha": lambda g: 2.0 * g.h * g.h / g.x,
    "beta": lambda g: (g.t - g.s) / (g.x * g.t),
    "a1": lambda g: (g.t * g.s - 4.0 * g.h * g.h) / (g.x * g.x),
    "b1": lambda g: (3.0 * g.s - g.t * g.c - 2.0 * g.t) / (g.x * g.x * g.t),
    "a2": lambda g: (g.x * g.c - 5.0 * g.t * g.s + 16.0 * g.h * g.h) / (g.x * g.x * g.x),
    "b2": lambda g: (
        (g.x * g.s - 14.0 * g.t * g.h * g.h + 15.0 * (g.t - g.s)) / (g.x * g.x * g.x * g.t)
    ),
    "gamma": lambda g: (1.0 - 0.5 * g.t * g.hc / g.h) / g.x,
}


def _horner(coeffs: tuple[float, ...], x: Array) -> Array:
    r = np.full_like(x, coeffs[-1])
    for c in coeffs[-2::-1]:
        r = r * x + c
    return r


def _coefficients(x: ArrayLike, names: tuple[str, ...]) -> list[Array]:
    """Evaluate the named even coefficient functions at ``x = theta**2``.

    For ``x < x_s`` (the switch of each function) the truncated Taylor series is
    used, otherwise the closed form; the choice is made per entry with a mask
    (the series is evaluated on the masked entries only).  The closed forms are
    evaluated at a harmless substitute value where the series is selected, so
    no division by zero occurs.
    """
    x = np.asarray(x)
    if not np.iscomplexobj(x):
        x = x.astype(float, copy=False)
    xr = x.real
    x_min = min(_SERIES[n][1] for n in names)
    trig = _Trig(np.where(xr < x_min, x_min, x))
    out = []
    for name in names:
        coeffs, xs = _SERIES[name]
        small = xr < xs
        if small.all():
            out.append(_horner(coeffs, x))
        elif not small.any():
            out.append(_CLOSED[name](trig))
        else:
            value = _CLOSED[name](trig)
            value[small] = _horner(coeffs, x[small])
            out.append(value)
    return out


# ---------------------------------------------------------------------------
# quaternion algebra
# ---------------------------------------------------------------------------


def multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Quaternion product ``p o q``.

    Parameters
    ----------
    p, q : array_like, shape (4, ...)
        Scalar-first quaternions; batch shapes broadcast.

    Returns
    -------
    ndarray, shape (4, ...)
        ``[p0 q0 - p.q, p0 q + q0 p + p x q]``.

    Examples
    --------
    >>> i, j = np.array([0., 1, 0, 0]), np.array([0., 0, 1, 0])
    >>> print(multiply(i, j))
    [0. 0. 0. 1.]
    """
    p, q = _vec(p, "p", 4), _vec(q, "q", 4)
    p0, p1, p2, p3 = p[0], p[1], p[2], p[3]
    q0, q1, q2, q3 = q[0], q[1], q[2], q[3]
    return _stack(
        p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
        p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
        p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
        p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
    )


def conjugate(q: ArrayLike) -> Array:
    """Quaternion conjugate ``q* = [w, -x, -y, -z]``.

    Parameters
    ----------
    q : array_like, shape (4, ...)

    Returns
    -------
    ndarray, shape (4, ...)

    Examples
    --------
    >>> print(conjugate([1., 2, 3, 4]))
    [ 1. -2. -3. -4.]
    """
    q = _vec(q, "q", 4)
    out = np.array(q, dtype=np.result_type(q, 1.0), copy=True)
    out[1:] *= -1
    return out


def normalize(q: ArrayLike) -> Array:
    """Scale quaternions to unit norm.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        Non-zero quaternions.

    Returns
    -------
    ndarray, shape (4, ...)
        ``q / |q|``.

    Examples
    --------
    >>> print(normalize([2., 0, 0, 0]))
    [1. 0. 0. 0.]
    """
    q = _vec(q, "q", 4)
    return q / np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors: ``R(q) v = q o [0, v] o q*``.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        Unit quaternions (not normalised here: a non-unit ``q`` also scales by
        ``|q|**2``, exactly as ``q o v o q*`` does).
    v : array_like, shape (3, ...)
        Vectors; batch shapes broadcast with ``q``.

    Returns
    -------
    ndarray, shape (3, ...)

    Examples
    --------
    >>> q = from_rotation_vector([0, 0, np.pi / 2])
    >>> print(np.round(rotate(q, [1., 0, 0]), 12) + 0.0)
    [0. 1. 0.]
    """
    q, v = _batch((_vec(q, "q", 4), 1), (_vec(v, "v"), 1))
    w, u = q[0], q[1:]
    cr = _cross(u, v)
    return (w * w - _dot(u, u)) * v + (2.0 * _dot(u, v)) * u + (2.0 * w) * cr


def rotate_inverse(q: ArrayLike, v: ArrayLike) -> Array:
    """Rotate vectors by the inverse rotation: ``R(q)^T v = q* o [0, v] o q``.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        Unit quaternions.
    v : array_like, shape (3, ...)

    Returns
    -------
    ndarray, shape (3, ...)

    Examples
    --------
    >>> q = from_rotation_vector([0, 0, np.pi / 2])
    >>> print(np.round(rotate_inverse(q, [0., 1, 0]), 12) + 0.0)
    [1. 0. 0.]
    """
    q, v = _batch((_vec(q, "q", 4), 1), (_vec(v, "v"), 1))
    w, u = q[0], q[1:]
    cr = _cross(u, v)
    return (w * w - _dot(u, u)) * v + (2.0 * _dot(u, v)) * u - (2.0 * w) * cr


def skew(v: ArrayLike) -> Array:
    """Cross-product matrix: ``skew(a) @ b = a x b``.

    Parameters
    ----------
    v : array_like, shape (3, ...)

    Returns
    -------
    ndarray, shape (3, 3, ...)

    Examples
    --------
    >>> print(skew([1., 2, 3]))
    [[ 0. -3.  2.]
     [ 3.  0. -1.]
     [-2.  1.  0.]]
    """
    v = _vec(v)
    z = np.zeros_like(v[0])
    return _matrix([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


def axial(S: ArrayLike) -> Array:
    """Axial vector of the skew part of ``S`` (inverse of :func:`skew`).

    Parameters
    ----------
    S : array_like, shape (3, 3, ...)

    Returns
    -------
    ndarray, shape (3, ...)
        ``a`` with ``skew(a) = (S - S^T) / 2``.

    Examples
    --------
    >>> print(axial(skew([1., 2, 3])))
    [1. 2. 3.]
    """
    S = np.asarray(S)
    if S.ndim < 2 or S.shape[:2] != (3, 3):
        raise ValueError(f"S must have shape (3, 3, ...), got {S.shape}")
    return 0.5 * _stack(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


def phi_left(q: ArrayLike) -> Array:
    """Left product matrix ``Phi_L(p)`` with ``p o q = Phi_L(p) q``.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        The left factor.

    Returns
    -------
    ndarray, shape (4, 4, ...)

    Examples
    --------
    >>> p, q = np.array([1., 2, 3, 4]), np.array([.5, -1, 0, 2])
    >>> bool(np.allclose(phi_left(p) @ q, multiply(p, q)))
    True
    """
    q = _vec(q, "q", 4)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return _matrix([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


def phi_right(q: ArrayLike) -> Array:
    """Right product matrix ``Phi_R(q)`` with ``p o q = Phi_R(q) p``.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        The right factor.

    Returns
    -------
    ndarray, shape (4, 4, ...)

    Examples
    --------
    >>> p, q = np.array([1., 2, 3, 4]), np.array([.5, -1, 0, 2])
    >>> bool(np.allclose(phi_right(q) @ p, multiply(p, q)))
    True
    """
    q = _vec(q, "q", 4)
    w, x, y, z = q[0], q[1], q[2], q[3]
    return _matrix([[w, -x, -y, -z], [x, w, z, -y], [y, -z, w, x], [z, y, -x, w]])


def _rotation_entries(q: Array) -> list[list[Array]]:
    w, x, y, z = q[0], q[1], q[2], q[3]
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return [
        [ww + xx - yy - zz, 2.0 * (xy - wz), 2.0 * (xz + wy)],
        [2.0 * (xy + wz), ww - xx + yy - zz, 2.0 * (yz - wx)],
        [2.0 * (xz - wy), 2.0 * (yz + wx), ww - xx - yy + zz],
    ]


def to_matrix(q: ArrayLike) -> Array:
    """Rotation matrix ``R(q)`` of unit quaternions.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        Unit quaternions.  No normalisation is done: the homogeneous quadratic
        form is used, so a non-unit ``q`` gives ``|q|**2`` times a rotation.

    Returns
    -------
    ndarray, shape (3, 3, ...)

    Examples
    --------
    >>> print(np.round(to_matrix(from_rotation_vector([0, 0, np.pi / 2])), 12) + 0.0)
    [[ 0. -1.  0.]
     [ 1.  0.  0.]
     [ 0.  0.  1.]]
    """
    q = _vec(q, "q", 4)
    return _matrix(_rotation_entries(q))


def rotation_matrix_4x4(q: ArrayLike) -> Array:
    """The 4x4 matrix ``Q(q) = Phi_L(q) Phi_R(q*)``.

    ``Q(q) [s, a] = q o [s, a] o q*``; it is block diagonal,
    ``diag(|q|**2, R(q))``, and acts on pure quaternions ``[0, a]`` as ``R(q)``.

    Parameters
    ----------
    q : array_like, shape (4, ...)

    Returns
    -------
    ndarray, shape (4, 4, ...)

    Examples
    --------
    >>> q = normalize([1., 2, 3, 4])
    >>> bool(np.allclose(rotation_matrix_4x4(q), phi_left(q) @ phi_right(conjugate(q))))
    True
    """
    q = _vec(q, "q", 4)
    r = _rotation_entries(q)
    n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
    z = np.zeros_like(n2)
    return _matrix([[n2, z, z, z]] + [[z] + row for row in r])


def from_matrix(R: ArrayLike) -> Array:
    """Unit quaternion of a rotation matrix (largest-diagonal branch).

    The symmetric matrix ``K = 4 q q^T`` is formed from the entries of ``R``
    (``K_00 = 1 + tr R``, ``K_11 = 1 + R_00 - R_11 - R_22``, ...,
    ``K_01 = R_21 - R_12``, ``K_12 = R_01 + R_10``, ...).  The column of ``K``
    with the largest diagonal entry (always ``>= 1``) divided by
    ``2 sqrt(K_kk)`` is ``+-q``; this is accurate for all angles including
    180 degrees.

    Parameters
    ----------
    R : array_like, shape (3, 3, ...)
        Rotation matrices (slightly non-orthogonal input is tolerated; the
        result is normalised).

    Returns
    -------
    ndarray, shape (4, ...)
        Unit quaternions with ``w >= 0`` (for ``w == 0``, i.e. exactly 180
        degrees, the overall sign is that of the selected branch).

    Examples
    --------
    >>> q = from_matrix(np.diag([1., -1, -1]))
    >>> print(q + 0.0)
    [0. 1. 0. 0.]
    """
    R = np.asarray(R, dtype=float)
    if R.ndim < 2 or R.shape[:2] != (3, 3):
        raise ValueError(f"R must have shape (3, 3, ...), got {R.shape}")
    r00, r11, r22 = R[0, 0], R[1, 1], R[2, 2]
    k01, k02, k03 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    k12, k13, k23 = R[0, 1] + R[1, 0], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1]
    K = _matrix(
        [
            [1.0 + r00 + r11 + r22, k01, k02, k03],
            [k01, 1.0 + r00 - r11 - r22, k12, k13],
            [k02, k12, 1.0 - r00 + r11 - r22, k23],
            [k03, k13, k23, 1.0 - r00 - r11 + r22],
        ]
    )
    diag = np.stack([K[0, 0], K[1, 1], K[2, 2], K[3, 3]])
    k = np.argmax(diag, axis=0)
    col = np.take_along_axis(K, k[None, None], axis=1)[:, 0]
    kk = np.take_along_axis(diag, k[None], axis=0)[0]
    q = col / (2.0 * np.sqrt(kk))
    q = np.where(q[0] < 0.0, -q, q)
    return normalize(q)


# ---------------------------------------------------------------------------
# exponential and logarithm
# ---------------------------------------------------------------------------


def from_rotation_vector(phi: ArrayLike) -> Array:
    """Quaternion ``exp(phi / 2)`` of rotation vectors.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).

    Returns
    -------
    ndarray, shape (4, ...)
        ``[cos(theta/2), sin(theta/2) phi / theta]`` with ``theta = |phi|``;
        ``sin(theta/2)/theta`` uses its Taylor series for ``theta < 0.5``.
        The result has ``w < 0`` for ``pi < theta < 3 pi``.

    Examples
    --------
    >>> print(np.round(from_rotation_vector([np.pi, 0, 0]), 12) + 0.0)
    [0. 1. 0. 0.]
    """
    phi = _vec(phi, "phi")
    x = _dot(phi, phi)
    (hs,) = _coefficients(x, ("half_sinc",))
    w = np.cos(0.5 * np.sqrt(x))
    return _stack(w, hs * phi[0], hs * phi[1], hs * phi[2])


_ATAN_SERIES = tuple(float(Fraction((-1) ** k, 2 * k + 1)) for k in range(9))
_ATAN_SWITCH = 1e-2  # on r**2 = |v|**2 / w**2; next omitted term < 1e-18 / 19


def to_rotation_vector(q: ArrayLike, shortest: bool = False) -> Array:
    """Rotation vector (logarithm) of quaternions: ``q = exp(phi / 2)``.

    Parameters
    ----------
    q : array_like, shape (4, ...)
        Unit quaternions (the result only depends on the direction of ``q``).
    shortest : bool, optional
        Branch selection.

        * ``False`` (default): the angle is ``theta = 2 atan2(|v|, w)`` in
          ``[0, 2 pi]``.  Then ``q`` and ``-q`` (the same rotation) give
          different rotation vectors, ``theta`` and ``theta - 2 pi`` about the
          same axis, and ``to_rotation_vector(from_rotation_vector(phi)) == phi``
          for every ``|phi| < 2 pi``.
        * ``True``: ``q`` is first flipped to ``w >= 0``, so the angle is in
          ``[0, pi]`` (the shortest rotation vector of the rotation).

    Returns
    -------
    ndarray, shape (3, ...)
        ``phi = theta v / |v|``, with ``v = q[1:]``.

    Notes
    -----
    Near ``theta = 0`` (``w > 0`` and ``|v|**2 < 0.01 w**2``) the factor
    ``theta / |v| = (2 / w) atan(r) / r``, ``r = |v| / w``, is a Taylor series in
    ``r**2``, so there is no division by ``|v|``.  Near ``theta = 2 pi`` (only
    reachable with ``shortest=False``: ``w < 0``, ``|v| -> 0``) the axis
    ``v / |v|`` is ill-defined: its round-off error grows like ``1 / |v|``, and
    for ``v == 0, w < 0`` (exactly 2 pi) NaN is returned.  Complex input is
    supported (complex step); branches are chosen on real parts.

    Examples
    --------
    >>> q = from_rotation_vector([0., 0, 1.5 * np.pi])
    >>> print(np.round(to_rotation_vector(q) / np.pi, 12) + 0.0)
    [0.  0.  1.5]
    >>> print(np.round(to_rotation_vector(q, shortest=True) / np.pi, 12) + 0.0)
    [ 0.   0.  -0.5]
    """
    q = _vec(q, "q", 4)
    if not np.iscomplexobj(q):
        q = q.astype(float, copy=False)
    w, v = q[0], q[1:]
    if shortest:
        flip = w.real < 0.0
        w = np.where(flip, -w, w)
        v = np.where(flip, -v, v)
    v2 = _dot(v, v)
    wr = w.real
    small = (wr > 0.0) & (v2.real < _ATAN_SWITCH * wr * wr)
    # series branch: theta / |v| = (2 / w) * atan(r) / r
    w_ser = np.where(small, w, 1.0)
    r2 = np.where(small, v2 / (w_ser * w_ser), 0.0)
    f_series = 2.0 / w_ser * _horner(_ATAN_SERIES, r2)
    # closed branch: half angle atan2(|v|, w) built from complex-safe arctan
    s = np.sqrt(v2)
    degenerate = ~small & (s.real == 0.0)
    s_safe = np.where(small | degenerate, 1.0, s)
    w_big = np.abs(wr) >= s_safe.real
    half_w = np.arctan(s_safe / np.where(w_big, w, 1.0)) + np.where(wr < 0.0, np.pi, 0.0)
    half_s = 0.5 * np.pi - np.arctan(w / s_safe)
    f_closed = 2.0 * np.where(w_big, half_w, half_s) / s_safe
    f = np.where(small, f_series, np.where(degenerate, np.nan, f_closed))
    return f * v


def exp_matrix(phi: ArrayLike) -> Array:
    """Rotation matrix ``exp([phi]x)`` (Rodrigues' formula).

    ``exp([phi]x) = cos(theta) I + (sin(theta)/theta) [phi]x
    + ((1 - cos(theta))/theta**2) phi phi^T``, ``theta = |phi|``, with Taylor
    series of the two coefficients near ``theta = 0``.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).

    Returns
    -------
    ndarray, shape (3, 3, ...)

    Examples
    --------
    >>> phi = np.array([0.3, -0.2, 0.5])
    >>> bool(np.allclose(exp_matrix(phi), to_matrix(from_rotation_vector(phi))))
    True
    """
    phi = _vec(phi, "phi")
    x = _dot(phi, phi)
    sinc, alpha = _coefficients(x, ("sinc", "alpha"))
    return _spin_matrix(np.cos(np.sqrt(x)), sinc, alpha, phi)


# ---------------------------------------------------------------------------
# tangent map (left Jacobian of SO(3)) and its derivatives
# ---------------------------------------------------------------------------


def tangent_map(phi: ArrayLike) -> Array:
    """Tangent map ``T(phi) = I + alpha [phi]x + beta [phi]x^2``.

    ``alpha = (1 - cos theta)/theta**2``, ``beta = (theta - sin theta)/theta**3``,
    ``theta = |phi|``.  ``T`` is the left Jacobian of SO(3):
    ``d exp([phi]x) exp([phi]x)^T = [T(phi) dphi]x`` and
    ``T(phi) = int_0^1 exp(s [phi]x) ds``.  Computed as
    ``(sin theta / theta) I + alpha [phi]x + beta phi phi^T``.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).

    Returns
    -------
    ndarray, shape (3, 3, ...)

    Examples
    --------
    >>> print(tangent_map([0., 0, 0]))
    [[1. 0. 0.]
     [0. 1. 0.]
     [0. 0. 1.]]
    >>> T = tangent_map([0, 0, np.pi])
    >>> bool(np.allclose(T, [[0, -2 / np.pi, 0], [2 / np.pi, 0, 0], [0, 0, 1]]))
    True
    """
    phi = _vec(phi, "phi")
    sinc, alpha, beta = _coefficients(_dot(phi, phi), ("sinc", "alpha", "beta"))
    return _spin_matrix(sinc, alpha, beta, phi)


def tangent_map_apply(phi: ArrayLike, a: ArrayLike) -> Array:
    """``T(phi) a`` without forming ``T``.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors.
    a : array_like, shape (3, ...)
        Vectors; batch shape broadcasts with ``phi``.

    Returns
    -------
    ndarray, shape (3, ...)
        ``a + alpha phi x a + beta phi x (phi x a)``.

    Examples
    --------
    >>> phi, a = np.array([0.3, -0.2, 0.5]), np.array([1., 2, 3])
    >>> bool(np.allclose(tangent_map_apply(phi, a), tangent_map(phi) @ a))
    True
    """
    phi, a = _batch((_vec(phi, "phi"), 1), (_vec(a, "a"), 1))
    alpha, beta = _coefficients(_dot(phi, phi), ("alpha", "beta"))
    c = _cross(phi, a)
    return a + alpha * c + beta * _cross(phi, c)


def tangent_map_transpose_apply(phi: ArrayLike, a: ArrayLike) -> Array:
    """``T(phi)^T a = T(-phi) a`` without forming ``T``.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
    a : array_like, shape (3, ...)

    Returns
    -------
    ndarray, shape (3, ...)
        ``a - alpha phi x a + beta phi x (phi x a)``.

    Examples
    --------
    >>> phi, a = np.array([0.3, -0.2, 0.5]), np.array([1., 2, 3])
    >>> bool(np.allclose(tangent_map_transpose_apply(phi, a), tangent_map(phi).T @ a))
    True
    """
    phi, a = _batch((_vec(phi, "phi"), 1), (_vec(a, "a"), 1))
    alpha, beta = _coefficients(_dot(phi, phi), ("alpha", "beta"))
    c = _cross(phi, a)
    return a - alpha * c + beta * _cross(phi, c)


def tangent_map_inverse(phi: ArrayLike) -> Array:
    """Inverse tangent map ``T(phi)^-1 = I - [phi]x / 2 + gamma [phi]x^2``.

    ``gamma = (1 - (theta/2) cot(theta/2)) / theta**2``, evaluated by its Taylor
    series ``1/12 + theta**2/720 + theta**4/30240 + ...`` for ``theta < 1.5``.

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).

    Returns
    -------
    ndarray, shape (3, 3, ...)

    Notes
    -----
    ``T`` is singular at ``theta = 2 pi k`` (k = 1, 2, ...): ``gamma`` has poles
    there and the result is meaningless near those angles.

    Examples
    --------
    >>> phi = np.array([0.3, -0.2, 0.5])
    >>> bool(np.allclose(tangent_map_inverse(phi) @ tangent_map(phi), np.eye(3)))
    True
    """
    phi = _vec(phi, "phi")
    x = _dot(phi, phi)
    (gamma,) = _coefficients(x, ("gamma",))
    return _spin_matrix(1.0 - gamma * x, -0.5, gamma, phi)


def tangent_map_derivative(phi: ArrayLike, a: ArrayLike) -> Array:
    """Derivative ``D(phi, a) = d(T(phi) a) / d phi`` for a fixed vector ``a``.

    With ``c = phi x a``, ``d = phi x c``, ``a1 = alpha'(theta)/theta``,
    ``b1 = beta'(theta)/theta``::

        D = a1 c phi^T - alpha [a]x + b1 d phi^T - beta [c]x - beta [phi]x [a]x
          = (a1 c + b1 d - beta a) phi^T - [alpha a + beta c]x + beta (phi.a) I

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).
    a : array_like, shape (3, ...)
        Vectors; batch shape broadcasts with ``phi``.

    Returns
    -------
    ndarray, shape (3, 3, ...)
        ``D[i, j] = d (T a)_i / d phi_j``.

    Examples
    --------
    >>> print(tangent_map_derivative([0., 0, 0], [0., 0, 2]) + 0.0)
    [[ 0.  1.  0.]
     [-1.  0.  0.]
     [ 0.  0.  0.]]
    """
    phi, a = _batch((_vec(phi, "phi"), 1), (_vec(a, "a"), 1))
    alpha, beta, a1, b1 = _coefficients(_dot(phi, phi), ("alpha", "beta", "a1", "b1"))
    c = _cross(phi, a)
    d = _cross(phi, c)
    g = a1 * c + b1 * d - beta * a
    h = alpha * a + beta * c
    e = beta * _dot(phi, a)
    g0, g1, g2 = g[0], g[1], g[2]
    p0, p1, p2 = phi[0], phi[1], phi[2]
    return _matrix(
        [
            [g0 * p0 + e, g0 * p1 + h[2], g0 * p2 - h[1]],
            [g1 * p0 - h[2], g1 * p1 + e, g1 * p2 + h[0]],
            [g2 * p0 + h[1], g2 * p1 - h[0], g2 * p2 + e],
        ]
    )


def tangent_map_second_derivative(phi: ArrayLike, a: ArrayLike, y: ArrayLike) -> Array:
    """Second derivative ``H(phi, a, y) = d [D(phi, a)^T y] / d phi``.

    ``D^T y`` is the gradient of ``y . T(phi) a``, so ``H`` is its (symmetric)
    Hessian.  With ``u = a x y``, ``s1 = phi . u``,
    ``s2 = (phi.a)(phi.y) - theta**2 (a.y)``,
    ``w = (phi.y) a + (phi.a) y - 2 (a.y) phi``, ``a2 = a1'(theta)/theta``,
    ``b2 = b1'(theta)/theta``::

        H = (a2 s1 + b2 s2) phi phi^T + (a1 s1 + b1 s2 - 2 beta (a.y)) I
            + a1 (phi u^T + u phi^T) + b1 (phi w^T + w phi^T)
            + beta (a y^T + y a^T)

    Parameters
    ----------
    phi : array_like, shape (3, ...)
        Rotation vectors (complex input allowed).
    a, y : array_like, shape (3, ...)
        Vectors; batch shapes broadcast with ``phi``.

    Returns
    -------
    ndarray, shape (3, 3, ...)
        ``H[i, j] = d (D^T y)_i / d phi_j``.

    Examples
    --------
    >>> H = tangent_map_second_derivative([0., 0, 0], [1., 0, 0], [1., 0, 0])
    >>> print(np.round(H * 6, 12) + 0.0)
    [[ 0.  0.  0.]
     [ 0. -2.  0.]
     [ 0.  0. -2.]]
    """
    phi, a, y = _batch((_vec(phi, "phi"), 1), (_vec(a, "a"), 1), (_vec(y, "y"), 1))
    x = _dot(phi, phi)
    beta, a1, b1, a2, b2 = _coefficients(x, ("beta", "a1", "b1", "a2", "b2"))
    u = _cross(a, y)
    pa, py, ay = _dot(phi, a), _dot(phi, y), _dot(a, y)
    s1 = _dot(phi, u)
    s2 = pa * py - x * ay
    w = py * a + pa * y - 2.0 * ay * phi
    p = a1 * u + b1 * w + 0.5 * (a2 * s1 + b2 * s2) * phi
    ba = beta * a
    e = a1 * s1 + b1 * s2 - 2.0 * beta * ay

    def sym(i: int, j: int) -> Array:
        return phi[i] * p[j] + p[i] * phi[j] + ba[i] * y[j] + y[i] * ba[j]

    h01, h02, h12 = sym(0, 1), sym(0, 2), sym(1, 2)
    return _matrix(
        [
            [sym(0, 0) + e, h01, h02],
            [h01, sym(1, 1) + e, h12],
            [h02, h12, sym(2, 2) + e],
        ]
    )
