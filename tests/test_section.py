"""Tests for :mod:`skfem_reissner.beam.section`."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skfem_reissner.beam.section import Section, SectionShape, rectangle_torsion_constant

NAMES = ("EA", "GA2", "GA3", "GJ", "EI2", "EI3")


def torsion_reference(a, b, terms=200001):
    """Direct partial sum of the Saint-Venant series (a >= b)."""
    n = np.arange(1, 2 * terms, 2, dtype=float)
    s = np.sum(np.tanh(n * np.pi * a / (2 * b)) / n**5)
    return a * b**3 * (1 / 3 - 64 / np.pi**5 * (b / a) * s)


def test_basic_section_and_blocks():
    s = Section(1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    np.testing.assert_array_equal(s.C_N, np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(s.C_M, np.diag([4.0, 5.0, 6.0]))
    assert s.shape is None
    # frozen, hashable, and the returned blocks are copies
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.EA = 2.0  # type: ignore[misc]
    assert hash(s) == hash(Section(1, 2, 3, 4, 5, 6))
    s.C_N[0, 0] = 99.0
    assert s.C_N[0, 0] == 1.0
    assert isinstance(Section(1, 2, 3, 4, 5, 6).EA, float)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("bad", [0.0, -1.0, np.inf, -np.inf, np.nan, "x", None])
def test_non_positive_stiffness_rejected(name, bad):
    values = dict.fromkeys(NAMES, 1.0)
    values[name] = bad
    with pytest.raises(ValueError, match=name):
        Section(**values)


def test_from_matrices():
    C_N = np.array([[10.0, 0.5, 0.2], [0.5, 4.0, 0.1], [0.2, 0.1, 5.0]])
    C_M = np.diag([1.0, 2.0, 3.0])
    s = Section.from_matrices(C_N, C_M)
    np.testing.assert_array_equal(s.C_N, C_N)
    np.testing.assert_array_equal(s.C_M, C_M)
    assert (s.EA, s.GA2, s.GA3, s.GJ, s.EI2, s.EI3) == (10.0, 4.0, 5.0, 1.0, 2.0, 3.0)
    assert s.full_C_M is None and s.full_C_N is not None
    # diagonal blocks give the same object as the plain constructor
    assert Section.from_matrices(np.diag([1.0, 2, 3]), C_M) == Section(1, 2, 3, 1, 2, 3)
    shape = SectionShape("circle", radius=0.5)
    assert Section.from_matrices(C_N, C_M, shape=shape).shape == shape


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.array([[1.0, 0.5, 0.0], [0.4, 1.0, 0.0], [0.0, 0.0, 1.0]]), "symmetric"),
        (np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), "positive definite"),
        (np.diag([1.0, -1.0, 1.0]), "positive definite"),
        (np.diag([1.0, 0.0, 1.0]), "positive definite"),
        (np.eye(2), "shape"),
        (np.diag([1.0, np.nan, 1.0]), "finite"),
    ],
)
@pytest.mark.parametrize("which", ["C_N", "C_M"])
def test_from_matrices_rejects(bad, match, which):
    args = {"C_N": np.eye(3), "C_M": np.eye(3)}
    args[which] = bad
    with pytest.raises(ValueError, match=match):
        Section.from_matrices(**args)
    with pytest.raises(ValueError, match=which):
        Section.from_matrices(**args)


def test_full_block_diagonal_must_match():
    full = ((2.0, 0.1, 0.0), (0.1, 1.0, 0.0), (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="diagonal"):
        Section(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, full_C_N=full)
    s = Section(2.0, 1.0, 1.0, 1.0, 1.0, 1.0, full_C_N=full)
    assert s.C_N[0, 1] == 0.1


def test_rectangle_hand_formulas():
    w, h, E, nu = 0.3, 0.1, 210e9, 0.3
    G = E / (2 * (1 + nu))
    s = Section.rectangle(w, h, E=E, nu=nu)
    A = w * h
    assert s.EA == pytest.approx(E * A, rel=1e-15)
    assert s.GA2 == pytest.approx(5 / 6 * G * A, rel=1e-15)
    assert s.GA3 == pytest.approx(5 / 6 * G * A, rel=1e-15)
    assert s.EI2 == pytest.approx(E * w * h**3 / 12, rel=1e-15)
    assert s.EI3 == pytest.approx(E * h * w**3 / 12, rel=1e-15)
    assert s.GJ == pytest.approx(G * torsion_reference(w, h), rel=1e-13)
    assert s.shape == SectionShape("rectangle", width=w, height=h)
    # G given directly, custom shear factor
    s2 = Section.rectangle(w, h, E=E, G=G, shear_factor=1.0)
    assert s2.GA2 == pytest.approx(G * A, rel=1e-15)
    assert s2.EI2 == s.EI2
    # swapping width and height swaps the bending stiffnesses, keeps J
    s3 = Section.rectangle(h, w, E=E, nu=nu)
    assert s3.EI2 == pytest.approx(s.EI3, rel=1e-15)
    assert s3.EI3 == pytest.approx(s.EI2, rel=1e-15)
    assert s3.GJ == pytest.approx(s.GJ, rel=1e-15)


def test_torsion_constant_square_and_limits():
    a = 0.25
    J = rectangle_torsion_constant(a, a)
    assert J / a**4 == pytest.approx(0.1406, abs=5e-5)
    assert J / a**4 == pytest.approx(0.140577, abs=5e-7)
    assert J == pytest.approx(torsion_reference(a, a), rel=1e-14)
    # thin strip: J -> a b^3 / 3, with the classical correction 1 - 0.630 b / a
    for ratio in (1e2, 1e4, 1e6):
        b = 1.0 / ratio
        J = rectangle_torsion_constant(1.0, b)
        assert J / (b**3 / 3) == pytest.approx(1 - 192 / np.pi**5 * 1.0045237627 / ratio,
                                               rel=1e-12)
    assert rectangle_torsion_constant(1.0, 1e-6) / (1e-18 / 3) == pytest.approx(1, abs=1e-6)
    # tabulated values of J / (a b^3) (Timoshenko & Goodier)
    for ratio, beta in [(1.5, 0.196), (2.0, 0.229), (3.0, 0.263), (5.0, 0.291), (10.0, 0.312)]:
        assert rectangle_torsion_constant(ratio, 1.0) / ratio == pytest.approx(beta, abs=1e-3)


@settings(max_examples=40, deadline=None)
@given(st.floats(1.0, 50.0), st.floats(1e-3, 10.0))
def test_torsion_constant_matches_direct_sum(ratio, b):
    J = rectangle_torsion_constant(b, ratio * b)
    assert J == pytest.approx(torsion_reference(ratio * b, b, terms=20001), rel=1e-13)
    assert J == rectangle_torsion_constant(ratio * b, b)
    # bounded by the thin-strip value and increasing towards it
    assert 0 < J < ratio * b * b**3 / 3


def test_zeta_constant():
    scipy_special = pytest.importorskip("scipy.special")
    from skfem_reissner.beam import section

    assert section._ZETA5 == float(scipy_special.zeta(5))


def test_circle_hand_formulas():
    r, E, nu = 0.05, 70e9, 0.33
    G = E / (2 * (1 + nu))
    s = Section.circle(r, E=E, nu=nu)
    A, inertia = np.pi * r**2, np.pi * r**4 / 4
    k = 6 * (1 + nu) / (7 + 6 * nu)
    assert s.EA == pytest.approx(E * A, rel=1e-15)
    assert s.GA2 == pytest.approx(k * G * A, rel=1e-15)
    assert s.GA3 == s.GA2
    assert s.EI2 == pytest.approx(E * inertia, rel=1e-15)
    assert s.EI3 == s.EI2
    assert s.GJ == pytest.approx(G * np.pi * r**4 / 2, rel=1e-15)
    assert s.shape == SectionShape("circle", radius=r)
    assert Section.circle(r, E=E, G=G).GA2 == pytest.approx(0.9 * G * A, rel=1e-15)
    assert Section.circle(r, E=E, G=G, shear_factor=0.5).GA2 == pytest.approx(0.5 * G * A)


def test_tube_hand_formulas():
    ro, ri, E, nu = 0.1, 0.08, 200e9, 0.25
    G = E / (2 * (1 + nu))
    s = Section.tube(ro, ri, E=E, nu=nu)
    A = np.pi * (ro**2 - ri**2)
    inertia = np.pi * (ro**4 - ri**4) / 4
    assert s.EA == pytest.approx(E * A, rel=1e-14)
    assert s.EI2 == pytest.approx(E * inertia, rel=1e-14)
    assert s.EI3 == s.EI2
    assert s.GJ == pytest.approx(G * 2 * inertia, rel=1e-14)
    m2 = (ri / ro) ** 2
    k = 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)
    assert s.GA2 == pytest.approx(k * G * A, rel=1e-14)
    assert s.shape == SectionShape("tube", radius=ro, inner_radius=ri)
    # limits of the default shear factor
    solid = Section.tube(ro, 0.0, E=E, nu=nu)
    assert solid.GA2 == pytest.approx(Section.circle(ro, E=E, nu=nu).GA2, rel=1e-14)
    assert solid.GJ == pytest.approx(Section.circle(ro, E=E, nu=nu).GJ, rel=1e-14)
    thin = Section.tube(1.0, 1.0 - 1e-9, E=1.0, nu=nu)
    area = np.pi * (1.0 - (1.0 - 1e-9) ** 2)
    assert thin.GA2 / (area / (2 * (1 + nu))) == pytest.approx(2 * (1 + nu) / (4 + 3 * nu))
    assert Section.tube(ro, ri, E=E, G=G, shear_factor=0.5).GA2 == pytest.approx(0.5 * G * A)


@pytest.mark.parametrize(
    "make",
    [
        lambda **kw: Section.rectangle(0.1, 0.2, **kw),
        lambda **kw: Section.circle(0.1, **kw),
        lambda **kw: Section.tube(0.1, 0.05, **kw),
    ],
)
def test_constructor_elastic_constants(make):
    with pytest.raises(ValueError, match="exactly one"):
        make(E=1.0)
    with pytest.raises(ValueError, match="exactly one"):
        make(E=1.0, G=0.4, nu=0.25)
    with pytest.raises(ValueError, match="E"):
        make(E=-1.0, nu=0.3)
    with pytest.raises(ValueError, match="G"):
        make(E=1.0, G=0.0)
    with pytest.raises(ValueError, match="nu"):
        make(E=1.0, nu=0.6)
    with pytest.raises(ValueError, match="nu"):
        make(E=1.0, nu=-1.0)
    with pytest.raises(ValueError, match="shear_factor"):
        make(E=1.0, nu=0.3, shear_factor=0.0)
    # nu and the equivalent G give the same stiffnesses except for shear defaults
    a, b = make(E=2.0, nu=0.25, shear_factor=0.7), make(E=2.0, G=0.8, shear_factor=0.7)
    assert a == b


def test_geometry_errors():
    with pytest.raises(ValueError, match="width"):
        Section.rectangle(0.0, 1.0, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="height"):
        Section.rectangle(1.0, -2.0, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="radius"):
        Section.circle(math.nan, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="outer_radius"):
        Section.tube(0.0, 0.0, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="inner_radius"):
        Section.tube(1.0, 1.0, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="inner_radius"):
        Section.tube(1.0, -0.1, E=1.0, nu=0.3)
    with pytest.raises(ValueError, match="width"):
        rectangle_torsion_constant(-1.0, 1.0)


def test_section_shape_validation():
    assert SectionShape("rectangle", width=1, height=2).width == 1.0
    with pytest.raises(ValueError, match="unknown"):
        SectionShape("hexagon")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="height"):
        SectionShape("rectangle", width=1.0)
    with pytest.raises(ValueError, match="radius"):
        SectionShape("rectangle", width=1.0, height=1.0, radius=1.0)
    with pytest.raises(ValueError, match="inner_radius"):
        SectionShape("tube", radius=1.0)
    with pytest.raises(ValueError, match="radius"):
        SectionShape("circle", radius=0.0)
    with pytest.raises(TypeError):
        Section(1, 1, 1, 1, 1, 1, shape="circle")  # type: ignore[arg-type]
