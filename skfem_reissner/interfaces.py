"""Distributed contact: elastic foundations and bonds between layers.

An interface is a set of integration points on the elements of layer A
inside a bonded region, each paired with a fixed point (foundation) or with
the material point of layer B closest to it in the initial configuration
(found by a KD-tree search within a cutoff). Points sit on the layers at a
section offset ``s`` (material basis), ``p = r(x) + R(x) s``, positioned with
the element's own interior kinematics.

Gap and traction
----------------
``Delta = p_B - p_A - Delta0`` (global basis, ``Delta0`` the initial gap
vector, zero when the offsets put the points on facing surfaces), or, with
``frame="interface"``, ``Delta = R_A^T (p_B - p_A) - R0_A^T Delta0`` in the
material frame of layer A at the point (component 1 tangential, 2 and 3
normal). Foundations: ``Delta = p0_A - p_A``. The law gives the force per
unit length on A, ``t(Delta)``; B gets ``-t``.

Condensation with interior points
---------------------------------
An interior point depends on the element unknowns (strains), which are
condensed element by element. To keep that local, the interface forces act on
the nodes through the *total* derivative of the point along the closure
conditions, ``dp/dx = P_x - P_s B_s^{-1} B_x`` (``P = dp/d(x, s)``, ``B``
the closure Jacobian), and the element multipliers absorb the rest:
``lambda = lambda' + B_s^{-T} P_s^T f``. This is the same set of equations
as the stationarity of the whole Lagrangian (same solutions, same energy),
with a consistent tangent, and the condensed system keeps 6 unknowns per node.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .beam_kernels import (
    _E1,
    ElementGeometry,
    element_equations,
    interior_point_kinematics,
    interior_point_load,
    skew_b,
)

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
            iv = tuple((float(a), float(b)) for a, b in self.intervals)
            for a, b in iv:
                if not b > a:
                    raise ValueError(f"interval ({a}, {b}) must have end > start")
            object.__setattr__(self, "intervals", iv)
        if self.box is not None:
            lo, hi = (tuple(float(v) for v in c) for c in self.box)
            if len(lo) != 3 or len(hi) != 3 or any(h < lo_ for lo_, h in zip(lo, hi)):
                raise ValueError(f"box must be (lower, upper) corners with upper >= lower: {self.box}")
            object.__setattr__(self, "box", (lo, hi))
        if self.tags is not None:
            object.__setattr__(self, "tags", tuple(str(t) for t in self.tags))

    @classmethod
    def coerce(cls, region: Any) -> Region | None:
        """Accept a Region, a tag name, one ``(start, end)`` interval or a list of them."""
        if region is None or isinstance(region, Region):
            return region
        if isinstance(region, str):
            return cls(tags=(region,))
        arr = np.asarray(region, dtype=object)
        if arr.ndim == 1 and arr.size == 2 and not isinstance(region[0], (tuple, list)):
            return cls(intervals=((region[0], region[1]),))
        if all(isinstance(r, str) for r in region):
            return cls(tags=tuple(region))
        return cls(intervals=tuple(tuple(r) for r in region))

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
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape == (2,):
        v = np.array([0.0, v[0], v[1]])
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{what} must be 2 (section plane) or 3 finite values, got {value}")
    return v


def _initial_points(geometry: ElementGeometry, beam, elems, xi, offset, p0, q0):
    t = beam.mesh.t
    z = np.zeros((elems.size, 3))
    kin = interior_point_kinematics(
        geometry, elems, xi, np.broadcast_to(offset, (elems.size, 3)),
        p0[:, t[0, elems]].T, q0[:, t[0, elems]].T, z, z,
    )
    return kin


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


class _Grouping:
    """Sum per-point arrays by element (the grouping is fixed)."""

    def __init__(self, elems: np.ndarray) -> None:
        self.elems = elems
        self.order = np.argsort(elems, kind="stable")
        sorted_e = elems[self.order]
        self.starts = np.flatnonzero(np.r_[True, sorted_e[1:] != sorted_e[:-1]])
        self.unique = sorted_e[self.starts]

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Sum of ``values`` (m, ...) over the points of each unique element."""
        return np.add.reduceat(values[self.order], self.starts, axis=0)


