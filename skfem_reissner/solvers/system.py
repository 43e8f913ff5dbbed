"""The discrete system of a model (:class:`DiscreteSystem`): the arrays the
Newton loop works on, and the mechanism check."""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .. import _jit, _parallel
from ..beam import element as element_kernels
from ..linalg import band as band_kernels
from ..linalg.assembly import Assembler
from ..math import kernels as math_kernels
from ..math import rotations as rot
from ..model import DOF_NAMES, Model
from . import passes
from .iteration import _FusedIteration, _state_arrays
from .state import State

__all__ = ["MechanismError"]

_GAUSS = {n: np.polynomial.legendre.leggauss(n) for n in range(1, 9)}


class MechanismError(RuntimeError):
    """The supports leave rigid-body modes free."""


#: Gauss points per element of a distributed load: its virtual work along the
#: element's arc (a smooth function of the position along it) is integrated
#: to O((L |Omega|)^4) relative, far below the element's own O(h^2) error.
DISTRIBUTED_LOAD_POINTS = 2


class DiscreteSystem:
    """The discrete system of a model: the arrays the Newton loop works on.

    :func:`~skfem_reissner.solve`, :func:`~skfem_reissner.solve_path`, the error
    estimates and the conformance checks build one per model. It lays out, once,
    what every iteration reads: the element data of all beams for the compiled
    element kernel, the element dofs ``edofs`` ``(nelems, 12)`` (six per node:
    position, then rotation increment, global basis), the supports as the mask
    of free dofs ``free``, the loads, the interfaces compiled for this model
    (``interfaces``) and the assembler of the condensed six-per-node system
    (``assembler``). Its methods evaluate the equations at a :class:`State`
    without solving: :meth:`element_system` (the element residuals and
    condensed blocks), :meth:`load_vector`, :meth:`nodal_residual`.

    Arrays are component first, as in :class:`State`: vectors ``(3, n)``,
    quaternions ``(4, nnodes)``; the element kernel's outputs are element
    first (``(nelems, 24)`` residuals, ``(nelems, 12, 12)`` blocks).

    Parameters
    ----------
    model : Model
        Beams, supports, loads and interfaces.

    Examples
    --------
    A clamped cantilever of four elements: 5 nodes, 30 dofs, 24 free; its
    unloaded initial state is in equilibrium.

    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1e4, 1e4, 1e4, 1.0, 1.0, 1.0))
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> system = sr.DiscreteSystem(model)
    >>> system.edofs.shape, int(system.free.sum())
    ((4, 12), 24)
    >>> g = system.element_system(system.initial, 0.0)[0]
    >>> float(np.abs(system.nodal_residual(g, system.load_vector(0.0, system.initial))).max())
    0.0
    """

    def __init__(self, model: Model) -> None:
        self.model = model
        beams = model.beams
        self.edofs = model.element_dofs()
        nodes = self.edofs[:, ::6] // 6
        self.ea, self.eb = np.ascontiguousarray(nodes[:, 0]), np.ascontiguousarray(nodes[:, 1])
        from ..beam.geometry import ElementGeometry

        self.geometry = ElementGeometry(
            np.concatenate([b.geometry.length for b in beams]),
            np.concatenate([b.geometry.curvature for b in beams]),
            np.concatenate([b.geometry.chord_offset for b in beams]),
            np.concatenate([b.geometry.strain_is_global() for b in beams]),
        )
        self.C_N = np.concatenate(
            [np.broadcast_to(b.section.C_N, (b.nelems, 3, 3)) for b in beams]
        )
        self.C_M = np.concatenate(
            [np.broadcast_to(b.section.C_M, (b.nelems, 3, 3)) for b in beams]
        )
        Lg = self.geometry.length
        self.compliance = 1e-8 * Lg[:, None] / np.stack(
            [np.linalg.norm(self.C_N, axis=(1, 2)), np.linalg.norm(self.C_M, axis=(1, 2))],
            axis=1,
        )
        p0 = np.concatenate([b.mesh.p for b in beams], axis=1).astype(float)
        q0 = np.concatenate([b.frames for b in beams], axis=1)
        ne = model.nelems
        self.initial = State(p0, q0, *(np.zeros((3, ne)) for _ in range(4)))
        self.size = float(np.max(np.ptp(p0, axis=1))) or float(self.geometry.length.sum())
        nd = model.ndofs
        # supports
        free = np.ones(nd, dtype=bool)
        self.disp_dofs: list[tuple[int, float]] = []  # (dof, value at lambda 1)
        self.rot_nodes: list[tuple[int, np.ndarray]] = []
        for sup in model.supports:
            g = model.global_node(sup.beam, sup.node)
            for c in sup.components:
                free[6 * g + c] = False
            if sup.displacement is not None:
                for i in range(3):
                    if np.isfinite(sup.displacement[i]):
                        self.disp_dofs.append((6 * g + i, sup.displacement[i]))
            if sup.rotation is not None:
                self.rot_nodes.append((g, sup.rotation))
        self.free = free
        # point loads
        self.F_dead = np.zeros(nd)
        fol = []
        for ld in model.point_loads:
            g = model.global_node(ld.beam, ld.node)
            if ld.follower:
                fol.append((g, rot.rotate_inverse(q0[:, g], ld.force)))
            else:
                self.F_dead[6 * g : 6 * g + 3] += ld.force
            self.F_dead[6 * g + 3 : 6 * g + 6] += ld.moment
        self.follower_nodes = np.array([f[0] for f in fol], dtype=np.int64)
        self.follower_material = (
            np.array([f[1] for f in fol]) if fol else np.zeros((0, 3))
        )
        # distributed loads -> quadrature points
        pts_e, pts_xi, pts_w, pts_f, pts_m = [], [], [], [], []
        xg, wg = _GAUSS[DISTRIBUTED_LOAD_POINTS]
        for dl in model.distributed_loads:
            ge = model.element_slice(dl.beam).start + dl.elements
            Le = self.geometry.length[ge]
            for x, w in zip(xg, wg):
                pts_e.append(ge)
                pts_xi.append(np.full(ge.size, 0.5 * (x + 1.0)))
                pts_w.append(0.5 * w * Le)
                pts_f.append(np.broadcast_to(dl.force, (ge.size, 3)))
                pts_m.append(np.broadcast_to(dl.moment, (ge.size, 3)))
        if pts_e:
            # the points sorted by element (stable): those of element e are
            # dl_ptr[e]:dl_ptr[e + 1], as the compiled kernel reads them
            order = np.argsort(np.concatenate(pts_e), kind="stable")
            self.dl_elem = np.concatenate(pts_e)[order]
            self.dl_xi = np.concatenate(pts_xi)[order]
            w = np.concatenate(pts_w)[order, None]
            self.dl_force = np.concatenate(pts_f)[order] * w
            self.dl_moment = np.concatenate(pts_m)[order] * w
        else:
            self.dl_elem = np.zeros(0, dtype=np.int64)
            self.dl_xi = np.zeros(0)
            self.dl_force = np.zeros((0, 3))
            self.dl_moment = np.zeros((0, 3))
        self.dl_ptr = np.searchsorted(self.dl_elem, np.arange(ne + 1)).astype(np.int64)
        self.dl_force_scale = (
            float(np.abs(self.dl_force).max()) if self.dl_elem.size else 0.0
        )
        self.dl_moment_scale = (
            float(np.abs(self.dl_moment).max()) if self.dl_elem.size else 0.0
        )
        groups = [self.edofs]
        self.follower_dofs = 6 * self.follower_nodes[:, None] + np.arange(6)
        if self.follower_nodes.size:
            groups.append(self.follower_dofs)
        from ..interface.interfaces import CompiledInterface

        self.interfaces = [CompiledInterface(spec, self) for spec in model.interfaces]
        groups += [itf.pair_dofs for itf in self.interfaces]
        # scikit-fem forms as loads (Model.load): dead ones join F_dead, the
        # configuration-dependent ones are assembled per iteration, their
        # element matrices a group of their own after the interfaces
        from ..beam.form_loads import CompiledFormLoad

        self.form_loads = []
        for ld in getattr(model, "form_loads", []):
            fl = CompiledFormLoad(ld, model._label(ld.beam), model.node_slice(ld.beam).start,
                                  self.initial)
            if fl.follows:
                self.form_loads.append(fl)
                groups.append(fl.dofs)
            else:
                self.F_dead[fl.rows] += fl.vector()
        self.assembler = Assembler(groups, nd, free)

    def interface_terms(self, state: State, X: np.ndarray, J: np.ndarray, K: np.ndarray,
                        R: np.ndarray):
        """Add the interfaces to a Newton step, in place on ``K`` and ``R``.

        Returns the list of (dofs, matrices) groups for the assembler (the
        element group first), the right-hand-side constants (ndofs,) and the
        end-force corrections ``mu`` (nelems, 6) of the interface elements.
        """
        nd = self.model.ndofs
        groups = [(self.edofs, K)]
        const = np.zeros(nd)
        mu = np.zeros((self.model.nelems, 6)) if self.interfaces else None
        for itf in self.interfaces:
            out = itf.contribute(self, state, X, J, K)
            band_kernels.add_at_two(R, const, itf.pair_dofs, out["res"], out["pair_const"])
            for el, kg in out["geo"]:
                K[el] += kg  # unique elements
            for _, c in out["const_elem"]:  # on the interface's own elements
                band_kernels.add_at(const, itf.unique_dofs, c, check=False)
            for el, m in out["mu"]:  # rows el of mu, as one compiled pass
                band_kernels.add_at(mu.reshape(-1), el[:, None] * 6 + np.arange(6), m,
                                    check=False)
            groups.append((itf.pair_dofs, out["pair"]))
        return groups, const, mu

    def load_vector(self, lam: float, state: State, rate: bool = False) -> np.ndarray:
        """Nodal loads at a state; with ``rate`` their derivative by the load factor
        (at ``lam = 1``: the loads that do not scale with it left out)."""
        F = lam * self.F_dead
        if self.follower_nodes.size:
            Fg = rot.rotate(state.quaternions[:, self.follower_nodes], self.follower_material.T)
            for i, g in enumerate(self.follower_nodes):
                F[6 * g : 6 * g + 3] += lam * Fg[:, i]
        for fl in self.form_loads:
            if fl.load.scaled:
                F[fl.rows] += lam * fl.vector(state)
            elif not rate:
                F[fl.rows] += fl.vector(state)
        return F

    def form_load_groups(self, state: State, lam: float) -> list:
        """(dofs, matrices) of the configuration-dependent form loads: the tangent
        of minus the load, (nelems, 12, 12) per load."""
        return [(fl.dofs, -(lam if fl.load.scaled else 1.0) * fl.matrices(state))
                for fl in self.form_loads]

    def targets(self, lam: float, state: State, lam_state: float | None = None) -> np.ndarray:
        """Prescribed increments that bring supported dofs to their targets.

        A prescribed rotation vector ``theta`` is a path: at load factor
        ``lam`` the node's rotation is ``exp(lam theta)`` applied to its
        initial frame, continued through pi, 2 pi, ... With ``lam_state``,
        the load factor at which ``state`` is on that path, the increment is
        ``(lam - lam_state) theta`` (whatever its size) plus the shortest
        correction to the target; without it, the shortest rotation to the
        target (the corrector iterations, where the node is already there).
        """
        d = np.zeros(self.model.ndofs)
        p0 = self.initial.positions
        for dof, val in self.disp_dofs:
            node, c = divmod(dof, 6)
            d[dof] = p0[c, node] + lam * val - state.positions[c, node]
        for node, rv in self.rot_nodes:
            q = state.quaternions[:, node]
            if not rv.any():  # a held rotation: the target is the initial frame
                dq = rot.multiply(self.initial.quaternions[:, node], rot.conjugate(q))
                d[6 * node + 3 : 6 * node + 6] = rot.to_rotation_vector(dq, shortest=True)
                continue
            qt = rot.multiply(rot.from_rotation_vector(lam * rv), self.initial.quaternions[:, node])
            step = np.zeros(3)
            if lam_state is not None and lam != lam_state:
                step = (lam - lam_state) * rv
                q = rot.multiply(rot.from_rotation_vector(step), q)
            dq = rot.multiply(qt, rot.conjugate(q))
            d[6 * node + 3 : 6 * node + 6] = step + rot.to_rotation_vector(dq, shortest=True)
        return d

    @cached_property
    def beams_only(self) -> bool:
        """No interfaces, follower loads or configuration-dependent form loads: the
        tangent is the element group alone and the loads are ``lam * F_dead``."""
        return not (self.interfaces or self.follower_nodes.size or self.form_loads)

    @cached_property
    def shortest_element(self) -> float:
        """Length of the shortest element."""
        return float(self.geometry.length.min())

    @cached_property
    def _test_scales(self) -> tuple[float, float, float]:
        """``(dl_force_scale, dl_moment_scale, size)`` as ``passes._residual_test`` takes them."""
        return (float(self.dl_force_scale), float(self.dl_moment_scale), float(self.size))

    @cached_property
    def coordinate_scale(self) -> float:
        """Largest absolute coordinate of the initial nodes (sets the round-off of positions)."""
        return max(float(np.abs(self.initial.positions).max(initial=0.0)), self.size)

    def describe_residual(self, kind: str, index: int, ratio: float) -> str:
        """Words for the largest residual: where it is and how far off.

        ``kind`` is ``"force"`` / ``"moment"`` (nodal rows, ``index`` into the
        (nnodes, 3) components) or an element row kind (``index`` into the
        (nelems, 3) components).
        """
        if index < 0:
            return ""
        item, c = divmod(index, 3)
        model = self.model
        for beam in model.beams:
            sl = model.node_slice(beam) if kind in ("force", "moment") else \
                model.element_slice(beam)
            if sl.start <= item < sl.stop:
                break
        else:  # pragma: no cover - index always inside the model
            return ""
        if kind in ("force", "moment"):
            name = DOF_NAMES[c + (3 if kind == "moment" else 0)]
            where = f"{beam.label()} node {item - sl.start} ({name})"
        else:
            where = f"{beam.label()} element {item - sl.start} (component {c + 1})"
        return f"{kind} residual at {where}, {ratio:.3g} times its tolerance"

    def conditioning_hint(self) -> str:
        """A hint when the section stiffnesses span more than double precision resolves.

        The element matrix holds ``EA/L, GA/L`` next to ``EI/L^3, GJ/L^3``
        (``L`` the element length): their ratio over all components and
        beams bounds what a solve can resolve (about 1e12 in double
        precision for a result good to 1e-4).
        """
        worst = (1.0, None, "")
        for beam in self.model.beams:
            L = float(beam.geometry.length.min())
            ev_n = np.linalg.eigvalsh(beam.section.C_N) * L * L
            ev_m = np.linalg.eigvalsh(beam.section.C_M)
            ev = np.concatenate([ev_n, ev_m])
            if ev.min() <= 0:
                continue
            ratio = float(ev.max() / ev.min())
            big_n, small_n = ev_n.max() >= ev_m.max(), ev_n.min() <= ev_m.min()
            if big_n and not small_n:
                advice = ("refine the mesh (EA L^2 / EI falls with the square of the element "
                          "length L) or check the units of the section")
            elif small_n and not big_n:
                advice = ("use longer elements (EA L^2 / EI grows with the square of the "
                          "element length L) or check the units of the section")
            else:
                advice = "check the section: its own stiffnesses span this range"
            if ratio > worst[0]:
                worst = (ratio, beam, advice)
        ratio, beam, advice = worst
        if beam is None or ratio < 1e10:
            return ""
        return (f"; the section stiffnesses of {beam.label()} span {ratio:.1e} in units of the "
                f"element length (EA L^2, GA L^2, EI, GJ), near what double precision "
                f"resolves: {advice}")

    def target_rates(self) -> np.ndarray:
        """Derivative of the prescribed increments with respect to the load factor."""
        d = np.zeros(self.model.ndofs)
        for dof, val in self.disp_dofs:
            d[dof] = val
        for node, rv in self.rot_nodes:
            d[6 * node + 3 : 6 * node + 6] = rv
        return d

    def load_rate(self, state: State) -> np.ndarray:
        """Derivative of the nodal loads with respect to the load factor."""
        return self.load_vector(1.0, state, rate=True)

    # --- compiled element kernel (beam.element) -------------------------------
    @cached_property
    def _kernel_arrays(self) -> dict:
        """What the element kernel and the compiled glue of the Newton iteration take
        that does not change between iterations (checked and laid out once), and
        the buffers they write into."""
        n = self.model.nelems
        geom = self.geometry
        v3 = (n, 3)
        from ..beam.geometry import LOCK_BAND

        def c(a, shape=None, dtype=float):
            # writable C-ordered copies: one compiled version of each kernel (numba
            # types read-only arrays, such as broadcast views, apart)
            a = np.asarray(a, dtype=dtype)
            return np.array(a if shape is None else np.broadcast_to(a, shape), order="C")

        return {
            "static": (c(geom.length), c(geom.curvature, v3), c(geom.chord_offset, v3),
                       c(self.C_N), c(self.C_M)),
            "compliance": c(self.compliance, (n, 2)),
            "tables": (math_kernels._COEF, math_kernels._XS, element_kernels._band()),
            "global": c(geom.strain_is_global(), dtype=np.bool_),
            "loads": (c(self.dl_ptr, dtype=np.int64), c(self.dl_xi), c(self.dl_force),
                      c(self.dl_moment)),
            "lock_band": float(LOCK_BAND),
            # element-first inputs of the kernel: ends (r_a, q_a, r_b, q_b), the
            # element unknowns (Gamma, kappa, N, M) and the locked elements
            "ends": (np.empty(v3), np.empty((n, 4)), np.empty(v3), np.empty((n, 4)),
                     np.empty(v3), np.empty(v3), np.empty(v3), np.empty(v3),
                     np.empty(n, dtype=np.bool_)),
            "out": {},  # (g, K, f, X[, f_rate, Z]) by ``rate``
            "no_rate": np.empty((1, 12)),
            "no_rates": np.zeros((0, 12)),  # of the update, without a load-factor step
            "norms": (np.empty(14), np.empty(6, dtype=np.int64)),
            "parts": np.empty(6),  # the scaled residuals of passes._residual_test
            "dofs": c(self.edofs, dtype=np.int64),
            "free": c(self.free, dtype=np.bool_),
        }

    def _kernel_outputs(self, rate: bool) -> tuple:
        """The element kernel's output arrays ``(g, K, f, X[, f_rate, Z])``, made once."""
        out = self._kernel_arrays["out"]
        bufs = out.get(rate)
        if bufs is None:
            n = self.model.nelems
            bufs = (np.empty((n, 24)), np.empty((n, 12, 12)), np.empty((n, 12)),
                    np.empty((n, 12, 13)))
            if rate:
                bufs += (np.empty((n, 12)), np.empty((n, 12)))
            out[rate] = bufs
        return bufs

    @cached_property
    def _fused(self) -> _FusedIteration | None:
        """The Newton iteration's compiled passes back to back (:class:`_FusedIteration`) when
        the model allows it: beams alone (dead loads, distributed ones included),
        no prescribed displacements or rotations, fewer than 256 elements (the
        serial element loop) and a planned band sweep; else None."""
        if not (self.beams_only and not self.disp_dofs and not self.rot_nodes
                and 0 < self.model.nelems < 256 and self.assembler.banded):
            return None
        fused = _FusedIteration(self)
        return fused if fused.plan is not None else None

    def element_system(self, state: State, lam: float, rate: bool = False):
        """Residual and condensed element system ``(g, K, f, X)`` at a state.

        One fused compiled pass (the loop of :func:`skfem_reissner.beam.element.element_system`),
        the distributed loads included, on arrays laid out once per model
        (:attr:`_kernel_arrays`); the state's end values and the locked
        elements (:func:`~skfem_reissner.beam.geometry.closure_rank_loss`) are
        gathered by one compiled pass. With ``rate`` also the condensed
        load-factor derivatives ``(f_rate, Z)``: the nodal rows ``dg_x/dlam -
        J_xy J_yy^-1 dg_y/dlam`` and ``J_yy^-1 dg_y/dlam``.

        The arrays returned are the same on every call with the same
        ``rate``: callers use a linearisation before they ask for the next one.
        """
        ka = self._kernel_arrays
        n = self.model.nelems
        ends = ka["ends"]
        L, K0 = ka["static"][0], ka["static"][1]
        passes._gather_ends(*_state_arrays(state), self.ea, self.eb, L, K0,
                                  ka["lock_band"], *ends)
        rate = bool(rate)
        bufs = self._kernel_outputs(rate)
        fr, Z = bufs[4:] if rate else (ka["no_rate"], ka["no_rate"])
        head = (*ka["static"], *ends[:8], ends[8], ka["compliance"])
        tail = (*bufs[:4], *ka["tables"], ka["global"], *ka["loads"], float(lam), rate, fr, Z)
        nthreads = _jit.numba.get_num_threads() if n >= 256 else 1
        try:
            if nthreads > 1:  # chunks on the package's threads, as skfem_reissner.beam.element.element_system
                _parallel.run_chunks(element_kernels._element_loop, n, nthreads, *head, *tail)
            else:
                element_kernels._element_loop(*head, *tail, 0, n)
        except ZeroDivisionError as err:
            # a zero pivot (the dense solve of a locked element) or a half-turn
            # closure mismatch: reported like numpy.linalg.solve of the reference
            raise np.linalg.LinAlgError(f"singular element equations ({err})") from err
        return bufs
    # --- end compiled element kernel ----------------------------------------

    def nodal_residual(self, g: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Nodal residual: the element rows summed at their dofs minus the loads, (ndofs,)."""
        R = np.negative(F)
        passes._scatter_rows(R, self._kernel_arrays["dofs"], g, g, False)
        return R

    def follower_tangent(self, state: State, lam: float) -> np.ndarray:
        """Tangent of minus the follower forces, (nfollower, 6, 6)."""
        from ..beam.geometry import skew_b

        Fg = rot.rotate(state.quaternions[:, self.follower_nodes], self.follower_material.T).T
        K = np.zeros((self.follower_nodes.size, 6, 6))
        K[:, 0:3, 3:6] = lam * skew_b(Fg)
        return K


def _rigid_modes(model: Model, comp: DiscreteSystem):
    """Rigid-body modes of the beams and what holds them, for the mechanism check.

    The unknowns are a translation ``t`` and a rotation ``w`` (scaled by the
    model size, about the centre of the nodes) of every beam, ``6 nbeams``
    values. Returns ``(C, Q, centre, size)``: ``C`` the rows of the
    supported dofs (hard constraints, one row per held dof) and ``Q`` the
    stiffness of the interfaces and foundations against these motions at the
    initial state (``sum w_p A_p^T K_p A_p`` over the interface points with
    ``A_p`` the motion of the paired points and ``K_p`` the law's tangent).
    Points on one straight line (a foundation at the centroid line, or at a
    constant offset, of a straight beam) do not resist the rotation about
    that line; points off it do (e.g. a foundation on a curved beam, or two
    foundations at different offsets). Bonded beams move together only as
    far as their interfaces hold them.
    """
    nb = len(model.beams)
    p = comp.initial.positions
    centre = p.mean(axis=1)
    size = comp.size
    node_beam = np.repeat(np.arange(nb), [b.nnodes for b in model.beams])
    fixed = np.flatnonzero(~comp.free)
    nodes, comps = fixed // 6, fixed % 6
    C = np.zeros((fixed.size, 6 * nb))
    rows = np.arange(fixed.size)
    cols = 6 * node_beam[nodes]
    tr = comps < 3
    C[rows[tr], cols[tr] + comps[tr]] = 1.0
    # translation of a node under the scaled rotation w: w x r, r = (x - centre) / size
    r = (p[:, nodes[tr]].T - centre) / size
    minus_skew = np.zeros((r.shape[0], 3, 3))
    minus_skew[:, 0, 1], minus_skew[:, 0, 2] = r[:, 2], -r[:, 1]
    minus_skew[:, 1, 0], minus_skew[:, 1, 2] = -r[:, 2], r[:, 0]
    minus_skew[:, 2, 0], minus_skew[:, 2, 1] = r[:, 1], -r[:, 0]
    ct = comps[tr]
    for k in range(3):
        C[rows[tr], cols[tr] + 3 + k] = minus_skew[np.arange(ct.size), ct, k]
    ro = ~tr
    C[rows[ro], cols[ro] + comps[ro]] = 1.0 / size
    Q = np.zeros((6 * nb, 6 * nb))
    index = {id(b): i for i, b in enumerate(model.beams)}

    def motion(points):
        """(m, 3, 6): displacement of the points per unit (t, scaled w)."""
        rp = (points - centre) / size
        A = np.zeros((points.shape[0], 3, 6))
        A[:, :, :3] = np.eye(3)
        A[:, 0, 4], A[:, 0, 5] = rp[:, 2], -rp[:, 1]
        A[:, 1, 3], A[:, 1, 5] = -rp[:, 2], rp[:, 0]
        A[:, 2, 3], A[:, 2, 4] = rp[:, 1], -rp[:, 0]
        return A

    for itf in comp.interfaces:
        m = itf.npoints
        try:
            _, K = itf.law.traction(np.zeros((m, 3)), itf.history)
            K = np.asarray(K, dtype=float).reshape(m, 3, 3)
            if not np.all(np.isfinite(K)):
                raise ValueError
        except Exception:  # noqa: BLE001 - a law that cannot say counts as holding everything
            K = np.broadcast_to(np.eye(3), (m, 3, 3))
        if itf.local:
            R0 = itf.R0_a
            K = R0 @ K @ np.swapaxes(R0, 1, 2)
        K = 0.5 * (K + np.swapaxes(K, 1, 2)) * itf.weight[:, None, None]
        a = index[id(itf.spec.beam_a)]
        A = -motion(itf.p0_a)
        sl = [slice(6 * a, 6 * a + 6)]
        if not itf.foundation:
            b = index[id(itf.spec.beam_b)]
            A = np.concatenate([A, motion(itf.p0_b)], axis=2)
            sl.append(slice(6 * b, 6 * b + 6))
        Qi = np.einsum("nia,nij,njb->ab", A, K, A)
        cols_i = np.concatenate([np.arange(s.start, s.stop) for s in sl])
        Q[np.ix_(cols_i, cols_i)] += Qi
    # form loads that act in full at every load factor (a user's foundation): the
    # symmetric part of minus their derivative at the initial state, on the beam's
    # rigid motions (positions t + w x r, rotations w / size)
    for fl in comp.form_loads:
        if fl.load.scaled:
            continue
        K = -fl.matrices(comp.initial)
        K = 0.5 * (K + np.swapaxes(K, 1, 2))
        nodes = fl.dofs[:, ::6] // 6  # (nelems, 2) global nodes
        A = np.zeros(nodes.shape + (6, 6))
        A[:, :, :3, :] = motion(p[:, nodes.ravel()].T).reshape(nodes.shape + (3, 6))
        A[:, :, 3:, 3:] = np.eye(3) / size
        A = A.reshape(nodes.shape[0], 12, 6)
        b = index[id(fl.load.beam)]
        Q[6 * b:6 * b + 6, 6 * b:6 * b + 6] += np.einsum("nia,nij,njb->ab", A, K, A)
    return C, Q, centre, size


def _describe_mode(t: np.ndarray, w: np.ndarray) -> str:
    """A rigid mode ``u(x) = t + w x x`` in words."""
    def show(v):
        return (np.round(v, 6) + 0.0).tolist()  # + 0.0: no -0.0

    if np.linalg.norm(w) > 1e-9 * max(1.0, np.linalg.norm(t)):
        axis = w / np.linalg.norm(w)
        point = np.cross(w, t) / np.dot(w, w)
        return f"rotation about axis {show(axis)} through {show(point)}"
    return f"translation along {show(t / np.linalg.norm(t))}"


def _mechanism_message(model: Model, comp: DiscreteSystem) -> str:
    """Name the rigid-body modes that the supports and interfaces leave free.

    A mode is free if no support holds it and the interfaces and foundations
    put no stiffness against it at the initial state (relative to their
    largest stiffness, ``1e-12``). Cheap: the system has six unknowns per
    beam.
    """
    import scipy.linalg as sla

    # a node with all six dofs held holds every rigid mode of its beam (its
    # translation rows fix t + w x r, its rotation rows w): with one on every
    # beam, nothing is free, whatever the interfaces
    held = ~comp.free.reshape(-1, 6).any(axis=1)
    if all(held[model.node_slice(b)].any() for b in model.beams):
        return ""
    C, Q, centre, size = _rigid_modes(model, comp)
    n = Q.shape[0]
    N = sla.null_space(C) if C.size else np.eye(n)
    if N.shape[1] == 0:
        return ""
    q_ref = float(np.linalg.eigvalsh(Q).max()) if np.any(Q) else 0.0
    lam, U = np.linalg.eigh(N.T @ Q @ N)
    M = N @ U[:, lam <= 1e-12 * q_ref] if q_ref > 0.0 else N
    f = M.shape[1]
    if f == 0:
        return ""
    # align the basis with the coordinate axes where possible
    _, _, piv = sla.qr(M.T, pivoting=True)
    M = M @ np.linalg.inv(M[piv[:f]])
    def label(i: int) -> str:
        return model.beams[i].name or f"beam {i}"

    names = []
    for k in range(f):
        v = M[:, k].reshape(-1, 6)
        scale = np.abs(v).max()
        moving = [i for i in range(v.shape[0]) if np.abs(v[i]).max() > 1e-9 * scale]
        parts = []
        for i in moving:
            t, w = v[i, :3], v[i, 3:] / size
            parts.append((t - np.cross(w, centre), w))
        if all(np.allclose(np.r_[t, w * size], np.r_[parts[0][0], parts[0][1] * size],
                           atol=1e-9 * scale) for t, w in parts):
            names.append(" + ".join(label(i) for i in moving) + ": "
                         + _describe_mode(*parts[0]))
        else:
            names.append(", ".join(f"{label(i)}: {_describe_mode(t, w)}"
                                   for i, (t, w) in zip(moving, parts)))
    held = "the supports" + (" and interfaces" if model.interfaces else "")
    return f"{held} leave free rigid-body modes: " + "; ".join(names)
