"""Cross-section stiffness of a Reissner beam.

The section is described in its material basis: axis 1 is normal to the
section (along the beam), axes 2 and 3 span the section plane.  The
translational stiffness ``C_N`` relates the strain ``Gamma`` (axial strain and
the two shear strains) to the section force, the rotational stiffness ``C_M``
relates the curvature ``kappa`` (twist and the two bending curvatures) to the
section moment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .. import _checks

__all__ = ["Section", "SectionShape", "rectangle_torsion_constant"]

_ZETA5 = 1.0369277551433699263  # Riemann zeta(5)
_ODD_INV5 = (1.0 - 2.0**-5) * _ZETA5  # sum over odd n of 1 / n**5

Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def _positive(value: object, name: str) -> float:
    """``float(value)``, which must be a finite number > 0 (not a bool or a string).

    Raises a ValueError naming the parameter (a TypeError as well for a wrong type).
    """
    return _checks.real(name, value, positive=True)


def _shear_modulus(E: float, G: float | None, nu: float | None) -> tuple[float, float]:
    """Return ``(E, G)`` from E and exactly one of G and nu."""
    if (G is None) == (nu is None):
        raise ValueError("give exactly one of G and nu")
    E = _positive(E, "E")
    if G is not None:
        return E, _positive(G, "G")
    nu_f = _checks.real("nu", nu)
    if not -1.0 < nu_f <= 0.5:
        raise _checks.InputError(f"nu must lie in (-1, 0.5], got {nu!r}")
    return E, E / (2.0 * (1.0 + nu_f))


def rectangle_torsion_constant(width: float, height: float) -> float:
    """Saint-Venant torsion constant ``J`` of a solid rectangle.

    With ``a`` the long and ``b`` the short side::

        J = a b^3 [1/3 - (64 / pi^5) (b / a) sum_{n odd} tanh(n pi a / (2 b)) / n^5]

    The series is summed to convergence as
    ``sum 1/n^5 - sum (1 - tanh(z_n)) / n^5`` over odd ``n``: the first sum is
    ``(31/32) zeta(5)`` and ``1 - tanh(z) = 2 / (exp(2 z) + 1)`` decays
    exponentially, so a few terms give full double precision.

    Parameters
    ----------
    width, height : float
        Side lengths (positive).

    Returns
    -------
    float
        ``J``; ``0.140577 a^4`` for a square, ``-> a b^3 / 3`` for ``b / a -> 0``.

    Examples
    --------
    >>> round(rectangle_torsion_constant(1.0, 1.0), 6)
    0.140577
    >>> round(rectangle_torsion_constant(1.0, 1e-3) / 1e-9, 4)
    0.3331
    """
    w, h = _positive(width, "width"), _positive(height, "height")
    a, b = max(w, h), min(w, h)
    ratio = a / b  # >= 1
    correction = 0.0
    n = 1
    while True:
        # (1 - tanh(n pi a / (2 b))) / n^5, written without cancellation
        term = 2.0 / (math.exp(min(n * math.pi * ratio, 700.0)) + 1.0) / n**5
        correction += term
        if term <= 1e-18 * _ODD_INV5:
            break
        n += 2
    series = _ODD_INV5 - correction
    return a * b**3 * (1.0 / 3.0 - 64.0 / math.pi**5 / ratio * series)


@dataclass(frozen=True)
class SectionShape:
    """Geometry of a cross-section, for drawing the beam in 3-D.

    Parameters
    ----------
    kind : {"rectangle", "circle", "tube"}
        Shape type.
    width, height : float, optional
        Rectangle side lengths along section axes 2 and 3 (``kind="rectangle"``).
    radius : float, optional
        Radius of a circle, outer radius of a tube.
    inner_radius : float, optional
        Inner radius of a tube, ``0 <= inner_radius < radius``.

    Examples
    --------
    >>> SectionShape("circle", radius=0.1)
    SectionShape(kind='circle', width=None, height=None, radius=0.1, inner_radius=None)
    """

    kind: Literal["rectangle", "circle", "tube"]
    width: float | None = None
    height: float | None = None
    radius: float | None = None
    inner_radius: float | None = None

    def __post_init__(self) -> None:
        required = {
            "rectangle": ("width", "height"),
            "circle": ("radius",),
            "tube": ("radius", "inner_radius"),
        }
        if not isinstance(self.kind, str) or self.kind not in required:
            raise _checks.InputError(
                f"unknown shape kind {self.kind!r}; use one of {sorted(required)}")
        for name in ("width", "height", "radius", "inner_radius"):
            value = getattr(self, name)
            if name not in required[self.kind]:
                if value is not None:
                    raise ValueError(f"{name} is not a parameter of a {self.kind}")
                continue
            if value is None:
                raise ValueError(f"a {self.kind} needs {name}")
            if name == "inner_radius":
                v = _checks.real("inner_radius", value, nonnegative=True)
            else:
                v = _positive(value, name)
            object.__setattr__(self, name, v)
        if self.kind == "tube" and not self.inner_radius < self.radius:  # type: ignore[operator]
            raise ValueError(
                f"inner_radius ({self.inner_radius}) must be smaller than radius ({self.radius})"
            )


def _matrix3(value: ArrayLike, name: str) -> np.ndarray:
    """Validate a symmetric positive definite 3x3 stiffness block."""
    C = _checks.real_array(name, value)
    if C.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {C.shape}")
    if not np.all(np.isfinite(C)):
        raise ValueError(f"{name} must be finite")
    if np.max(np.abs(C - C.T)) > 1e-12 * np.max(np.abs(C)):
        raise ValueError(f"{name} must be symmetric")
    C = 0.5 * (C + C.T)
    try:
        np.linalg.cholesky(C)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None
    return C


def _as_tuple(C: np.ndarray) -> Matrix3:
    return tuple(tuple(float(c) for c in row) for row in C)  # type: ignore[return-value]


@dataclass(frozen=True)
class Section:
    """Cross-section stiffness of a beam (material basis).

    Axis 1 is normal to the section, axes 2 and 3 lie in its plane.

    Parameters
    ----------
    EA : float
        Axial stiffness.
    GA2, GA3 : float
        Shear stiffnesses for shear along axes 2 and 3 (including shear factors).
    GJ : float
        Torsional stiffness (about axis 1).
    EI2, EI3 : float
        Bending stiffnesses about axes 2 and 3 (``EI2`` resists bending that
        moves the section along axis 3).
    shape : SectionShape, optional
        Geometry for drawing; not used by the mechanics.
    full_C_N, full_C_M : tuple of tuples, optional
        Full symmetric positive definite 3x3 blocks with couplings; normally
        set through :meth:`from_matrices`.  Their diagonals must equal
        ``(EA, GA2, GA3)`` and ``(GJ, EI2, EI3)``.

    Raises
    ------
    ValueError
        If a stiffness is not positive and finite (the message names it), or a
        full block is not symmetric positive definite.

    Examples
    --------
    >>> s = Section(EA=10.0, GA2=4.0, GA3=4.0, GJ=1.0, EI2=2.0, EI3=3.0)
    >>> print(s.C_M)
    [[1. 0. 0.]
     [0. 2. 0.]
     [0. 0. 3.]]
    """

    EA: float
    GA2: float
    GA3: float
    GJ: float
    EI2: float
    EI3: float
    shape: SectionShape | None = None
    full_C_N: Matrix3 | None = None
    full_C_M: Matrix3 | None = None

    def __post_init__(self) -> None:
        for name in ("EA", "GA2", "GA3", "GJ", "EI2", "EI3"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        if self.shape is not None and not isinstance(self.shape, SectionShape):
            raise TypeError(f"shape must be a SectionShape or None, got {type(self.shape)}")
        for name, diag in (
            ("full_C_N", (self.EA, self.GA2, self.GA3)),
            ("full_C_M", (self.GJ, self.EI2, self.EI3)),
        ):
            value = getattr(self, name)
            if value is None:
                continue
            C = _matrix3(value, name)
            if not np.allclose(np.diag(C), diag, rtol=1e-14, atol=0.0):
                raise ValueError(f"the diagonal of {name} must equal the diagonal stiffnesses")
            object.__setattr__(self, name, _as_tuple(C))

    @property
    def C_N(self) -> np.ndarray:
        """Translational stiffness ``diag(EA, GA2, GA3)`` (or the full block), (3, 3).

        Examples
        --------
        >>> print(Section(10.0, 4.0, 5.0, 1.0, 2.0, 3.0).C_N)
        [[10.  0.  0.]
         [ 0.  4.  0.]
         [ 0.  0.  5.]]
        """
        if self.full_C_N is not None:
            return np.array(self.full_C_N)
        return np.diag([self.EA, self.GA2, self.GA3])

    @property
    def C_M(self) -> np.ndarray:
        """Rotational stiffness ``diag(GJ, EI2, EI3)`` (or the full block), (3, 3).

        Examples
        --------
        >>> print(Section(10.0, 4.0, 5.0, 1.0, 2.0, 3.0).C_M)
        [[1. 0. 0.]
         [0. 2. 0.]
         [0. 0. 3.]]
        """
        if self.full_C_M is not None:
            return np.array(self.full_C_M)
        return np.diag([self.GJ, self.EI2, self.EI3])

    @classmethod
    def from_matrices(
        cls, C_N: ArrayLike, C_M: ArrayLike, shape: SectionShape | None = None
    ) -> Section:
        """Section from full 3x3 stiffness blocks.

        Parameters
        ----------
        C_N, C_M : array_like, shape (3, 3)
            Symmetric positive definite translational and rotational blocks
            (material basis).  Diagonal blocks give an ordinary diagonal
            section.
        shape : SectionShape, optional

        Returns
        -------
        Section

        Raises
        ------
        ValueError
            If a block is not 3x3, not finite, not symmetric or not positive
            definite.

        Examples
        --------
        >>> C_N = [[10.0, 0.5, 0.0], [0.5, 4.0, 0.0], [0.0, 0.0, 4.0]]
        >>> s = Section.from_matrices(C_N, np.diag([1.0, 2.0, 3.0]))
        >>> s.EA, s.GA2, s.full_C_M is None
        (10.0, 4.0, True)
        >>> print(s.C_N[0])
        [10.   0.5  0. ]
        """
        CN, CM = _matrix3(C_N, "C_N"), _matrix3(C_M, "C_M")
        dn, dm = np.diag(CN), np.diag(CM)

        def full(C: np.ndarray) -> Matrix3 | None:
            return None if np.count_nonzero(C - np.diag(np.diag(C))) == 0 else _as_tuple(C)

        return cls(
            EA=dn[0], GA2=dn[1], GA3=dn[2], GJ=dm[0], EI2=dm[1], EI3=dm[2],
            shape=shape, full_C_N=full(CN), full_C_M=full(CM),
        )

    @classmethod
    def rectangle(
        cls,
        width: float,
        height: float,
        E: float,
        G: float | None = None,
        nu: float | None = None,
        shear_factor: float = 5.0 / 6.0,
    ) -> Section:
        """Solid rectangle, ``width`` along axis 2 and ``height`` along axis 3.

        ``A = w h``, ``I2 = w h^3 / 12`` (bending about axis 2, which moves the
        section along axis 3), ``I3 = h w^3 / 12``, ``J`` from
        :func:`rectangle_torsion_constant`, ``GA2 = GA3 = shear_factor G A``.

        Parameters
        ----------
        width, height : float
            Side lengths along section axes 2 and 3.
        E : float
            Young's modulus.
        G, nu : float, optional
            Shear modulus or Poisson's ratio (exactly one;
            ``G = E / (2 (1 + nu))``).
        shear_factor : float, optional
            Shear correction factor, default 5/6.

        Returns
        -------
        Section

        Examples
        --------
        >>> s = Section.rectangle(0.2, 0.1, E=12.0, G=5.0)
        >>> round(s.EI2, 12), round(s.EI3, 12), round(s.GA2, 12)
        (0.0002, 0.0008, 0.083333333333)
        """
        w, h = _positive(width, "width"), _positive(height, "height")
        E, G_ = _shear_modulus(E, G, nu)
        k = _positive(shear_factor, "shear_factor")
        A = w * h
        return cls(
            EA=E * A,
            GA2=k * G_ * A,
            GA3=k * G_ * A,
            GJ=G_ * rectangle_torsion_constant(w, h),
            EI2=E * w * h**3 / 12.0,
            EI3=E * h * w**3 / 12.0,
            shape=SectionShape("rectangle", width=w, height=h),
        )

    @classmethod
    def circle(
        cls,
        radius: float,
        E: float,
        G: float | None = None,
        nu: float | None = None,
        shear_factor: float | None = None,
    ) -> Section:
        """Solid circle.

        ``A = pi r^2``, ``I2 = I3 = pi r^4 / 4``, ``J = pi r^4 / 2`` (polar
        moment), ``GA2 = GA3 = shear_factor G A``.

        Parameters
        ----------
        radius : float
        E : float
            Young's modulus.
        G, nu : float, optional
            Shear modulus or Poisson's ratio (exactly one).
        shear_factor : float, optional
            Default ``6 (1 + nu) / (7 + 6 nu)`` (Cowper) when ``nu`` is given,
            else 0.9.

        Returns
        -------
        Section

        Examples
        --------
        >>> s = Section.circle(1.0, E=1.0, nu=0.0)
        >>> round(s.GJ / np.pi, 12), round(s.GA2 / np.pi, 12)
        (0.25, 0.428571428571)
        """
        r = _positive(radius, "radius")
        E, G_ = _shear_modulus(E, G, nu)
        if shear_factor is None:
            shear_factor = 0.9 if nu is None else 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
        k = _positive(shear_factor, "shear_factor")
        A = math.pi * r**2
        inertia = math.pi * r**4 / 4.0
        return cls(
            EA=E * A,
            GA2=k * G_ * A,
            GA3=k * G_ * A,
            GJ=G_ * 2.0 * inertia,
            EI2=E * inertia,
            EI3=E * inertia,
            shape=SectionShape("circle", radius=r),
        )

    @classmethod
    def tube(
        cls,
        outer_radius: float,
        inner_radius: float,
        E: float,
        G: float | None = None,
        nu: float | None = None,
        shear_factor: float | None = None,
    ) -> Section:
        """Circular tube (annulus).

        ``A = pi (ro^2 - ri^2)``, ``I2 = I3 = pi (ro^4 - ri^4) / 4``,
        ``J = pi (ro^4 - ri^4) / 2`` (polar moment of the annulus).

        Parameters
        ----------
        outer_radius, inner_radius : float
            ``0 <= inner_radius < outer_radius``.
        E : float
            Young's modulus.
        G, nu : float, optional
            Shear modulus or Poisson's ratio (exactly one).
        shear_factor : float, optional
            Default: Cowper's factor of the hollow circle,
            ``6 (1 + nu) (1 + m^2)^2 / ((7 + 6 nu) (1 + m^2)^2 + (20 + 12 nu) m^2)``
            with ``m = ri / ro``; it is ``6 (1 + nu) / (7 + 6 nu)`` for a solid
            section and tends to ``2 (1 + nu) / (4 + 3 nu)`` (about 0.53) for a
            thin wall.  If only ``G`` is given, ``nu = 0.3`` is used in it.

        Returns
        -------
        Section

        Examples
        --------
        >>> s = Section.tube(2.0, 1.0, E=1.0, G=1.0)
        >>> round(s.GJ / np.pi, 12), round(s.EA / np.pi, 12)
        (7.5, 3.0)
        """
        ro = _positive(outer_radius, "outer_radius")
        shape = SectionShape("tube", radius=ro, inner_radius=inner_radius)
        ri = float(shape.inner_radius)  # type: ignore[arg-type]
        E, G_ = _shear_modulus(E, G, nu)
        if shear_factor is None:
            v = 0.3 if nu is None else float(nu)
            m2 = (ri / ro) ** 2
            p = (1.0 + m2) ** 2
            shear_factor = 6.0 * (1.0 + v) * p / ((7.0 + 6.0 * v) * p + (20.0 + 12.0 * v) * m2)
        k = _positive(shear_factor, "shear_factor")
        A = math.pi * (ro**2 - ri**2)
        inertia = math.pi * (ro**4 - ri**4) / 4.0
        return cls(
            EA=E * A,
            GA2=k * G_ * A,
            GA3=k * G_ * A,
            GJ=G_ * 2.0 * inertia,
            EI2=E * inertia,
            EI3=E * inertia,
            shape=shape,
        )