class CompiledInterface:
    """Integration points of one interface, with residual and tangent."""

    def __init__(self, spec: InterfaceSpec, comp) -> None:
        model = comp.model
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
        if not self.foundation:
            if spec.beam_b is beam_a:
                raise ValueError("an interface needs two different beams")
            found, eb, xib, pB0 = _closest_points(spec.beam_b, spec.offset_b, pA0, spec.cutoff)
            mask &= found
        if not np.any(mask):
            raise ValueError(
                "the interface has no points: no point of layer A in the region"
                + ("" if self.foundation else " comes within the cutoff of layer B")
            )
        self.npoints = int(mask.sum())
        oa = model.element_slice(beam_a).start
        self.elem_a = oa + elems[mask]
        self.xi_a = xi[mask]
        self.weight = weight[mask]
        self.arclength = arclength[mask]
        self.offset_a = np.broadcast_to(spec.offset_a, (self.npoints, 3)).copy()
        self.p0_a = pA0[mask]
        self.R0_a = kin0["Rx"][mask]
        if self.foundation:
            self.gap0 = np.zeros((self.npoints, 3))
        else:
            ob = model.element_slice(spec.beam_b).start
            self.elem_b = ob + eb[mask]
            self.xi_b = xib[mask]
            self.offset_b = np.broadcast_to(spec.offset_b, (self.npoints, 3)).copy()
            self.p0_b = pB0[mask]
            self.gap0 = self.p0_b - self.p0_a
        if spec.frame not in ("global", "interface"):
            raise ValueError(f"frame must be 'global' or 'interface', got {spec.frame!r}")
        self.local = spec.frame == "interface"
        if self.local:
            self.gap0_local = np.einsum("nji,nj->ni", self.R0_a, self.gap0)
        self.history = self.law.initial_history(self.npoints)
        self.group_a = _Grouping(self.elem_a)
        self.group_b = None if self.foundation else _Grouping(self.elem_b)
        # dof groups: per element of A (and B) for the geometric part, per
        # point pair for the force stiffness
        ed = comp.edofs
        self.elem_dofs_a = ed[self.elem_a]
        if not self.foundation:
            self.pair_dofs = np.concatenate([ed[self.elem_a], ed[self.elem_b]], axis=1)
        else:
            self.pair_dofs = ed[self.elem_a]

    # -- kinematics --------------------------------------------------------
    def _kin(self, comp, state, elems, xi, offset):
        r, q = state.positions, state.quaternions
        ea = comp.ea[elems]
        return interior_point_kinematics(
            comp.geometry, elems, xi, offset, r[:, ea].T, q[:, ea].T,
            state.strains[:, elems].T, state.curvatures[:, elems].T,
        )

    def gaps(self, comp, state):
        """Points, gaps (in the law's basis) and the kinematics of both sides."""
        kA = self._kin(comp, state, self.elem_a, self.xi_a, self.offset_a)
        if self.foundation:
            kB = None
            d = self.p0_a - kA["p"]
        else:
            kB = self._kin(comp, state, self.elem_b, self.xi_b, self.offset_b)
            d = kB["p"] - kA["p"]
        if self.local:
            gap = np.einsum("nji,nj->ni", kA["Rx"], d) - self.gap0_local
        else:
            gap = d - self.gap0
        return gap, d, kA, kB

    def tractions(self, comp, state):
        """Gap (law basis) and traction on A (law basis) at every point."""
        gap, _, _, _ = self.gaps(comp, state)
        t, _ = self.law.traction(gap, self.history)
        return gap, t

    # -- residual and tangent ------------------------------------------------
    def _side(self, comp, state, kin, grouping, force, X, J):
        """Nodal residual and geometric tangent of forces at the points of one side.

        Returns P_tilde (m,3,12), the residual (m,12), the elements, their
        geometric tangent (k,12,12) and right-hand-side constants (k,12),
        the end-force corrections mu (k,6), and X0s, Ps per point.
        """
        elems = grouping.elems
        X1s = X[elems, 0:6, :12]
        X0s = X[elems, 0:6, 12]
        Jp = kin["Jp"]
        Px, Ps = Jp[:, :, :12], Jp[:, :, 12:18]
        Pt = Px - Ps @ X1s
        res = -np.einsum("nik,ni->nk", Pt, force)
        uel = grouping.unique
        _, Jl = interior_point_load(kin, force, None, tangent=True)
        Q = -grouping.sum(Jl[:, :18, :18])
        PsTf = grouping.sum(np.einsum("nik,ni->nk", Ps, force))
        r, q = state.positions, state.quaternions
        ea, eb = comp.ea[uel], comp.eb[uel]
        geo = ElementGeometry(comp.geometry.length[uel], comp.geometry.curvature[uel],
                              comp.geometry.chord_offset[uel])
        zC = np.zeros((3, 3))
        args = (r[:, ea].T, q[:, ea].T, r[:, eb].T, q[:, eb].T,
                state.strains[:, uel].T, state.curvatures[:, uel].T)
        if J is None:  # the compiled kernel gives no element tangent: closure rows here
            z3 = np.zeros((uel.size, 3))
            Bs = element_equations(geo, zC, zC, *args, z3, z3)[1][:, 18:24, 12:18]
        else:
            Bs = J[uel, 18:24, 12:18]
        mu = np.linalg.solve(np.swapaxes(Bs, 1, 2), PsTf[:, :, None])[:, :, 0]
        _, JG = element_equations(geo, zC, zC, *args, mu[:, :3], mu[:, 3:])
        Q -= JG[:, :18, :18]
        X1u = X[uel, 0:6, :12]
        W = np.concatenate([np.broadcast_to(np.eye(12), (uel.size, 12, 12)), -X1u], axis=1)
        Kg = -np.swapaxes(W, 1, 2) @ Q @ W
        const = np.einsum("nki,nkj,nj->ni", W, Q[:, :, 12:18], X[uel, 0:6, 12])
        return Pt, res, uel, Kg, const, mu, X0s, Ps

    def contribute(self, comp, state, X, J):
        """Residual, tangents and right-hand-side constants of the interface.

        Parameters
        ----------
        comp : the compiled model
        state : State
        X : ndarray, shape (nelems, 12, 13)
            Condensation output of all elements (see ``condense``).
        J : ndarray, shape (nelems, 24, 24), or None
            Element tangents (their closure rows give ``B_s``); computed on
            the interface elements when not given.

        Returns
        -------
        dict
            ``res`` (npoints, 12 or 24) nodal residual on ``pair_dofs``;
            ``pair`` (npoints, 24, 24) or (npoints, 12, 12) force stiffness on
            ``pair_dofs``; ``pair_const`` (npoints, 12 or 24) residual
            constants of the linear step; ``geo`` and ``const_elem``: lists of
            (element indices, (k, 12, 12) tangents / (k, 12) constants) on the
            element dofs; ``mu``: list of (element indices, (k, 6)) end-force
            corrections ``lambda = lambda' + mu``.
        """
        gap, d, kA, kB = self.gaps(comp, state)
        t_law, dt_law = self.law.traction(gap, self.history)
        w = self.weight[:, None]
        if self.local:
            RA = kA["Rx"]
            t = np.einsum("nij,nj->ni", RA, t_law)
            Kt = RA @ dt_law @ np.swapaxes(RA, 1, 2)
        else:
            t, Kt = t_law, dt_law
        fA = w * t
        D = self.weight[:, None, None] * Kt
        PtA, resA, uA, KgA, cA, muA, X0sA, PsA = self._side(comp, state, kA, self.group_a, fA, X, J)
        out: dict[str, Any] = {"geo": [(uA, KgA)], "const_elem": [(uA, cA)], "mu": [(uA, muA)]}
        cpA = -np.einsum("nij,nj->ni", PsA, X0sA)  # constant part of dpA
        PtAT = np.swapaxes(PtA, 1, 2)
        if self.foundation:
            # Delta = p0 - pA: r_A = -PtA^T w t, d r_A = PtA^T D dpA
            K = PtAT @ D @ PtA
            const = np.einsum("nki,nkj,nj->ni", PtA, D, cpA)
            res = resA
        else:
            fB = -fA
            PtB, resB, uB, KgB, cB, muB, X0sB, PsB = self._side(
                comp, state, kB, self.group_b, fB, X, J)
            out["geo"].append((uB, KgB))
            out["const_elem"].append((uB, cB))
            out["mu"].append((uB, muB))
            cpB = -np.einsum("nij,nj->ni", PsB, X0sB)
            PtBT = np.swapaxes(PtB, 1, 2)
            # r_A = -PtA^T w t, r_B = +PtB^T w t, dDelta = dpB - dpA
            K = np.zeros((self.npoints, 24, 24))
            K[:, :12, :12] = PtAT @ D @ PtA
            K[:, :12, 12:] = -PtAT @ D @ PtB
            K[:, 12:, :12] = -np.swapaxes(PtB, 1, 2) @ D @ PtA
            K[:, 12:, 12:] = PtBT @ D @ PtB
            dd = cpB - cpA
            const = np.concatenate([-np.einsum("nki,nkj,nj->ni", PtA, D, dd),
                                    np.einsum("nki,nkj,nj->ni", PtB, D, dd)], axis=1)
            res = np.concatenate([resA, resB], axis=1)
        if self.local:
            # rotation of the frame of A: d(w t) = D dd + Cth dtheta_A
            x = kA["x"]
            m = self.npoints
            S = np.zeros((m, 3, 24))
            S[:, :, 3:6] = np.eye(3)
            S[:, :, 15:18] = x[:, None, None] * kA["RaT_x"]
            Ss = S[:, :, 12:18]
            St = S[:, :, :12] - Ss @ X[self.elem_a, 0:6, :12]
            cth = -np.einsum("nij,nj->ni", Ss, X0sA)
            Cth = D @ skew_b(d) - w[:, :, None] * skew_b(t)
            K[:, :12, :12] -= PtAT @ Cth @ St
            const[:, :12] -= np.einsum("nki,nkj,nj->ni", PtA, Cth, cth)
            if not self.foundation:
                K[:, 12:, :12] += PtBT @ Cth @ St
                const[:, 12:] += np.einsum("nki,nkj,nj->ni", PtB, Cth, cth)
        out["pair"] = K
        out["res"] = res
        out["pair_const"] = const
        return out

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

