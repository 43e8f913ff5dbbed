"""Distributed contact: elastic foundations and bonds between layers.

An interface is a set of integration points (``order`` Gauss points per
element) on the elements of layer A inside a bonded region, each paired with
a fixed point (foundation) or with the material point of layer B closest to
it in the initial configuration (found by a KD-tree search within a cutoff).
Points sit on the layers at a section offset ``s`` (material basis).

Bond points move with the ends of their elements
-------------------------------------------------
A point at ``xi`` (0 to 1) of its element moves as the linear interpolation
of the element's two end points at the same offset,
``p = (1 - xi) p(0) + xi p(L)`` with ``p(x) = r(x) + R(x) s`` the element's
own interior kinematics (``p(0) = r_a + R_a s``; ``p(L) = r_b + R_b s`` once
the element's closure holds), on both layers. So the gap is linear along an
element of A between gaps that the end points of the two layers set, and the
default two Gauss points integrate the energy of a linear law on it exactly.

With the element's interior kinematics instead, the face-point gap of two
layers side by side, ``w -/+ (b/2) theta``, would combine a transverse
displacement ``w`` quadratic along the element with a twist ``theta`` that
varies linearly: a stiff bond ties them at every Gauss point, more
conditions than the element can meet without giving up its differential
bending, and locks (the twisting of the pair about its bond line is then
9 % too stiff on 64 elements at k = 1e8 EA/L^2 and 26 % at 1e10, without
convergence). With the interpolated gap a rigid bond ties only the end
points, and bonded layers converge at second order to the composite beam
for any bond stiffness, in every mode (docs/verification.md).
``order`` 1 (the element midpoint) leaves a gap alternating from node to
node unresisted by the bond; the frame of A (``frame="interface"``) is the
element's own at the point.

Gap and traction
----------------
``Delta = p_B - p_A - Delta0`` (global basis, ``Delta0`` the initial gap
vector, zero when the offsets put the points on facing surfaces and the end
points of the two layers face each other), or, with
``frame="interface"``, ``Delta = R_A^T (p_B - p_A) - R0_A^T Delta0`` in the
material frame of layer A at the point (component 1 tangential, 2 and 3
normal). Foundations: ``Delta = p0_A - p_A``. The law gives the force per
unit length on A, ``t(Delta)``; B gets ``-t``.

Condensation with interior points
---------------------------------
An end point at ``x = L`` depends on the element unknowns (strains), which are
condensed element by element. To keep that local, the interface forces act on
the nodes through the *total* derivative of the point along the closure
conditions, ``dp/dx = P_x - P_s B_s^{-1} B_x`` (``P = dp/d(x, s)``, ``B``
the closure Jacobian), and the element multipliers absorb the rest:
``lambda = lambda' + B_s^{-T} P_s^T f``. This is the same set of equations
as the stationarity of the whole Lagrangian (same solutions, same energy),
with a consistent tangent, and the condensed system keeps 6 unknowns per node.

Evaluation
----------
Both sides are evaluated in one pass: the end points of the elements of A
and B are stacked and the elements of both layers form one set, so each
Newton iteration makes one kinematics call (of the end points; the
points' positions, and their rows of the pair blocks, are interpolated from
them), one per-element pass for the forces of the points spread on the end
points (``f`` on A, ``-f`` on B), ``mu`` and ``G(mu)`` (``B_s`` is formed
directly; no element tangent is needed) and one per-pair pass: the compiled
passes of :mod:`~skfem_reissner.interface.kernels` (writing into arrays kept
between iterations; the geometric tangent is added to the element matrices
in place). Their numpy oracle, which the tests compare them with, is
``tests/numpy_interfaces.py``. The interpolation between the end points is
one object for both, :class:`_EndPoints`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.spatial import cKDTree

from .. import _checks
from ..beam.geometry import _E1, ElementGeometry, skew_b
from . import kernels as interface_kernels

__all__ = ["InterfaceSpec", "Region"]

_GAUSS = {n: np.polynomial.legendre.leggauss(n) for n in range(1, 9)}

@dataclass(frozen=True)
class Region:
    """Where a layer is bonded: arc-length intervals, a box, and/or mesh tags.

    A point is in the region if it satisfies every criterion given: its
    reference arc length from the start of the beam lies in one of the
    ``intervals``; its initial position lies in the ``box`` (lower and upper
    corners); its element belongs to one of the mesh subdomains ``tags``.
    A delamination is simply a segment left out.

    Interval ends may be infinite (``(0.5, inf)``: from 0.5 to the end);
    NaN, bools and strings are refused, and so are tags that are not strings.

    Examples
    --------
    >>> Region(intervals=((0.0, 1.0), (2.0, 3.0))).intervals
    ((0.0, 1.0), (2.0, 3.0))
    """

    intervals: tuple[tuple[float, float], ...] | None = None
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    tags: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.intervals is not None:
            if isinstance(self.intervals, (str, bytes)) or not hasattr(self.intervals, "__len__"):
                raise _checks.InputTypeError(
                    f"Region: intervals must be a sequence of (start, end) pairs, got "
                    f"{self.intervals!r}")
            iv = []
            for k, pair in enumerate(self.intervals):
                if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
                    raise _checks.InputError(
                        f"Region: intervals[{k}] must be a (start, end) pair, got {pair!r}")
                a = _checks.real(f"Region: intervals[{k}] start", pair[0], finite=False)
                b = _checks.real(f"Region: intervals[{k}] end", pair[1], finite=False)
                if not b > a:
                    raise _checks.InputError(
                        f"Region: interval ({a}, {b}) must have end > start")
                iv.append((a, b))
            if not iv:
                raise _checks.InputError("Region: intervals is empty (the region selects nothing)")
            object.__setattr__(self, "intervals", tuple(iv))
        if self.box is not None:
            if isinstance(self.box, (str, bytes)) or not hasattr(self.box, "__len__") or len(
                    self.box) != 2:
                raise _checks.InputError(
                    f"Region: box must be (lower, upper) corners, got {self.box!r}")
            lo, hi = (tuple(_checks.vector(f"Region: box {which} corner", c, 3).tolist())
                      for which, c in zip(("lower", "upper"), self.box))
            if any(h < lo_ for lo_, h in zip(lo, hi)):
                raise _checks.InputError(
                    f"Region: box must be (lower, upper) corners with upper >= lower: {self.box}")
            object.__setattr__(self, "box", (lo, hi))
        if self.tags is not None:
            tags = (self.tags,) if isinstance(self.tags, str) else tuple(self.tags)
            for t in tags:
                if not isinstance(t, str):
                    raise _checks.InputTypeError(
                        f"Region: tags must be mesh subdomain names (strings), got {t!r}")
            if not tags:
                raise _checks.InputError("Region: tags is empty (the region selects nothing)")
            object.__setattr__(self, "tags", tags)

    @classmethod
    def coerce(cls, region: Any, where: str = "region") -> Region | None:
        """Accept a Region, a tag name, one ``(start, end)`` interval or a list of them."""
        if region is None or isinstance(region, Region):
            return region
        if isinstance(region, str):
            return cls(tags=(region,))
        if isinstance(region, np.ndarray):
            region = region.tolist()
        if not isinstance(region, (list, tuple)):
            raise _checks.InputTypeError(
                f"{where} must be a Region, a mesh tag, a (start, end) interval or a list of "
                f"them, got {region!r} ({type(region).__name__})")
        if not region:
            raise _checks.InputError(f"{where} is empty (it would select nothing)")
        try:
            if all(isinstance(r, str) for r in region):
                return cls(tags=tuple(region))
            if len(region) == 2 and not any(isinstance(r, (tuple, list, np.ndarray))
                                            for r in region):
                return cls(intervals=((region[0], region[1]),))
            return cls(intervals=tuple(region))
        except _checks.InputError as err:
            raise type(err)(f"{where}: {err}".replace("Region: ", "")) from None

    def check(self, beam, where: str = "region") -> None:
        """Refuse tags that the beam's mesh does not have and intervals outside the beam."""
        if self.tags is not None:
            sub = beam.mesh.subdomains or {}
            for t in self.tags:
                if t not in sub:
                    raise _checks.InputError(
                        f"{where}: mesh tag {t!r} not found on {beam.label()}; known: "
                        f"{sorted(sub)}")
        if self.intervals is not None:
            length = beam.length
            for a, b in self.intervals:
                if b < 0.0 or a > length:
                    raise _checks.InputError(
                        f"{where}: interval ({a}, {b}) lies outside {beam.label()}, whose arc "
                        f"length runs from 0 to {length:.6g}")

    def contains(self, beam, elements: np.ndarray, arclength: np.ndarray,
                 positions: np.ndarray) -> np.ndarray:
        """Mask of points in the region (positions (m, 3) in the initial state)."""
        mask = np.ones(elements.size, dtype=bool)
        if self.intervals is not None:
            inside = np.zeros_like(mask)
            for a, b in self.intervals:
                inside |= (arclength >= a) & (arclength <= b)
            mask &= inside
        if self.box is not None:
            lo, hi = (np.asarray(c) for c in self.box)
            mask &= np.all((positions >= lo) & (positions <= hi), axis=1)
        if self.tags is not None:
            sub = beam.mesh.subdomains or {}
            tagged = np.zeros(beam.nelems, dtype=bool)
            for t in self.tags:
                if t not in sub:
                    raise ValueError(
                        f"mesh tag {t!r} not found on beam {beam.name or ''}; "
                        f"known: {sorted(sub)}"
                    )
                tagged[np.asarray(sub[t])] = True
            mask &= tagged[elements]
        return mask


