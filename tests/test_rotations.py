"""Tests for :mod:`skfem_reissner.math.rotations`."""

from __future__ import annotations

from fractions import Fraction
from math import comb, factorial

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skfem_reissner.math import rotations as rot

PI = np.pi
SETTINGS = settings(max_examples=60, deadline=None)

# ---------------------------------------------------------------------------
# helpers and strategies
# ---------------------------------------------------------------------------


def cross(a, b):
    return np.cross(a, b, axis=0)


def skew_ref(v):
    v = np.asarray(v)
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]], dtype=v.dtype)


def qmul_ref(p, q):
    """Quaternion product from the scalar/vector formula."""
    return np.concatenate([[p[0] * q[0] - p[1:] @ q[1:]],
                           p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])])


def pure(a):
    return np.concatenate([[0.0], a])


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def random_axes(n, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(3, n))
    return v / np.linalg.norm(v, axis=0)


coords = st.floats(-1.0, 1.0, allow_nan=False)
vectors = st.tuples(coords, coords, coords).map(np.array)
axes = vectors.filter(lambda v: np.linalg.norm(v) > 0.1).map(unit)
quaternions = (
    st.tuples(coords, coords, coords, coords)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 0.1)
    .map(unit)
)


@st.composite
def rotation_vectors(draw, max_angle=4 * PI):
    return draw(axes) * draw(st.floats(0.0, max_angle))


def rel_err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


# ---------------------------------------------------------------------------
# quaternion algebra
# ---------------------------------------------------------------------------


@SETTINGS
@given(quaternions, quaternions)
def test_multiply_formula_and_unit_norm(p, q):
    pq = rot.multiply(p, q)
    np.testing.assert_allclose(pq, qmul_ref(p, q), atol=1e-15)
    assert abs(np.linalg.norm(pq) - 1.0) < 1e-14


@SETTINGS
@given(rotation_vectors())
def test_from_rotation_vector_unit_norm(phi):
    q = rot.from_rotation_vector(phi)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-14
    theta = np.linalg.norm(phi)
    np.testing.assert_allclose(q[0], np.cos(theta / 2), atol=1e-15)


def test_conjugate_normalize():
    q = np.array([1.0, 2.0, -3.0, 4.0])
    np.testing.assert_array_equal(rot.conjugate(q), [1.0, -2.0, 3.0, -4.0])
    n = rot.normalize(q)
    np.testing.assert_allclose(n, q / np.sqrt(30.0), rtol=1e-15)
    np.testing.assert_allclose(rot.multiply(n, rot.conjugate(n)), [1, 0, 0, 0], atol=1e-15)
    # conjugate does not modify its input
    np.testing.assert_array_equal(q, [1.0, 2.0, -3.0, 4.0])


