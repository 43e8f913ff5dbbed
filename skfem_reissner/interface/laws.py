"""Traction laws of foundations and interlayer bonds.

A law maps the gap ``Delta = p_B - p_A`` between paired points (for a
foundation: the fixed initial point minus the current point) to the force
per unit length that the bond exerts on layer A, ``t(Delta)``; layer B gets
``-t``. The protocol (duck-typed, see :class:`Law`):

* ``traction(gap, history) -> (t, dt_dgap)`` with ``gap`` (m, 3),
  ``t`` (m, 3) and ``dt_dgap`` (m, 3, 3);
* ``initial_history(m) -> ndarray or None`` and
  ``updated_history(gap, history) -> ndarray or None`` for laws with memory
  (updated on converged steps only);
* optionally ``energy(gap, history) -> (m,)`` stored energy per unit length
  for conservative laws.

:func:`skfem_reissner.testing.check_law_tangent` checks ``dt_dgap`` against
finite differences for any law.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.special import expit

from .. import _checks

__all__ = ["Law", "Linear", "TanhAdhesive", "TanhDamage", "Unilateral"]


class Law(Protocol):
    """Protocol of a traction law (see the module docstring)."""

    def traction(
        self, gap: np.ndarray, history: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Traction on layer A and its derivative with respect to the gap."""
        ...

    def initial_history(self, npoints: int) -> np.ndarray | None:
        """History variables of fresh points (None for laws without memory)."""
        ...

    def updated_history(self, gap: np.ndarray, history: np.ndarray | None) -> np.ndarray | None:
        """History after a converged step."""
        ...