@dataclass(frozen=True)
class InterfaceSpec:
    """An interface as declared on a model (see ``Model.interface``)."""

    beam_a: Any
    beam_b: Any  # None for a foundation
    law: Any
    offset_a: np.ndarray
    offset_b: np.ndarray
    region: Region | None
    frame: str
    cutoff: float | None
    order: int
    name: str | None = None


def _offset(value, what: str) -> np.ndarray:
    if value is None:
        return np.zeros(3)
    if isinstance(value, (str, bytes)) or _checks.is_real(value) or isinstance(
            value, (bool, np.bool_)):
        raise _checks.InputTypeError(
            f"{what} must be 2 (section plane) or 3 finite values, got {value!r}")
    v = _checks.real_array(what, value)
    if v.ndim != 1 or v.size not in (2, 3):
        raise _checks.InputError(
            f"{what} must be 2 (section plane) or 3 finite values, got shape {v.shape}: {value!r}")
    if v.size == 2:
        v = np.array([0.0, v[0], v[1]])
    return v


def _initial_points(geometry: ElementGeometry, beam, elems, xi, offset, p0, q0):
    """Positions ``p`` and section rotations ``Rx`` of points of ``beam`` at its
    initial state (compiled point kinematics)."""
    from ..solvers.state import State

    z = np.zeros((3, beam.nelems))
    initial = State(np.ascontiguousarray(p0, dtype=float), np.ascontiguousarray(q0), z, z, z, z)
    return interface_kernels.point_kinematics(
        geometry, np.ascontiguousarray(beam.mesh.t[0], dtype=np.int64), initial,
        np.ascontiguousarray(elems, dtype=np.int64), np.ascontiguousarray(xi, dtype=float),
        np.ascontiguousarray(np.broadcast_to(offset, (elems.size, 3)), dtype=float),
        jacobian=False)