@SETTINGS
@given(quaternions, quaternions)
def test_to_matrix_homomorphism(p, q):
    np.testing.assert_allclose(
        rot.to_matrix(rot.multiply(p, q)), rot.to_matrix(p) @ rot.to_matrix(q), atol=1e-14
    )
    R = rot.to_matrix(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert abs(np.linalg.det(R) - 1.0) < 1e-14


@SETTINGS
@given(quaternions, vectors)
def test_rotate(q, v):
    ref = rot.multiply(rot.multiply(q, pure(v)), rot.conjugate(q))
    assert abs(ref[0]) < 1e-14
    np.testing.assert_allclose(rot.rotate(q, v), ref[1:], atol=1e-14)
    np.testing.assert_allclose(rot.rotate(q, v), rot.to_matrix(q) @ v, atol=1e-14)
    np.testing.assert_allclose(rot.rotate_inverse(q, v), rot.to_matrix(q).T @ v, atol=1e-14)
    np.testing.assert_allclose(rot.rotate_inverse(q, rot.rotate(q, v)), v, atol=1e-14)


@SETTINGS
@given(quaternions, vectors, st.floats(-2.0, 2.0))
def test_rotation_matrix_4x4(q, a, s):
    Q = rot.rotation_matrix_4x4(q)
    ref = rot.multiply(rot.multiply(q, pure(a)), rot.conjugate(q))
    np.testing.assert_allclose(Q @ pure(a), ref, atol=1e-14)
    np.testing.assert_allclose(Q, rot.phi_left(q) @ rot.phi_right(rot.conjugate(q)), atol=1e-14)
    np.testing.assert_allclose(Q[1:, 1:], rot.to_matrix(q), atol=1e-15)
    # also for a general (non-pure, non-unit) quaternion argument
    b = np.concatenate([[s], a])
    q3 = 3.0 * q
    ref = rot.multiply(rot.multiply(q3, b), rot.conjugate(q3))
    np.testing.assert_allclose(rot.rotation_matrix_4x4(q3) @ b, ref, atol=1e-12)


@SETTINGS
@given(quaternions, quaternions)
def test_phi_left_right_identities(p, q):
    L, R = rot.phi_left, rot.phi_right
    pq = rot.multiply(p, q)
    np.testing.assert_allclose(L(p) @ q, pq, atol=1e-15)
    np.testing.assert_allclose(R(q) @ p, pq, atol=1e-15)
    # left and right multiplications commute (associativity)
    np.testing.assert_allclose(L(p) @ R(q), R(q) @ L(p), atol=1e-14)
    np.testing.assert_allclose(L(pq), L(p) @ L(q), atol=1e-14)
    np.testing.assert_allclose(R(pq), R(q) @ R(p), atol=1e-14)
    np.testing.assert_allclose(L(rot.conjugate(p)), L(p).T, atol=0)
    np.testing.assert_allclose(R(rot.conjugate(p)), R(p).T, atol=0)
    # unit quaternions give orthogonal product matrices
    np.testing.assert_allclose(L(p) @ L(p).T, np.eye(4), atol=1e-14)


@SETTINGS
@given(vectors, vectors)
def test_skew_axial(a, b):
    np.testing.assert_allclose(rot.skew(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_array_equal(rot.skew(a), skew_ref(a))
    np.testing.assert_allclose(rot.axial(rot.skew(a)), a, atol=0)
    M = np.outer(a, b) + rot.skew(b)
    np.testing.assert_allclose(rot.axial(M), rot.axial(0.5 * (M - M.T)), atol=1e-15)


# ---------------------------------------------------------------------------
# matrix <-> quaternion
# ---------------------------------------------------------------------------


def same_rotation_quat(q1, q2, atol):
    """q1 == +-q2."""
    s = 1.0 if q1 @ q2 >= 0 else -1.0
    np.testing.assert_allclose(q1, s * q2, atol=atol)


@SETTINGS
@given(quaternions)
def test_from_matrix_roundtrip_generic(q):
    q2 = rot.from_matrix(rot.to_matrix(q))
    assert q2[0] >= 0.0
    same_rotation_quat(q2, q, atol=1e-15 * 4)


@pytest.mark.parametrize(
    "angle",
    [PI, np.nextafter(PI, 0), PI - 1e-15, PI - 1e-12, PI - 1e-9, PI - 1e-6, PI - 1e-3],
)
def test_from_matrix_roundtrip_near_180(angle):
    n = random_axes(200, seed=1)
    q = rot.from_rotation_vector(angle * n)
    R = rot.to_matrix(q)
    q2 = rot.from_matrix(R)
    assert np.all(q2[0] >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(q2, axis=0), 1.0, atol=1e-15)
    sign = np.where(np.sum(q * q2, axis=0) < 0, -1.0, 1.0)
    np.testing.assert_allclose(q2, sign * q, atol=4e-16)
    np.testing.assert_allclose(rot.to_matrix(q2), R, atol=1e-15)


def test_from_matrix_exact_half_turns():
    for k in range(3):
        R = -np.eye(3)
        R[k, k] = 1.0
        q = rot.from_matrix(R)
        ref = np.zeros(4)
        ref[k + 1] = 1.0
        np.testing.assert_allclose(np.abs(q), ref, atol=0)
    np.testing.assert_array_equal(rot.from_matrix(np.eye(3)), [1.0, 0, 0, 0])


# ---------------------------------------------------------------------------
# exponential and logarithm
# ---------------------------------------------------------------------------


def roundtrip_error(angles, seed):
    phi = np.asarray(angles)[None, :] * random_axes(len(angles), seed)
    back = rot.to_rotation_vector(rot.from_rotation_vector(phi))
    return np.max(np.linalg.norm(back - phi, axis=0) / np.linalg.norm(phi, axis=0))


@pytest.mark.parametrize(
    "angles",
    [
        np.geomspace(1e-9, 1e-3, 300),
        PI + np.concatenate([-np.geomspace(1e-12, 1e-2, 150), np.geomspace(1e-12, 1e-2, 150)]),
        np.linspace(1e-3, 2 * PI - 1e-3, 1000),
        2 * PI - np.geomspace(1e-6, 1e-1, 300),
        2 * PI - np.geomspace(1e-12, 1e-6, 100),
    ],
    ids=["near-0", "near-pi", "generic", "up-to-2pi", "very-near-2pi"],
)
def test_log_roundtrip(angles):
    """With shortest=False, log(exp(phi)) == phi for all |phi| < 2 pi.

    Even very close to 2 pi the round trip is accurate: the rounding error of
    sin(theta/2) scales all of v alike and cancels in the axis v / |v|.
    """
    assert roundtrip_error(angles, seed=2) < 1e-15


def test_log_series_switch():
    """Both sides of the series switch |v|/w = 0.1 agree with atan2."""
    n = random_axes(6, seed=3)
    r = 0.1 * np.array([1 - 1e-9, 1, 1 + 1e-9, 1 - 1e-3, 1 + 1e-3, 0.5])
    w = np.array([1.0, 0.3, 0.9, 2.0, 0.7, 1.0])
    q = np.concatenate([w[None], (r * w)[None] * n])
    s = np.linalg.norm(q[1:], axis=0)
    ref = 2.0 * np.arctan2(s, q[0]) / s * q[1:]
    np.testing.assert_allclose(rot.to_rotation_vector(q), ref, rtol=3e-16, atol=0)


def test_log_special_values():
    np.testing.assert_array_equal(rot.to_rotation_vector([1.0, 0, 0, 0]), [0.0, 0, 0])
    np.testing.assert_array_equal(rot.to_rotation_vector([2.0, 0, 0, 0]), [0.0, 0, 0])
    np.testing.assert_allclose(rot.to_rotation_vector([0.0, 0, 1, 0]), [0, PI, 0], atol=0)
    np.testing.assert_allclose(rot.to_rotation_vector([0.0, 0, -3, 0]), [0, -PI, 0], atol=0)
    # exactly 2 pi: axis undefined
    assert np.all(np.isnan(rot.to_rotation_vector([-1.0, 0, 0, 0])))
    np.testing.assert_array_equal(rot.to_rotation_vector([-1.0, 0, 0, 0], shortest=True), 0.0)
    # scale invariance
    q = rot.from_rotation_vector([0.3, 2.0, -1.0])
    np.testing.assert_allclose(rot.to_rotation_vector(5 * q), rot.to_rotation_vector(q),
                               rtol=1e-15)


@SETTINGS
@given(rotation_vectors(max_angle=6 * PI))
def test_log_shortest(phi):
    q = rot.from_rotation_vector(phi)
    short = rot.to_rotation_vector(q, shortest=True)
    assert np.linalg.norm(short) <= PI + 1e-14
    np.testing.assert_allclose(rot.exp_matrix(short), rot.to_matrix(q), atol=1e-14)
    long = rot.to_rotation_vector(q)
    assert np.linalg.norm(long) <= 2 * PI + 1e-14
    np.testing.assert_allclose(rot.from_rotation_vector(long), q, atol=1e-14)
    if q[0] >= 0:
        np.testing.assert_allclose(short, long, atol=1e-14)


@pytest.mark.parametrize("theta", [0.0, 1e-8, 1e-3, 0.5, 3.0, PI, 4.0, 2 * PI - 0.1])
def test_log_complex_step(theta):
    """d/de log(exp(phi + e delta)) = delta, checked by the complex step."""
    n = random_axes(1, seed=4)[:, 0]
    delta = np.array([0.3, -0.7, 0.2])
    h = 1e-30
    phi = theta * n + 1j * h * delta
    for shortest in (False, True) if theta < PI else (False,):
        out = rot.to_rotation_vector(rot.from_rotation_vector(phi), shortest=shortest)
        np.testing.assert_allclose(out.real, theta * n, atol=1e-15)
        np.testing.assert_allclose(out.imag / h, delta, rtol=1e-13, atol=1e-14)


@SETTINGS
@given(rotation_vectors())
def test_exp_matrix(phi):
    R = rot.exp_matrix(phi)
    np.testing.assert_allclose(R, rot.to_matrix(rot.from_rotation_vector(phi)), atol=1e-14)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(R @ phi, phi, atol=1e-13)


def exp_series(phi, terms=60):
    """Matrix exponential of [phi]x by its power series (reference)."""
    S = skew_ref(phi)
    out, term = np.eye(3), np.eye(3)
    for k in range(1, terms):
        term = term @ S / k
        out = out + term
    return out


@pytest.mark.parametrize("theta", [0.0, 1e-12, 1e-5, 0.5 * (1 - 1e-9), 0.5 * (1 + 1e-9), 1.0])
def test_exp_matrix_small_angles(theta):
    phi = theta * random_axes(1, seed=5)[:, 0]
    np.testing.assert_allclose(rot.exp_matrix(phi), exp_series(phi), rtol=0, atol=3e-16)
    q = rot.from_rotation_vector(phi)
    np.testing.assert_allclose(rot.to_matrix(q), exp_series(phi), rtol=0, atol=3e-16)


# ---------------------------------------------------------------------------
# scalar coefficient functions: series / closed form agreement
# ---------------------------------------------------------------------------


def _bernoulli(n):
    b = [Fraction(1)]
    for m in range(1, n + 1):
        b.append(-sum(comb(m + 1, k) * b[k] for k in range(m)) / Fraction(m + 1))
    return b


_BERN = _bernoulli(110)


def _alpha_k(k):  # (1 - cos t) / t^2 = sum alpha_k x^k, x = t^2
    return Fraction((-1) ** k, factorial(2 * k + 2))


def _beta_k(k):  # (t - sin t) / t^3
    return Fraction((-1) ** k, factorial(2 * k + 3))


# coefficient of x^k of each function; a1 = alpha'(t)/t = 2 d alpha/dx etc.
REFERENCE_TERMS = {
    "sinc": lambda k: Fraction((-1) ** k, factorial(2 * k + 1)),
    "half_sinc": lambda k: Fraction((-1) ** k, factorial(2 * k + 1) * 2 ** (2 * k + 1)),
    "alpha": _alpha_k,
    "beta": _beta_k,
    "a1": lambda k: 2 * (k + 1) * _alpha_k(k + 1),
    "b1": lambda k: 2 * (k + 1) * _beta_k(k + 1),
    "a2": lambda k: 4 * (k + 1) * (k + 2) * _alpha_k(k + 2),
    "b2": lambda k: 4 * (k + 1) * (k + 2) * _beta_k(k + 2),
    # 1 - (t/2) cot(t/2) = -sum_{n>=1} (-1)^n B_2n t^2n / (2n)!
    "gamma": lambda k: Fraction((-1) ** k) * _BERN[2 * k + 2] / factorial(2 * k + 2),
}


def reference_value(name, theta, terms=54):
    x = Fraction(float(theta)) ** 2
    term = REFERENCE_TERMS[name]
    return float(sum(term(k) * x**k for k in range(terms)))


def test_reference_series_sanity():
    assert REFERENCE_TERMS["a1"](0) == Fraction(-1, 12)
    assert REFERENCE_TERMS["a1"](1) == Fraction(1, 180)
    assert REFERENCE_TERMS["a2"](0) == Fraction(1, 90)
    assert REFERENCE_TERMS["b1"](0) == Fraction(-1, 60)
    assert REFERENCE_TERMS["b1"](1) == Fraction(1, 1260)
    assert REFERENCE_TERMS["b2"](0) == Fraction(1, 630)
    assert REFERENCE_TERMS["gamma"](0) == Fraction(1, 12)
    assert REFERENCE_TERMS["gamma"](1) == Fraction(1, 720)
    assert REFERENCE_TERMS["gamma"](2) == Fraction(1, 30240)
    t = 2.7
    assert abs(reference_value("beta", t) - (t - np.sin(t)) / t**3) < 1e-15
    assert abs(reference_value("gamma", t) - (1 - t / 2 / np.tan(t / 2)) / t**2) < 1e-14


@pytest.mark.parametrize("name", sorted(REFERENCE_TERMS))
def test_coefficients_both_sides_of_switch(name):
    x_switch = rot._SERIES[name][1]
    ts = np.sqrt(x_switch)
    thetas = np.concatenate(
        [
            ts * (1 + np.array([-1e-9, -1e-15, 0.0, 1e-15, 1e-9, -0.05, 0.05])),
            [0.0, 1e-8, 1e-4, 0.1],
            np.linspace(0.2, 3.5 if name == "gamma" else 6.0, 24),
        ]
    )
    assert np.any(thetas**2 < x_switch) and np.any(thetas**2 >= x_switch)
    (got,) = rot._coefficients(thetas**2, (name,))
    ref = np.array([reference_value(name, t) for t in thetas])
    scale = np.maximum(np.abs(ref), 0.01 * abs(ref[7]))
    assert np.max(np.abs(got - ref) / scale) < 1.5e-15
    # scalar input selects the same branches
    for t, r in zip(thetas[:5], ref[:5], strict=True):
        (g,) = rot._coefficients(t**2, (name,))
        assert abs(g - r) <= 1.5e-15 * abs(r)


# ---------------------------------------------------------------------------
# tangent map
# ---------------------------------------------------------------------------

SWITCH_THETAS = sorted(
    {np.sqrt(xs) * f for _, xs in rot._SERIES.values() for f in (1 - 1e-9, 1 + 1e-9)}
)
THETAS = [0.0, 1e-8, 1e-4, 0.3, 1.0, PI, 5.0, 2 * PI, 8.0, 10.0, 4 * PI] + SWITCH_THETAS


def phi_of(theta, seed=6):
    return theta * random_axes(1, seed)[:, 0]


@pytest.mark.parametrize("theta", THETAS)
def test_tangent_map_is_derivative_of_exp(theta):
    phi = phi_of(theta)
    T = rot.tangent_map(phi)
    E = rot.exp_matrix(phi)
    h = 1e-6
    for delta in np.eye(3):
        fd = (rot.exp_matrix(phi + h * delta) - rot.exp_matrix(phi - h * delta)) / (2 * h)
        np.testing.assert_allclose(fd @ E.T, skew_ref(T @ delta), atol=1e-9)
        cs = rot.exp_matrix(phi + 1e-30j * delta).imag / 1e-30
        np.testing.assert_allclose(cs @ E.T, skew_ref(T @ delta), atol=1e-14)


@pytest.mark.parametrize("theta", [0.0, 1e-6, 0.7, 2.0, PI, 2 * PI, 9.0, 4 * PI])
def test_tangent_map_is_integral_of_exp(theta):
    phi = phi_of(theta, seed=7)
    s, wts = np.polynomial.legendre.leggauss(48)
    s = 0.5 * (s + 1.0)
    integral = sum(0.5 * w * rot.exp_matrix(si * phi) for si, w in zip(s, wts, strict=True))
    np.testing.assert_allclose(rot.tangent_map(phi), integral, atol=1e-14)
    # the defining formula with alpha, beta
    t = np.linalg.norm(phi)
    if t > 0.1:
        S = skew_ref(phi)
        ref = np.eye(3) + (1 - np.cos(t)) / t**2 * S + (t - np.sin(t)) / t**3 * S @ S
        np.testing.assert_allclose(rot.tangent_map(phi), ref, atol=1e-14)


@pytest.mark.parametrize(
    "theta",
    [0.0, 1e-8, 1e-3, 1.0, 1.5 * (1 - 1e-9), 1.5 * (1 + 1e-9), 3.0, 5.0, 2 * PI - 0.5,
     2 * PI + 0.5, 10.0, 4 * PI - 0.5],
)
def test_tangent_map_inverse(theta):
    phi = phi_of(theta, seed=8)
    T = rot.tangent_map(phi)
    Ti = rot.tangent_map_inverse(phi)
    cond = np.linalg.cond(T)
    np.testing.assert_allclose(Ti @ T, np.eye(3), atol=2e-15 * cond)
    np.testing.assert_allclose(Ti, np.linalg.inv(T), atol=2e-15 * cond)


@SETTINGS
@given(rotation_vectors(), vectors)
def test_tangent_map_apply(phi, a):
    T = rot.tangent_map(phi)
    np.testing.assert_allclose(rot.tangent_map_apply(phi, a), T @ a, atol=1e-14)
    np.testing.assert_allclose(rot.tangent_map_transpose_apply(phi, a), T.T @ a, atol=1e-14)
    np.testing.assert_allclose(rot.tangent_map(-phi), T.T, atol=1e-15)
    # T(phi) phi = phi
    np.testing.assert_allclose(rot.tangent_map_apply(phi, phi), phi, atol=1e-14)
    # exp(phi) = I + [T(phi) phi]x ... applied to the spin: exp(phi) T(-phi) = T(phi)
    np.testing.assert_allclose(rot.exp_matrix(phi) @ T.T, T, atol=1e-14)


def cs_jacobian(f, phi, h=1e-30):
    """Complex-step Jacobian of f: (3,) -> (3,), columns d f / d phi_j."""
    return np.stack([f(phi + 1j * h * e).imag / h for e in np.eye(3)], axis=1)


def fd_jacobian(f, phi, h=1e-5):
    return np.stack([(f(phi + h * e) - f(phi - h * e)) / (2 * h) for e in np.eye(3)], axis=1)


A_VEC = np.array([0.4, -1.1, 0.7])
Y_VEC = np.array([-0.5, 0.2, 1.3])


@pytest.mark.parametrize("theta", THETAS)
def test_tangent_map_derivative(theta):
    phi = phi_of(theta, seed=9)
    D = rot.tangent_map_derivative(phi, A_VEC)
    assert D.shape == (3, 3)

    def f(p):
        return rot.tangent_map_apply(p, A_VEC)

    scale = np.max(np.abs(D))
    assert np.max(np.abs(D - cs_jacobian(f, phi))) < 1e-14 * scale
    assert np.max(np.abs(D - fd_jacobian(f, phi))) < 1e-8 * scale
    # and through the full matrix
    np.testing.assert_allclose(
        D, cs_jacobian(lambda p: rot.tangent_map(p) @ A_VEC, phi), atol=1e-14 * scale
    )


def test_tangent_map_derivative_formula():
    """The documented component formula (long form) at a generic point."""
    phi = np.array([0.8, -0.3, 1.9])
    a = A_VEC
    t = np.linalg.norm(phi)
    al, be = (1 - np.cos(t)) / t**2, (t - np.sin(t)) / t**3
    a1 = (t * np.sin(t) - 2 * (1 - np.cos(t))) / t**4
    b1 = (3 * np.sin(t) - t * np.cos(t) - 2 * t) / t**5
    c = np.cross(phi, a)
    d = np.cross(phi, c)
    ref = (a1 * np.outer(c, phi) - al * skew_ref(a) + b1 * np.outer(d, phi)
           - be * skew_ref(c) - be * skew_ref(phi) @ skew_ref(a))
    np.testing.assert_allclose(rot.tangent_map_derivative(phi, a), ref, atol=1e-15)


@pytest.mark.parametrize("theta", THETAS)
def test_tangent_map_second_derivative(theta):
    phi = phi_of(theta, seed=10)
    H = rot.tangent_map_second_derivative(phi, A_VEC, Y_VEC)
    assert H.shape == (3, 3)

    def g(p):
        return rot.tangent_map_derivative(p, A_VEC).T @ Y_VEC

    scale = np.max(np.abs(H))
    assert np.max(np.abs(H - cs_jacobian(g, phi))) < 1e-14 * scale
    assert np.max(np.abs(H - fd_jacobian(g, phi))) < 1e-8 * scale
    # H is the Hessian of y . T(phi) a
    np.testing.assert_allclose(H, H.T, atol=1e-16 * scale)

    def grad(p):
        return cs_jacobian(lambda z: np.array([Y_VEC @ rot.tangent_map_apply(z, A_VEC)]), p)[0]

    np.testing.assert_allclose(fd_jacobian(grad, phi), H, atol=1e-8 * scale)


def test_second_derivative_formula():
    """The documented long-form expression at a generic point."""
    phi, a, y = np.array([0.8, -0.3, 1.9]), A_VEC, Y_VEC
    t = np.linalg.norm(phi)
    s, c = np.sin(t), np.cos(t)
    be = (t - s) / t**3
    a1 = (t * s - 2 * (1 - c)) / t**4
    b1 = (3 * s - t * c - 2 * t) / t**5
    a2 = (t**2 * c - 5 * t * s + 8 * (1 - c)) / t**6
    b2 = (t**2 * s - 7 * t * (1 - c) + 15 * (t - s)) / t**7
    s1 = np.cross(phi, a) @ y
    s2 = (phi @ a) * (phi @ y) - t**2 * (a @ y)
    ay, I3 = a @ y, np.eye(3)
    ref = (
        a2 * s1 * np.outer(phi, phi) + a1 * s1 * I3 + a1 * np.outer(phi, np.cross(a, y))
        + a1 * np.outer(np.cross(a, y), phi) + b2 * s2 * np.outer(phi, phi) + b1 * s2 * I3
        + b1 * np.outer(phi, (phi @ y) * a + (phi @ a) * y - 2 * ay * phi)
        + b1 * np.outer(np.cross(np.cross(phi, a), y), phi) + be * (np.outer(a, y) - ay * I3)
        - b1 * np.outer(np.cross(a, np.cross(phi, y)), phi) - be * (ay * I3 - np.outer(y, a))
    )
    np.testing.assert_allclose(rot.tangent_map_second_derivative(phi, a, y), ref, atol=2e-14)


# ---------------------------------------------------------------------------
# batching, broadcasting, dtypes
# ---------------------------------------------------------------------------


def _batch_data(n=3, seed=11):
    rng = np.random.default_rng(seed)
    thetas = np.array([1e-9, 0.4, 2.2, 4.0, 7.0, 12.0])[:n]
    phi = thetas * random_axes(n, seed)
    return phi, rng.normal(size=(3, n)), rng.normal(size=(3, n)), rng.normal(size=(4, n))


UNARY = {
    "conjugate": (rot.conjugate, "q"),
    "normalize": (rot.normalize, "q"),
    "phi_left": (rot.phi_left, "q"),
    "phi_right": (rot.phi_right, "q"),
    "rotation_matrix_4x4": (rot.rotation_matrix_4x4, "q"),
    "to_matrix": (rot.to_matrix, "qn"),
    "to_rotation_vector": (rot.to_rotation_vector, "qn"),
    "to_rotation_vector_short": (lambda q: rot.to_rotation_vector(q, shortest=True), "qn"),
    "skew": (rot.skew, "a"),
    "from_rotation_vector": (rot.from_rotation_vector, "phi"),
    "exp_matrix": (rot.exp_matrix, "phi"),
    "tangent_map": (rot.tangent_map, "phi"),
    "tangent_map_inverse": (rot.tangent_map_inverse, "phi"),
}
BINARY = {
    "multiply": (rot.multiply, "q", "qn"),
    "rotate": (rot.rotate, "qn", "a"),
    "rotate_inverse": (rot.rotate_inverse, "qn", "a"),
    "tangent_map_apply": (rot.tangent_map_apply, "phi", "a"),
    "tangent_map_transpose_apply": (rot.tangent_map_transpose_apply, "phi", "a"),
    "tangent_map_derivative": (rot.tangent_map_derivative, "phi", "a"),
}


def _args():
    phi, a, y, q = _batch_data(n=3)
    return {"phi": phi, "a": a, "y": y, "q": q, "qn": q / np.linalg.norm(q, axis=0)}


@pytest.mark.parametrize("name", sorted(UNARY))
def test_batched_unary(name):
    f, kind = UNARY[name]
    x = _args()[kind]
    batch = f(x)
    for i in range(x.shape[1]):
        np.testing.assert_allclose(batch[..., i], f(x[:, i]), rtol=1e-15, atol=1e-300)
    # (k, n, m) batches
    x2 = np.stack([x, x[:, ::-1]], axis=-1)
    out2 = f(x2)
    np.testing.assert_allclose(out2[..., 0], batch, rtol=1e-15, atol=1e-300)
    np.testing.assert_allclose(out2[..., 1], batch[..., ::-1], rtol=1e-15, atol=1e-300)


@pytest.mark.parametrize("name", sorted(BINARY))
def test_batched_binary_and_broadcast(name):
    f, k1, k2 = BINARY[name]
    args = _args()
    x, y = args[k1], args[k2]
    batch = f(x, y)
    for i in range(x.shape[1]):
        single = f(x[:, i], y[:, i])
        np.testing.assert_allclose(batch[..., i], single, rtol=1e-15, atol=1e-300)
        # a single first argument against a batch (n == 3 == number of components)
        left = f(x[:, i], y)
        for j in range(y.shape[1]):
            np.testing.assert_allclose(left[..., j], f(x[:, i], y[:, j]), rtol=1e-15,
                                       atol=1e-300)
        right = f(x, y[:, i])
        for j in range(x.shape[1]):
            np.testing.assert_allclose(right[..., j], f(x[:, j], y[:, i]), rtol=1e-15,
                                       atol=1e-300)


def test_batched_second_derivative_and_axial():
    phi, a, y, _ = _batch_data(n=3)
    H = rot.tangent_map_second_derivative(phi, a, y)
    assert H.shape == (3, 3, 3)
    for i in range(3):
        np.testing.assert_allclose(
            H[..., i], rot.tangent_map_second_derivative(phi[:, i], a[:, i], y[:, i]), rtol=1e-15
        )
        Hb = rot.tangent_map_second_derivative(phi[:, i], a, y[:, 0])
        np.testing.assert_allclose(
            Hb[..., 2], rot.tangent_map_second_derivative(phi[:, i], a[:, 2], y[:, 0]),
            rtol=1e-15,
        )
    S = rot.skew(a)
    np.testing.assert_allclose(rot.axial(S), a, rtol=1e-15)
    R = rot.to_matrix(rot.normalize(_batch_data(n=3)[3]))
    q = rot.from_matrix(R)
    for i in range(3):
        np.testing.assert_allclose(q[:, i], rot.from_matrix(R[..., i]), rtol=1e-15)


def test_mixed_angles_in_one_batch():
    """Entries on both sides of every series switch, evaluated together."""
    thetas = np.array([0.0, 1e-8] + SWITCH_THETAS + [PI, 2 * PI - 0.1, 4 * PI])
    phi = thetas * random_axes(len(thetas), seed=12)
    a = np.broadcast_to(A_VEC[:, None], phi.shape)
    y = np.broadcast_to(Y_VEC[:, None], phi.shape)
    T = rot.tangent_map(phi)
    D = rot.tangent_map_derivative(phi, a)
    H = rot.tangent_map_second_derivative(phi, a, y)
    for i in range(len(thetas)):
        np.testing.assert_allclose(T[..., i], rot.tangent_map(phi[:, i]), rtol=1e-15)
        np.testing.assert_allclose(D[..., i], rot.tangent_map_derivative(phi[:, i], A_VEC),
                                   rtol=1e-15)
        np.testing.assert_allclose(
            H[..., i], rot.tangent_map_second_derivative(phi[:, i], A_VEC, Y_VEC), rtol=1e-15
        )


def test_integer_and_list_input():
    np.testing.assert_allclose(rot.tangent_map([0, 0, 0]), np.eye(3))
    np.testing.assert_allclose(rot.exp_matrix([0, 0, 0]), np.eye(3))
    np.testing.assert_allclose(rot.from_rotation_vector([0, 0, 0]), [1, 0, 0, 0])
    np.testing.assert_allclose(rot.to_rotation_vector([1, 0, 0, 0]), [0, 0, 0])
    np.testing.assert_allclose(rot.multiply([1, 0, 0, 0], [0, 1, 0, 0]), [0, 1, 0, 0])


def test_shape_errors():
    with pytest.raises(ValueError):
        rot.multiply(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError):
        rot.tangent_map(np.zeros(4))
    with pytest.raises(ValueError):
        rot.axial(np.zeros((2, 2)))
    with pytest.raises(ValueError):
        rot.from_matrix(np.zeros(3))


def test_complex_input_real_part_unchanged():
    phi = np.array([0.3, -1.2, 2.0])
    a, y = A_VEC, Y_VEC
    for f, args in [
        (rot.from_rotation_vector, (phi,)),
        (rot.exp_matrix, (phi,)),
        (rot.tangent_map, (phi,)),
        (rot.tangent_map_inverse, (phi,)),
        (rot.tangent_map_apply, (phi, a)),
        (rot.tangent_map_transpose_apply, (phi, a)),
        (rot.tangent_map_derivative, (phi, a)),
        (rot.tangent_map_second_derivative, (phi, a, y)),
    ]:
        real = f(*args)
        cplx = f(*(np.asarray(x, dtype=complex) for x in args))
        assert np.iscomplexobj(cplx)
        np.testing.assert_allclose(cplx.real, real, rtol=0, atol=1e-15 * np.max(np.abs(real)))
        assert np.all(cplx.imag == 0)