def _stiffness(k, name: str = "k") -> np.ndarray:
    if isinstance(k, (str, bytes)) or k is None:
        raise _checks.InputTypeError(
            f"{name} must be a number or three numbers (finite and non-negative), got {k!r}")
    arr = _checks.real_array(name, k, finite=False, allow_nan=True)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise _checks.InputError(f"{name} must be a scalar or three values, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise _checks.InputError(f"{name} must be finite and non-negative, got {arr}")
    return arr


@dataclass(frozen=True)
class Linear:
    """Linear springs: ``t = diag(k) Delta``.

    Parameters
    ----------
    k : float or sequence of 3 floats
        Stiffness per unit length in the gap's basis (global, or the
        interface frame of layer A: tangential, then the two normals).

    Examples
    --------
    >>> import numpy as np
    >>> t, dt = Linear([1.0, 2.0, 3.0]).traction(np.array([[1.0, 1.0, 1.0]]))
    >>> t.tolist()
    [[1.0, 2.0, 3.0]]
    """

    k: tuple[float, float, float] | float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", tuple(float(v) for v in _stiffness(self.k, "Linear: k")))

    def traction(self, gap: np.ndarray, history: np.ndarray | None = None):
        """Traction ``diag(k) gap`` and its constant derivative."""
        k = np.asarray(self.k)
        t = gap * k
        dt = np.broadcast_to(np.diag(k), (gap.shape[0], 3, 3)).copy()
        return t, dt

    def initial_history(self, npoints: int) -> None:
        """No memory."""
        return

    def updated_history(self, gap: np.ndarray, history) -> None:
        """No memory."""
        return

    def energy(self, gap: np.ndarray, history=None) -> np.ndarray:
        """Stored energy per unit length ``1/2 Delta . K Delta``."""
        return 0.5 * np.einsum("ni,i,ni->n", gap, np.asarray(self.k), gap)


def _tanh_factor(d: np.ndarray, d0: float, w: float) -> tuple[np.ndarray, np.ndarray]:
    """``s(d) = 1/2 [1 - tanh((d - d0) / w)]`` and ``s'(d)``."""
    # 1/2 [1 - tanh(x)] = expit(-2x): no cancellation far past the break
    s = expit(-2.0 * (d - d0) / w)
    return s, -2.0 * s * (1.0 - s) / w


def _unit_and_norm(gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.sqrt(np.einsum("ni,ni->n", gap, gap))
    n = np.zeros_like(gap)
    nz = d > 0.0
    n[nz] = gap[nz] / d[nz, None]
    return n, d


@dataclass(frozen=True)
class TanhAdhesive:
    """Elastic adhesive whose stiffness falls off with the distance (the abstract's law).

    ``t = diag(k) s(d) Delta`` with ``s(d) = 1/2 [1 - tanh((d - d0) / w)]``
    and ``d = |Delta|`` the distance between the paired points. Reversible:
    once the points come back together the bond is back. For ``k`` equal in
    all directions the force is ``F(d) = k s(d) d`` along the gap, with its
    peak at ``d_p (1 + tanh((d_p - d0) / w)) = w``, ``F_max = k (d_p - w/2)``.

    Tangent: ``dt/dDelta = diag(k) [s I + s'(d) d n n^T]``, ``n = Delta / d``
    (finite as ``d -> 0``); non-symmetric for unequal ``k``, and negative
    along the gap past the peak.

    Parameters
    ----------
    k : float or 3 floats
        Initial stiffness per unit length.
    d0 : float
        Distance at which the stiffness has halved.
    w : float
        Width of the transition.

    Examples
    --------
    >>> import numpy as np
    >>> law = TanhAdhesive(1.0, d0=1.0, w=0.1)
    >>> round(law.peak()[1], 6)
    0.810706
    """

    k: tuple[float, float, float] | float = 1.0
    d0: float = 1.0
    w: float = 0.1

    def __post_init__(self) -> None:
        law = type(self).__name__
        object.__setattr__(self, "k", tuple(float(v) for v in _stiffness(self.k, f"{law}: k")))
        object.__setattr__(self, "d0", _checks.real(f"{law}: d0", self.d0, positive=True))
        object.__setattr__(self, "w", _checks.real(f"{law}: w", self.w, positive=True))

    def bond_factor(self, gap: np.ndarray, history=None) -> np.ndarray:
        """The stiffness factor ``s`` at each point (1 bonded, 0 broken)."""
        _, d = _unit_and_norm(gap)
        return _tanh_factor(d, self.d0, self.w)[0]

    def traction(self, gap: np.ndarray, history=None):
        """Traction and its derivative (see the class docstring)."""
        k = np.asarray(self.k)
        n, d = _unit_and_norm(gap)
        s, ds = _tanh_factor(d, self.d0, self.w)
        t = s[:, None] * gap * k
        dt = s[:, None, None] * np.eye(3) + (ds * d)[:, None, None] * n[:, :, None] * n[:, None, :]
        return t, k[None, :, None] * dt

    def initial_history(self, npoints: int) -> None:
        """No memory."""

    def updated_history(self, gap: np.ndarray, history) -> None:
        """No memory."""

    def energy(self, gap: np.ndarray, history=None) -> np.ndarray:
        """Stored energy per unit length (equal ``k`` only): ``k int_0^d s(r) r dr``."""
        k = np.asarray(self.k)
        if not np.all(k == k[0]):
            raise ValueError("the tanh adhesive has a potential only for equal k")
        _, d = _unit_and_norm(gap)
        x, wq = np.polynomial.legendre.leggauss(64)
        # split at d0 where the integrand turns: two 64-point rules
        out = np.zeros_like(d)
        for lo, hi in ((np.zeros_like(d), np.minimum(d, self.d0)), (np.minimum(d, self.d0), d)):
            r = 0.5 * (hi - lo)[:, None] * (x + 1.0) + lo[:, None]
            s, _ = _tanh_factor(r, self.d0, self.w)
            out += 0.5 * (hi - lo) * np.sum(wq * s * r, axis=1)
        return k[0] * out

    def peak(self) -> tuple[float, float]:
        """Distance ``d_p`` and force ``F_max / k`` of the peak (equal ``k``)."""
        from scipy.optimize import brentq

        d0, w = self.d0, self.w
        dp = brentq(lambda d: d * (1.0 + np.tanh((d - d0) / w)) - w, 0.0, d0 + 40 * w)
        return float(dp), float(dp - w / 2)


@dataclass(frozen=True)
class TanhDamage:
    """Irreversible tanh adhesive: the largest distance reached drives the stiffness.

    ``t = diag(k) s(d_max) Delta`` with ``d_max = max(d_hist, d)``; ``d_hist``
    is stored per interface point and updated on converged steps only. On
    unloading (``d < d_hist``) the traction follows the secant back to the
    origin, so a debonded zone stays debonded and reloads softer.

    Examples
    --------
    >>> import numpy as np
    >>> law = TanhDamage(1.0, d0=1.0, w=0.1)
    >>> h = law.updated_history(np.array([[1.2, 0, 0]]), law.initial_history(1))
    >>> float(law.traction(np.array([[0.5, 0, 0]]), h)[0][0, 0]) < 0.5 * 0.5
    True
    """

    k: tuple[float, float, float] | float = 1.0
    d0: float = 1.0
    w: float = 0.1

    def __post_init__(self) -> None:
        TanhAdhesive.__post_init__(self)  # same validation

    def _dmax(self, d, history):
        # at d == d_hist (the state a step starts from) the secant branch is
        # taken: unloading from there is stable, loading switches over at once
        h = np.zeros_like(d) if history is None else np.asarray(history)
        return np.maximum(h, d), d > h

    def bond_factor(self, gap: np.ndarray, history=None) -> np.ndarray:
        """Stiffness factor ``s(d_max)``."""
        _, d = _unit_and_norm(gap)
        return _tanh_factor(self._dmax(d, history)[0], self.d0, self.w)[0]

    def traction(self, gap: np.ndarray, history=None):
        """Traction and tangent: loading branch as the elastic law, secant on unloading."""
        k = np.asarray(self.k)
        n, d = _unit_and_norm(gap)
        dm, loading = self._dmax(d, history)
        s, ds = _tanh_factor(dm, self.d0, self.w)
        ds = np.where(loading, ds, 0.0)
        t = s[:, None] * gap * k
        dt = s[:, None, None] * np.eye(3) + (ds * d)[:, None, None] * n[:, :, None] * n[:, None, :]
        return t, k[None, :, None] * dt

    def initial_history(self, npoints: int) -> np.ndarray:
        """Largest distance reached: zero."""
        return np.zeros(npoints)

    def updated_history(self, gap: np.ndarray, history) -> np.ndarray:
        """``max(d_hist, d)``."""
        _, d = _unit_and_norm(gap)
        return self._dmax(d, history)[0]


@dataclass(frozen=True)
class Unilateral:
    """Compression-only normal contact added to another law (penalty).

    When the normal gap component closes below its initial value
    (``sign * Delta[component] < 0``) a penalty ``k Delta[component]`` pushes
    the layers apart, so broken layers do not pass through each other. Use it
    with ``frame="interface"`` so that the component is the normal of layer A.

    Parameters
    ----------
    law : traction law
        The bond (e.g. :class:`TanhAdhesive`); its history is passed through.
    k : float
        Penalty stiffness per unit length.
    component : int
        Gap component that is the contact normal (0, 1 or 2).
    sign : +1 or -1
        Direction in which ``Delta[component]`` grows when the layers separate.

    Examples
    --------
    >>> import numpy as np
    >>> law = Unilateral(Linear(0.0), k=10.0, component=2)
    >>> law.traction(np.array([[0, 0, -0.1], [0, 0, 0.1]]))[0][:, 2].tolist()
    [-1.0, 0.0]
    """

    law: Law
    k: float = 1.0
    component: int = 2
    sign: int = 1

    def __post_init__(self) -> None:
        missing = [m for m in ("traction", "initial_history", "updated_history")
                   if not callable(getattr(self.law, m, None))]
        if missing or isinstance(self.law, type):
            raise _checks.InputTypeError(
                f"Unilateral: law must be a traction law (e.g. Linear(k)), got {self.law!r}")
        object.__setattr__(self, "k", _checks.real("Unilateral: k", self.k, nonnegative=True))
        object.__setattr__(self, "component", _checks.integer(
            "Unilateral: component", self.component, minimum=0, maximum=2))
        sign = _checks.integer("Unilateral: sign", self.sign)
        if sign not in (1, -1):
            raise _checks.InputError(f"Unilateral: sign must be +1 or -1, got {self.sign}")
        object.__setattr__(self, "sign", sign)

    def bond_factor(self, gap, history=None):
        """Bond factor of the inner law."""
        f = getattr(self.law, "bond_factor", None)
        return np.ones(gap.shape[0]) if f is None else f(gap, history)

    def traction(self, gap: np.ndarray, history=None):
        """Inner traction plus the penalty on penetration."""
        t, dt = self.law.traction(gap, history)
        c = self.component
        closed = self.sign * gap[:, c] < 0.0
        t = t.copy()
        dt = dt.copy()
        t[:, c] += np.where(closed, self.k * gap[:, c], 0.0)
        dt[:, c, c] += np.where(closed, self.k, 0.0)
        return t, dt

    def initial_history(self, npoints: int):
        """History of the inner law."""
        return self.law.initial_history(npoints)

    def updated_history(self, gap: np.ndarray, history):
        """History of the inner law."""
        return self.law.updated_history(gap, history)

    def energy(self, gap: np.ndarray, history=None) -> np.ndarray:
        """Inner energy plus the penalty energy."""
        e = self.law.energy(gap, history)
        c = self.component
        closed = self.sign * gap[:, c] < 0.0
        return e + np.where(closed, 0.5 * self.k * gap[:, c] ** 2, 0.0)