def _meshes_face(spec, geom_a, elems_a: np.ndarray) -> bool:
    """Whether every node of layer A faces a node of layer B where they are bonded.

    The ends of the bonded elements of A (at A's offset) are projected on B
    (at B's offset): they must land on nodes of B. B's mesh then contains
    A's nodes there (it matches A's or refines it), and the bond is free of
    locking: its points tie the end points of A's elements to points of B
    that B's elements can follow. A node of A inside an element of B is tied
    to B's interpolation between that element's ends, which a stiff bond
    enforces against A's bending (measured in
    ``tests/test_interface_locking.py``).
    """
    beam_a, beam_b = spec.beam_a, spec.beam_b
    ua = np.unique(elems_a)
    ends = np.concatenate([ua, ua])
    xi = np.concatenate([np.zeros(ua.size), np.ones(ua.size)])
    p = _initial_points(geom_a, beam_a, ends, xi, spec.offset_a, beam_a.mesh.p,
                        beam_a.frames)["p"]
    found, _, xib, _ = _closest_points(beam_b, spec.offset_b, p, None)
    on_node = np.minimum(xib, 1.0 - xib) < 1e-6
    return bool(np.all(found) and np.all(on_node))


def _closest_points(beam, offset, targets, cutoff):
    """Closest material points of ``beam`` (at ``offset``) to ``targets`` (m, 3)."""
    geom = beam.geometry
    ne = beam.nelems
    nsub = 8
    xs = np.linspace(0.0, 1.0, nsub + 1)
    elems = np.repeat(np.arange(ne), nsub + 1)
    xis = np.tile(xs, ne)
    p0, q0 = beam.mesh.p, beam.frames
    samples = _initial_points(geom, beam, elems, xis, offset, p0, q0)["p"]
    tree = cKDTree(samples)
    spacing = float(geom.length.max()) / nsub
    reach = np.inf if cutoff is None else cutoff + spacing
    dist, idx = tree.query(targets, k=1, distance_upper_bound=reach)
    found = np.isfinite(dist)
    e = np.where(found, elems[np.minimum(idx, elems.size - 1)], 0)
    xi = np.where(found, xis[np.minimum(idx, elems.size - 1)], 0.0)
    # refine by Newton on (p(xi) - target) . p'(xi) = 0, with
    # p' = L R(x) (a + Omega x s) and p'' = L^2 R(x) Omega x (a + Omega x s)
    # (initial state: a = E1 + c, Omega = K0); a step leaving the element
    # continues on the neighbour
    for _ in range(8):
        kin = _initial_points(geom, beam, e, xi, offset, p0, q0)
        Le = geom.length[e]
        Om = geom.curvature[e]
        a = _E1 + geom.chord_offset[e]
        v = a + np.cross(Om, offset)
        d1 = Le[:, None] * np.einsum("nij,nj->ni", kin["Rx"], v)
        d2 = Le[:, None] ** 2 * np.einsum("nij,nj->ni", kin["Rx"], np.cross(Om, v))
        res = kin["p"] - targets
        f1 = np.einsum("ni,ni->n", res, d1)
        f2 = np.einsum("ni,ni->n", d1, d1) + np.einsum("ni,ni->n", res, d2)
        step = -f1 / np.where(f2 > 0, f2, np.einsum("ni,ni->n", d1, d1))
        xi = xi + np.clip(step, -0.5, 0.5)
        back = (xi < 0.0) & (e > 0)
        fwd = (xi > 1.0) & (e < ne - 1)
        e = np.where(back, e - 1, np.where(fwd, e + 1, e))
        xi = np.where(back, xi + 1.0, np.where(fwd, xi - 1.0, xi))
        xi = np.clip(xi, 0.0, 1.0)
    p = _initial_points(geom, beam, e, xi, offset, p0, q0)["p"]
    d = np.linalg.norm(p - targets, axis=1)
    if cutoff is not None:
        found &= d <= cutoff
    return found, e, xi, p


def _default_cutoff(label: str, spec: InterfaceSpec, pA0: np.ndarray, pB0: np.ndarray,
                    candidates: np.ndarray) -> np.ndarray:
    """Pairs within the default cutoff (see ``Model.interface``), as a mask.

    The cutoff is the larger element length of the two beams plus the
    smallest initial distance of the candidate pairs; if that distance alone
    is larger than the element length, the layers are not facing each other
    and an explicit cutoff is needed.
    """
    d = np.linalg.norm(pB0 - pA0, axis=1)
    size = max(float(spec.beam_a.geometry.length.max()), float(spec.beam_b.geometry.length.max()))
    closest = float(d[candidates].min())
    if closest > size:
        raise ValueError(
            f"{label}: the layers are {closest:.6g} apart at their closest, more than the "
            f"largest element length {size:.6g}, so the default cutoff bonds no point; give "
            "offset_a and offset_b that put the bonded faces together, or pass cutoff= to "
            "bond layers this far apart")
    return d <= size + closest


class _Grouping:
    """Sum per-point arrays by element (the grouping is fixed)."""

    def __init__(self, elems: np.ndarray) -> None:
        self.elems = elems
        self.order = np.argsort(elems, kind="stable")
        sorted_e = elems[self.order]
        self.starts = np.flatnonzero(np.r_[True, sorted_e[1:] != sorted_e[:-1]])
        self.unique = sorted_e[self.starts]
        counts = np.diff(np.r_[self.starts, elems.size])
        # the points of group k are order[ptr[k]:ptr[k + 1]]
        self.ptr = np.r_[self.starts, elems.size].astype(np.int64)
        # equal counts (the usual case: all quadrature points of each element)
        # sum as a reshape; otherwise by a sparse sum matrix
        self._count = int(counts[0]) if np.all(counts == counts[0]) else 0
        if self._count:
            self._matrix = None
        else:
            rows = np.repeat(np.arange(self.unique.size), counts)
            self._matrix = csr_matrix((np.ones(elems.size), (rows, self.order)),
                                      shape=(self.unique.size, elems.size))

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Sum of ``values`` (m, ...) over the points of each unique element."""
        shape = values.shape[1:]
        if self._count:
            return values[self.order].reshape(self.unique.size, self._count, *shape).sum(axis=1)
        return np.asarray(self._matrix @ values.reshape(values.shape[0], -1)).reshape(
            self.unique.size, *shape)


class _EndPoints:
    """The end points of the elements that carry bond points, and the linear
    interpolation of the bond points between them.

    Every element with bond points contributes its two end points (``xi`` 0
    and 1, at the section offset of its points), in the order of
    ``numpy.unique`` of the elements, end a first. A bond point at ``xi`` of
    its element moves as ``p = (1 - xi) p_0 + xi p_1`` (see the module
    docstring); :meth:`interpolate` forms that (and anything linear in the
    end points' unknowns, such as their derivatives), :meth:`spread` is its
    transpose (the point forces on the end points).

    Examples
    --------
    >>> e = _EndPoints(np.array([3, 1, 3]), np.array([0.25, 0.5, 1.0]), np.zeros((3, 3)))
    >>> e.elems.tolist(), e.xi.tolist()
    ([1, 1, 3, 3], [0.0, 1.0, 0.0, 1.0])
    >>> e.interpolate(np.array([0.0, 2.0, 4.0, 8.0])).tolist()
    [5.0, 1.0, 8.0]
    >>> e.spread(np.array([[1.0], [1.0], [1.0]])).ravel().tolist()
    [0.5, 0.5, 0.75, 1.25]
    """

    def __init__(self, elems: np.ndarray, xi: np.ndarray, offsets: np.ndarray) -> None:
        unique, first, inverse = np.unique(elems, return_index=True, return_inverse=True)
        self.elems = np.repeat(unique, 2)
        self.xi = np.tile([0.0, 1.0], unique.size)
        self.offsets = np.repeat(offsets[first], 2, axis=0)
        self.first = 2 * inverse
        self.c = np.asarray(xi, dtype=float)
        n, nv = elems.size, self.elems.size
        cols = np.arange(n)
        self._spread = csr_matrix(
            (np.concatenate([1.0 - self.c, self.c]),
             (np.concatenate([self.first, self.first + 1]), np.concatenate([cols, cols]))),
            shape=(nv, n))

    def interpolate(self, values: np.ndarray) -> np.ndarray:
        """``(1 - xi) v_0 + xi v_1`` per bond point; ``values`` (nv, ...) per end point."""
        c = self.c.reshape((-1,) + (1,) * (values.ndim - 1))
        return (1.0 - c) * values[self.first] + c * values[self.first + 1]

    def spread(self, values: np.ndarray) -> np.ndarray:
        """Transpose of :meth:`interpolate`: values (n, ...) of the points summed on the ends."""
        flat = values.reshape(values.shape[0], -1)
        return np.asarray(self._spread @ flat).reshape((self.elems.size,) + values.shape[1:])


class CompiledInterface:
    """Integration points of one interface, with residual and tangent."""

    def __init__(self, spec: InterfaceSpec, comp) -> None:
        model = comp.model
        for b in (spec.beam_a, spec.beam_b):
            if b is not None and np.any(b.geometry.strain_is_global()):
                raise NotImplementedError(
                    "interfaces are available for beams with material-basis strains "
                    "(strain_basis='material') only")
        self.spec = spec
        self.law = spec.law
        beam_a = spec.beam_a
        geom_a = beam_a.geometry
        order = spec.order
        if order not in _GAUSS:
            raise ValueError(f"quadrature order must be 1..8, got {order}")
        xg, wg = _GAUSS[order]
        ne = beam_a.nelems
        elems = np.repeat(np.arange(ne), order)
        xi = np.tile(0.5 * (xg + 1.0), ne)
        weight = np.tile(0.5 * wg, ne) * geom_a.length[elems]
        start = np.concatenate([[0.0], np.cumsum(geom_a.length)])[:-1]
        arclength = start[elems] + xi * geom_a.length[elems]
        kin0 = _initial_points(geom_a, beam_a, elems, xi, spec.offset_a, beam_a.mesh.p,
                               beam_a.frames)
        pA0 = kin0["p"]
        mask = np.ones(elems.size, dtype=bool)
        if spec.region is not None:
            mask &= spec.region.contains(beam_a, elems, arclength, pA0)
        self.foundation = spec.beam_b is None
        index = next(i for i, other in enumerate(model.interfaces) if other is spec)
        label = f"interface {index}" + (f" ({spec.name!r})" if spec.name else "")
        if not self.foundation:
            if spec.beam_b is beam_a:
                raise ValueError(f"{label}: an interface needs two different beams")
            found, eb, xib, pB0 = _closest_points(spec.beam_b, spec.offset_b, pA0, spec.cutoff)
            if spec.cutoff is None and np.any(mask & found):
                found &= _default_cutoff(label, spec, pA0, pB0, mask & found)
            mask &= found
        if not np.any(mask):
            raise ValueError(
                f"{label}: the interface has no points: no point of layer A in the region"
                + ("" if self.foundation else " comes within the cutoff of layer B")
            )
        self.npoints = int(mask.sum())
        oa = model.element_slice(beam_a).start
        self.elem_a = oa + elems[mask]
        self.xi_a = xi[mask]
        self.weight = weight[mask]
        self.arclength = arclength[mask]
        self.offset_a = np.broadcast_to(spec.offset_a, (self.npoints, 3)).copy()
        self.R0_a = kin0["Rx"][mask]
        if not self.foundation:
            ob = model.element_slice(spec.beam_b).start
            self.elem_b = ob + eb[mask]
            self.xi_b = xib[mask]
            self.offset_b = np.broadcast_to(spec.offset_b, (self.npoints, 3)).copy()
            self.meshes_face = _meshes_face(spec, geom_a, elems[mask])
            if not self.meshes_face:
                warnings.warn(
                    f"{label}: nodes of layer A, {model._label(beam_a)}, face the inside of "
                    f"elements of layer B, {model._label(spec.beam_b)}, in the bonded region; "
                    "a bond much stiffer than the layers locks there (the two-layer slip "
                    "case with 64 elements on A against 32 on B is 13.5 % too stiff); give B "
                    "a mesh that contains A's nodes there (the same, or a refinement of it), "
                    "or pass the coarser layer as A (docs/index.md, 'Meshes of bonded "
                    "layers')", UserWarning, stacklevel=2)
        if spec.frame not in ("global", "interface"):
            raise ValueError(f"frame must be 'global' or 'interface', got {spec.frame!r}")
        self.local = spec.frame == "interface"
        self.history = self.law.initial_history(self.npoints)
        if self.foundation:
            self._elems, self._xi, self._offsets = self.elem_a, self.xi_a, self.offset_a
        else:
            self._elems = np.concatenate([self.elem_a, self.elem_b])
            self._xi = np.concatenate([self.xi_a, self.xi_b])
            self._offsets = np.concatenate([self.offset_a, self.offset_b])
        # the bond points move with the end points of their elements (see the
        # module docstring); their initial positions, and the initial gap, are
        # those of the interpolation too
        self.ends = _EndPoints(self._elems, self._xi, self._offsets)
        e = self.ends
        p0 = e.interpolate(interface_kernels.point_kinematics(
            comp.geometry, comp.ea, comp.initial, e.elems, e.xi, e.offsets, jacobian=False,
            frames=False)["p"])
        m = self.npoints
        self.p0_a = p0[:m]
        if self.foundation:
            self.gap0 = np.zeros((m, 3))
        else:
            self.p0_b = p0[m:]
            self.gap0 = self.p0_b - self.p0_a
        if self.local:
            self.gap0_local = np.einsum("nji,nj->ni", self.R0_a, self.gap0)
        # elements of A and B are disjoint (two different beams); the
        # per-element terms are those of the end points
        self.group = _Grouping(e.elems)
        ug = self.group.unique
        self.unique_dofs = comp.edofs[ug]  # global dofs of the interface's elements
        g = comp.geometry
        self._geo = ElementGeometry(g.length[ug], g.curvature[ug], g.chord_offset[ug])
        # dof groups: per element of A (and B) for the geometric part, per
        # element pair (the points of an element of A paired with the same
        # element of B, summed) for the force stiffness
        ed = comp.edofs
        self.elem_dofs_a = ed[self.elem_a]
        if not self.foundation:
            key = self.elem_a * comp.model.nelems + self.elem_b
        else:
            key = self.elem_a
        self._pairing = _Grouping(key)
        first = self._pairing.order[self._pairing.starts]
        if not self.foundation:
            self.pair_dofs = np.concatenate([ed[self.elem_a[first]], ed[self.elem_b[first]]],
                                            axis=1)
        else:
            self.pair_dofs = ed[self.elem_a[first]]

    # -- kinematics --------------------------------------------------------
    def _kin(self, comp, state, elems, xi, offset, store="_store", frames=None):
        if not hasattr(self, store):
            setattr(self, store, {})
        # the compiled passes form the derivatives they need themselves, and
        # the point frames only in the interface frame
        return interface_kernels.point_kinematics(
            comp.geometry, comp.ea, state, elems, xi, offset, getattr(self, store),
            jacobian=False, frames=self.local if frames is None else frames)

    def _kin_all(self, comp, state):
        """Kinematics of the end points, and of the bond points of A and B.

        Returns ``(kin, kA, kB)``: ``kin`` of the end points (both sides, as
        :attr:`ends` lists them), ``kA`` and ``kB`` the bond points of each
        side (``kB`` None for a foundation): their positions ``p``
        (interpolated between the end points); in the interface frame ``kA``
        also has the frame of A at its points (``Rx``, ``x``, ``RaT_x``: the
        element's own interior kinematics).
        """
        e = self.ends
        kin = self._kin(comp, state, e.elems, e.xi, e.offsets)
        pts = {"p": e.interpolate(kin["p"])}
        m = self.npoints
        kA = {k: v[:m] for k, v in pts.items()}
        kB = None if self.foundation else {k: v[m:] for k, v in pts.items()}
        if self.local:
            fr = self._kin(comp, state, self.elem_a, self.xi_a, self.offset_a,
                           store="_store_frames", frames=True)
            kA.update({k: fr[k] for k in ("Rx", "x", "RaT_x")})
        return kin, kA, kB

    def _gaps(self, comp, state):
        kin, kA, kB = self._kin_all(comp, state)
        if self.foundation:
            d = self.p0_a - kA["p"]
        else:
            d = kB["p"] - kA["p"]
        if self.local:
            gap = np.einsum("nji,nj->ni", kA["Rx"], d) - self.gap0_local
        else:
            gap = d - self.gap0
        return gap, d, kin, kA, kB

    def gaps(self, comp, state):
        """Points, gaps (in the law's basis) and the kinematics of both sides."""
        gap, d, _, kA, kB = self._gaps(comp, state)
        return gap, d, kA, kB

    def tractions(self, comp, state):
        """Gap (law basis) and traction on A (law basis) at every point."""
        gap, _, _, _ = self.gaps(comp, state)
        t, _ = self.law.traction(gap, self.history)
        return gap, t

    # -- residual and tangent ------------------------------------------------
    def contribute(self, comp, state, X, J, K=None):
        """Residual, tangents and right-hand-side constants of the interface.

        Parameters
        ----------
        comp : the compiled model
        state : State
        X : ndarray, shape (nelems, 12, 13)
            Condensation output of all elements (see ``condense``).
        J : None
            Not read (``B_s`` is formed from the state); kept in the
            signature, which the numpy oracle of the tests shares.
        K : ndarray, shape (nelems, 12, 12), optional
            Condensed element matrices. When given, the geometric tangent is
            added to them in place (``geo`` is then empty).

        Returns
        -------
        dict
            ``res`` (npairs, 12 or 24) nodal residual on ``pair_dofs`` (one
            row per element pair); ``pair`` (npairs, 24, 24) or (npairs, 12,
            12) force stiffness on ``pair_dofs`` (an array, or from the
            compiled pass a :class:`~skfem_reissner.linalg.assembly.FactoredBlocks`,
            which the band assembly multiplies out as it sums); ``pair_const``
            (npairs, 12 or 24) residual
            constants of the linear step; ``geo`` and ``const_elem``: lists of
            (element indices, (k, 12, 12) tangents / (k, 12) constants) on the
            element dofs; ``mu``: list of (element indices, (k, 6)) end-force
            corrections ``lambda = lambda' + mu``.
        """
        gap, d, kin, kA, _ = self._gaps(comp, state)
        t_law, dt_law = self.law.traction(gap, self.history)
        w = self.weight[:, None]
        if self.local:
            RA = kA["Rx"]
            t = np.einsum("nij,nj->ni", RA, t_law)
            Kt = RA @ dt_law @ np.swapaxes(RA, 1, 2)
        else:
            t, Kt = t_law, dt_law
        f_A_G = w * t
        K_G = self.weight[:, None, None] * Kt
        m = self.npoints
        # both sides at once: points of A, then of B (force -f_A_G), spread on
        # the end points of their elements
        f = f_A_G if self.foundation else np.concatenate([f_A_G, -f_A_G])
        fe = self.ends.spread(f)
        elems = self._elems
        # per element: Q = d(P^T f) - G(mu), Kg = -W^T Q W, W = [I; -X1]
        grouping = self.group
        uel = grouping.unique
        if self.local:
            # rotation of the frame of A: d(w t) = K_G dd + Cth dtheta_A
            RxT = kA["x"][:, None, None] * kA["RaT_x"]
            Cth = K_G @ skew_b(d) - w[:, :, None] * skew_b(t)
        else:
            RxT = Cth = None
        X = np.ascontiguousarray(X, dtype=float)
        Kt = np.zeros((comp.model.nelems, 12, 12)) if K is None else K
        # the compiled passes (their numpy oracle: tests/numpy_interfaces.py);
        # the per-element pass writes the rows Pt (and constants) of the
        # end points, one block each; the bond points' rows Pc of the pair
        # blocks are their interpolation
        ends = self._end_rows()
        cel, mu = interface_kernels.element_terms(
            kin, fe, grouping.ptr, grouping.order, uel, comp.geometry, comp.ea, comp.eb,
            state, X, Kt, self._store, rows=ends)
        geo = [(uel, Kt[uel])] if K is None else []
        rows = interface_kernels.pair_rows(self._pairing.ptr, self._pairing.order,
                                           not self.foundation, self._store)
        interface_kernels.interpolate_rows(ends, rows, self.ends.first, self.ends.c, m)
        pair, res, const = interface_kernels.pair_terms(
            rows, X, elems, m, not self.foundation, K_G, f_A_G, RxT, Cth,
            self._pairing.ptr, self._pairing.order, self._store)
        return {"geo": geo, "const_elem": [(uel, cel)], "mu": [(uel, mu)],
                "pair": pair, "res": res, "pair_const": const}

    def _end_rows(self) -> dict[str, np.ndarray]:
        """Arrays into which the per-element pass writes the end points' rows.

        The rows ``Pt`` (3 x 12, the nodal columns of its element) and the
        constants ``cp`` of every end point, each in a pair block of its own
        (:func:`~skfem_reissner.interface.kernels.pair_rows` with one point
        per block, all on side A).
        """
        store = self._store
        nv = self.ends.elems.size
        if store.get("end_left") is None or store["end_left"].shape != (nv, 3, 12):
            store["end_left"] = np.zeros((nv, 3, 12))
            store["end_cp"] = np.zeros((nv, 3))
            store["end_pair"] = np.arange(nv, dtype=np.int64)
            store["end_slot"] = np.zeros(nv, dtype=np.int64)
        return {"left": store["end_left"], "cp": store["end_cp"],
                "point_pair": store["end_pair"], "point_slot": store["end_slot"]}

    def update_history(self, comp, state) -> None:
        """Commit law history at a converged state."""
        gap, _, _, _ = self.gaps(comp, state)
        self.history = self.law.updated_history(gap, self.history)

    def data(self, comp, state) -> dict[str, np.ndarray]:
        """Point positions, gaps and tractions at a state."""
        gap, _, kA, kB = self.gaps(comp, state)
        t, _ = self.law.traction(gap, self.history)
        out = {"points_a": kA["p"].T.copy(), "gap": gap.T.copy(), "traction": t.T.copy(),
               "arclength": self.arclength.copy()}
        if kB is not None:
            out["points_b"] = kB["p"].T.copy()
        if self.history is not None:
            out["history"] = np.array(self.history, copy=True)
        return out

