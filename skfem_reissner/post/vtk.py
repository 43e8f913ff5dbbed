"""Output of results for ParaView: VTK unstructured grids (``.vtu``) and series (``.pvd``).

The functions here build :class:`meshio.Mesh` objects of one converged step
(meshio is imported inside the functions); :class:`VtkSeries` writes the
steps of a run one at a time as ``.vtu`` files with one ``.pvd`` collection
per kind of mesh, and :func:`write_vtu` writes a whole run with it, so that
ParaView opens each series at once.

Kinds of mesh
-------------
* :func:`centerline_mesh`: the centroid line of a layer, with the nodal
  displacements and frames and the element strains and resultants.
* :func:`solid_mesh`: the layer as a solid, its cross-section swept along the
  axis with the exact constant-curvature kinematics of each element.
* :func:`interface_mesh`: the integration points of an interface with gaps,
  tractions and the state of the bond.

Output convention
-----------------
* **Reference points and displacement.** By default the points of every
  mesh and file are at the *reference* geometry (the initial state, step 0)
  and the point array ``displacement`` is the current position minus the
  reference one, for the centerline, every vertex of the solid and the
  interface points (and their partners on a ribbon). ParaView's filter
  "Warp By Vector" on ``displacement`` with scale factor 1 shows exactly the
  deformed shape; any other factor scales the motion. With
  ``deformed=True`` the points are at the deformed positions instead (and
  ``displacement`` is still written: do not warp such a file).
* **FieldData.** Every ``.vtu`` carries ``step`` (the stored step index,
  integer) and ``load_factor``, plus any scalars passed as ``field_data``
  (the shear test adds ``imposed_displacement`` and ``force``). In ParaView
  they show in the "Information" panel and in "Spreadsheet View" under
  "Field Data"; "Plot Data Over Time" plots them along the series.
* **Names.** Files are named after the model: layers by ``beam.name``
  (``beam{i}`` without a name), interfaces by the name given to
  ``Model.interface`` / ``Model.foundation`` (``interface{i}`` without a
  name), made file-safe; a name that would collide with another one (or
  with a collection ``centerline`` / ``solid``), also ignoring case, gets
  its index as a suffix (``_{i}``).
* **Timesteps.** The timestep of a ``.pvd`` entry is a path parameter that
  strictly increases: by default the step index. The load factor is data
  (``load_factor`` above), since along a path past a limit point (a
  snap-back) or on unloading it goes down. A ``.pvd`` never lists
  non-increasing timesteps: a time sequence that does not increase is
  refused with a ValueError that names the steps.

Files
-----
The ``.vtu`` files are VTK XML unstructured grids with raw binary appended
data (little endian, 64-bit headers, uncompressed), written by this module
(not by meshio: writing costs about as much as copying the arrays). Each
file is written under a temporary name in the same folder and then renamed
(:func:`os.replace`), and the ``.pvd`` collections likewise, after the files
they list: a run interrupted at any moment (Ctrl-C, a kill, an error) leaves
complete ``.vtu`` files and ``.pvd`` collections that list only complete
files. (The files are not forced to the disk one by one, so a power failure
may still lose the latest steps.) A write error (a full disk, a read-only
folder) is raised as an :class:`OSError` whose ``filename`` is the file that
could not be written; the temporary file is removed.

Vectors named ``*_global`` have global components, ``*_material``
components in the material basis ``(G1, G2, G3)`` of the section.
"""

from __future__ import annotations

import bisect
import functools
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any
from xml.sax.saxutils import quoteattr

import numpy as np

from ..math import rotations as rot

if TYPE_CHECKING:  # pragma: no cover
    import meshio

    from ..model import Beam, Model
    from ..solvers.result import Result

__all__ = ["VtkSeries", "centerline_mesh", "interface_mesh", "solid_mesh", "write_vtu"]

_E1 = np.array([1.0, 0.0, 0.0])

#: VTK cell type and number of nodes of each cell kind used here.
_CELL_TYPES = {"vertex": (1, 1), "line": (3, 2), "quad": (9, 4), "hexahedron": (12, 8)}

#: Flags of a new temporary file (mode 0o666 less the umask, like any new file).
_OPEN_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _step_index(result: Result, step: int) -> int:
    """Non-negative index of a stored step."""
    n = len(result.states)
    s = int(step)
    if not -n <= s < n:
        raise IndexError(f"step {step} out of range: the result stores {n} steps")
    return s % n


def _beam_index(model: Model, beam: Beam) -> int:
    for i, b in enumerate(model.beams):
        if b is beam:
            return i
    raise ValueError("beam is not part of the result's model")


def _interface_index(model: Model, index: int) -> int:
    n = len(model.interfaces)
    if not -n <= index < n:
        raise IndexError(f"interface {index} out of range: the model has {n}")
    return int(index) % n


@dataclass
class _Grid:
    """An unstructured grid: points, cell blocks and data (one step)."""

    points: np.ndarray
    cells: list[tuple[str, np.ndarray]]
    point_data: dict[str, np.ndarray]
    cell_data: dict[str, np.ndarray] = field(default_factory=dict)  # over all cells
    field_data: dict[str, np.ndarray] = field(default_factory=dict)
    #: ``(connectivity, offsets, types)`` of the VTK file, if computed before
    vtk_cells: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def to_meshio(self) -> meshio.Mesh:
        import meshio

        sizes = np.cumsum([c.shape[0] for _, c in self.cells])[:-1]
        return meshio.Mesh(
            self.points,
            list(self.cells),
            point_data=dict(self.point_data),
            cell_data={k: np.split(v, sizes) for k, v in self.cell_data.items()},
            field_data=dict(self.field_data),
        )


def _field_values(result: Result, step: int,
                  extra: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
    """FieldData of a step: ``step``, ``load_factor`` and the caller's scalars."""
    out = {
        "step": np.array([step], dtype=np.int64),
        "load_factor": np.array([float(result.load_factors[step])]),
    }
    for key, value in (extra or {}).items():
        if not isinstance(key, str) or not key:
            raise ValueError(f"field_data: names must be non-empty strings, got {key!r}")
        if key in out:
            raise ValueError(f"field_data: {key!r} is written anyway; choose another name")
        a = np.asarray(value)
        if a.dtype == bool or a.dtype.kind not in "iuf" or a.ndim > 1:
            raise ValueError(
                f"field_data: {key!r} must be a number (or a 1-D array of numbers), "
                f"got {value!r}")
        a = a.reshape(-1)
        out[key] = a.astype(np.int64 if a.dtype.kind in "iu" else np.float64)
    return out


def _element_fields(result: Result, beam: Beam, step: int) -> dict[str, np.ndarray]:
    """Element results, each (nelems, 3), plus the element index."""
    er = result.element_results(beam, step)
    out = {k: np.ascontiguousarray(v.T) for k, v in er.items()}
    out["element"] = np.arange(beam.nelems, dtype=np.int64)
    # the local error indicator, where the estimate of this step has been formed
    # (result.error_estimate; never computed here)
    est = result.__dict__.get("_error_estimate")
    if est is not None and est.available and est.step == step % len(result.states):
        out["error_indicator"] = np.ascontiguousarray(est.elements(beam))
    return out


def _ring(n: int) -> np.ndarray:
    """``n`` points on the unit circle, (n, 2), counter-clockwise from G2."""
    ang = 2.0 * np.pi * np.arange(n) / n
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _section_outline(
    beam: Beam, size: float | None, circle_points: int
) -> tuple[np.ndarray, np.ndarray]:
    """Section points (material basis) and the quadrilaterals between them.

    Returns ``(points (P, 3), quads (C, 4))``, the quads counter-clockwise in
    the (G2, G3) plane, so that a quad at one station followed by the same
    quad at the next station (further along G1) is a hexahedron in VTK's
    node order with positive volume.
    """
    shape = beam.section.shape
    kind = None if shape is None else shape.kind
    n = int(circle_points)
    if kind in ("circle", "tube") and n < 3:
        raise ValueError(f"circle_points must be >= 3, got {circle_points}")
    if kind == "tube" and shape.inner_radius > 0.0:
        ring = _ring(n)
        yz = np.concatenate([shape.radius * ring, shape.inner_radius * ring])
        k = np.arange(n)  # outer point k, inner point n + k
        k1 = (k + 1) % n
        quads = np.stack([n + k, k, k1, n + k1], axis=1)
    elif kind in ("circle", "tube"):
        # an even polygon cut into kites (centre, p_k, p_k+1, p_k+2): hexahedra
        # only, so no reader has to agree on the node order of wedges
        n = max(6, n + n % 2)
        yz = np.concatenate([np.zeros((1, 2)), shape.radius * _ring(n)])
        k = np.arange(0, n, 2)
        quads = np.stack([np.zeros(k.size, dtype=np.int64), 1 + k, 1 + (k + 1) % n,
                          1 + (k + 2) % n], axis=1)
    else:
        if kind == "rectangle":
            w, h = shape.width, shape.height
        else:
            side = 0.05 * beam.length if size is None else float(size)
            if not (np.isfinite(side) and side > 0.0):
                raise ValueError(f"size must be a positive number, got {size!r}")
            w = h = side
        yz = 0.5 * np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        quads = np.array([[0, 1, 2, 3]])
    pts = np.concatenate([np.zeros((yz.shape[0], 1)), yz], axis=1)
    return pts, quads.astype(np.int64)


def _rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vectors of quaternions (3, n), angle in [0, 2 pi].

    Where the angle is exactly 2 pi (``q = -1``, the axis undefined) the
    shortest branch (the zero vector) is used.
    """
    phi = rot.to_rotation_vector(q)
    bad = ~np.all(np.isfinite(phi), axis=0)
    if np.any(bad):
        phi[:, bad] = rot.to_rotation_vector(q[:, bad], shortest=True)
    return phi


def _bond_state(law: Any, gap: np.ndarray, history: np.ndarray | None) -> np.ndarray:
    """Bond state per point: history, else ``law.bond_factor``, else 1."""
    m = gap.shape[0]
    if history is not None:
        h = np.asarray(history, dtype=float)
        return h.reshape(m, -1)[:, 0].copy()
    if hasattr(law, "bond_factor"):
        return np.asarray(law.bond_factor(gap, history), dtype=float).reshape(m)
    return np.ones(m)


def _ribbon_quads(spec: Any, arclength: np.ndarray, m: int) -> np.ndarray:
    """Quads ``(a_k, a_k+1, b_k+1, b_k)`` of neighbouring integration points.

    Two points are neighbours if no integration point of layer A lies
    between them, i.e. their positions in the full list of integration
    points of the beam (elements in order, Gauss points in order) follow
    each other.
    """
    beam = spec.beam_a
    L = beam.geometry.length
    xg, _ = np.polynomial.legendre.leggauss(spec.order)
    start = np.concatenate([[0.0], np.cumsum(L)])[:-1]
    full = (start[:, None] + 0.5 * (xg[None, :] + 1.0) * L[:, None]).ravel()
    s = np.asarray(arclength, dtype=float)
    order = np.argsort(s, kind="stable")
    pos = np.clip(np.searchsorted(full, s[order]), 0, full.size - 1)
    left = np.clip(pos - 1, 0, full.size - 1)
    pos = np.where(np.abs(full[left] - s[order]) < np.abs(full[pos] - s[order]), left, pos)
    keep = np.diff(pos) == 1
    i, j = order[:-1][keep], order[1:][keep]
    return np.stack([i, j, m + j, m + i], axis=1).astype(np.int64)


def _station_kinematics(result: Result, beam: Beam, step: int, xi: np.ndarray):
    """Centroid positions and section rotations at the stations of a beam.

    Station order: node 0, then for each element ``e`` its interior stations
    ``xi[1:-1]`` followed by node ``e + 1``. Inside an element the exact
    constant-curvature kinematics (the compiled
    :func:`skfem_reissner.interface.kernels.point_kinematics` at zero
    offset, without its derivatives): ``p(x) = r_a + x R_a T(x Omega)
    (E1 + c + Gamma)`` and ``R(x) = R_a exp(x Omega)``. Returns ``(p (ns,
    3), R (ns, 3, 3))``.
    """
    model = result.model
    s = result.states[step]
    es = model.element_slice(beam)
    ns = model.node_slice(beam)
    t = beam.mesh.t
    ne = beam.nelems
    r = s.positions[:, ns]
    q = s.quaternions[:, ns]
    inner = np.asarray(xi, dtype=float)[1:-1]
    m = inner.size
    nst = 1 + ne * (m + 1)
    p = np.empty((nst, 3))
    R = np.empty((nst, 3, 3))
    node_ids = np.arange(ne + 1) * (m + 1)
    chain = np.concatenate([t[0, :1], t[1]])
    Rn = np.moveaxis(rot.to_matrix(q), -1, 0)  # (nnodes, 3, 3)
    p[node_ids] = r[:, chain].T
    R[node_ids] = Rn[chain]
    if m:
        from ..interface.kernels import point_kinematics
        from ..solvers.state import State

        c = np.ascontiguousarray  # the compiled pass's array layout
        beam_state = State(c(r), c(q), c(s.strains[:, es]), c(s.curvatures[:, es]), None, None)
        elems = np.repeat(np.arange(ne), m)
        kin = point_kinematics(beam.geometry, c(t[0], dtype=np.int64), beam_state, elems,
                               np.tile(inner, ne), np.zeros((elems.size, 3)), jacobian=False)
        ids = (np.arange(ne)[:, None] * (m + 1) + 1 + np.arange(m)[None, :]).ravel()
        p[ids] = kin["p"]
        R[ids] = kin["Rx"]
    return p, R



class _Builder:
    """Grids of the steps of one model, with what does not change cached.

    The reference geometry (step 0) of each layer and interface, the
    connectivity of the solids and the ribbons are computed once, at the
    first step that needs them, for the initial state of the result passed
    (a result with another initial state starts the caches afresh).
    """

    def __init__(self, model: Model, *, segments: int = 4, circle_points: int = 16,
                 size: float | None = None, ribbon: bool = True,
                 deformed: bool = False) -> None:
        segments = int(segments)
        if segments < 1:
            raise ValueError(f"segments must be >= 1, got {segments}")
        self.model = model
        self.segments = segments
        self.circle_points = int(circle_points)
        self.size = size
        self.ribbon = bool(ribbon)
        self.deformed = bool(deformed)
        self._initial: Any = None
        self._solid: dict[int, tuple[np.ndarray, ...]] = {}
        self._interface: dict[int, tuple[Any, ...]] = {}
        self._lines: dict[int, tuple[Any, ...]] = {}  # connectivity only: kept

    def _check(self, result: Result) -> None:
        if result.model is not self.model:
            raise ValueError("the result is not a result of this model")
        if not result.states:
            raise ValueError("the result stores no step")
        if result.states[0] is not self._initial:
            self._initial = result.states[0]
            self._solid.clear()
            self._interface.clear()

    def _points(self, current: np.ndarray, reference: np.ndarray):
        """Points and displacement: reference (or current) points, current - reference."""
        disp = current - reference
        return (current if self.deformed else reference), disp

    def centerline(self, result: Result, ib: int, step: int,
                   fields: dict[str, np.ndarray]) -> _Grid:
        self._check(result)
        beam = self.model.beams[ib]
        ns = self.model.node_slice(beam)
        s, s0 = result.states[step], result.states[0]
        pos = np.ascontiguousarray(s.positions[:, ns].T)
        pos0 = np.ascontiguousarray(s0.positions[:, ns].T)
        q = s.quaternions[:, ns]
        R = rot.to_matrix(q)  # (3, 3, n): column i is G_i
        points, disp = self._points(pos, pos0)
        point_data = {
            "displacement": disp,
            "rotation_vector": _rotation_vector(q).T,
            "rotation_from_initial": _rotation_vector(
                rot.multiply(q, rot.conjugate(s0.quaternions[:, ns]))).T,
            "quaternion": q.T,
            "G1": R[:, 0].T,
            "G2": R[:, 1].T,
            "G3": R[:, 2].T,
        }
        lines = self._lines.get(ib)
        if lines is None:
            cells = [("line", np.ascontiguousarray(beam.mesh.t.T, dtype=np.int64))]
            lines = self._lines[ib] = (cells, _vtk_cells(cells))
        return _Grid(points, list(lines[0]), point_data, dict(fields), vtk_cells=lines[1])

    def _solid_reference(self, result: Result, ib: int) -> tuple[np.ndarray, ...]:
        cached = self._solid.get(ib)
        if cached is not None:
            return cached
        beam = self.model.beams[ib]
        sec_pts, sec_cells = _section_outline(beam, self.size, self.circle_points)
        npts = sec_pts.shape[0]
        seg = self.segments
        xi = np.linspace(0.0, 1.0, seg + 1)
        p0, R0 = _station_kinematics(result, beam, 0, xi)
        points0 = (p0[:, None, :] + np.einsum("sij,kj->ski", R0, sec_pts)).reshape(-1, 3)
        ne = beam.nelems
        # station index of slice j of element e: e * segments + j (and + 1)
        first = (np.arange(ne)[:, None] * seg + np.arange(seg)[None, :]).ravel()
        lower = first[:, None, None] * npts + sec_cells[None, :, :]
        cells = np.concatenate([lower, lower + npts], axis=2).reshape(-1, 2 * sec_cells.shape[1])
        elem_of_cell = np.repeat(np.arange(ne), seg * sec_cells.shape[0])
        blocks = [("hexahedron", np.ascontiguousarray(cells, dtype=np.int64))]
        cached = (sec_pts, xi, blocks, elem_of_cell, points0, _vtk_cells(blocks))
        self._solid[ib] = cached
        return cached

    def solid(self, result: Result, ib: int, step: int,
              fields: dict[str, np.ndarray]) -> _Grid:
        self._check(result)
        beam = self.model.beams[ib]
        sec_pts, xi, blocks, elem_of_cell, points0, vtk_cells = self._solid_reference(result, ib)
        if step == 0:
            current = points0
        else:
            p, R = _station_kinematics(result, beam, step, xi)
            current = (p[:, None, :] + np.einsum("sij,kj->ski", R, sec_pts)).reshape(-1, 3)
        points, disp = self._points(current, points0)
        cell_data = {k: v[elem_of_cell] for k, v in fields.items()}
        return _Grid(points, list(blocks), {"displacement": disp}, cell_data,
                     vtk_cells=vtk_cells)

    def _interface_reference(self, result: Result, i: int):
        cached = self._interface.get(i)
        if cached is not None:
            return cached
        spec = self.model.interfaces[i]
        d0 = result.interface(i, 0)
        pa0 = np.ascontiguousarray(np.asarray(d0["points_a"], dtype=float).T)
        pb0 = pa0 if "points_b" not in d0 else np.asarray(d0["points_b"], dtype=float).T
        m = pa0.shape[0]
        cells = [("vertex", np.arange(m, dtype=np.int64)[:, None])]
        if self.ribbon:
            quads = _ribbon_quads(spec, d0["arclength"], m)
            if quads.size:
                cells.append(("quad", quads))
        cached = (pa0, np.ascontiguousarray(pb0), cells, _vtk_cells(cells))
        self._interface[i] = cached
        return cached

    def interface(self, result: Result, i: int, step: int) -> _Grid:
        self._check(result)
        spec = self.model.interfaces[i]
        pa0, pb0, cells, vtk_cells = self._interface_reference(result, i)
        data = result.interface(i, step)
        pa = np.asarray(data["points_a"], dtype=float).T
        m = pa.shape[0]
        if m != pa0.shape[0]:
            raise ValueError(f"interface {i}: {m} points at step {step}, "
                             f"{pa0.shape[0]} in the initial state")
        # a foundation: the partners are the fixed initial points
        pb = np.asarray(data["points_b"], dtype=float).T if "points_b" in data else pb0
        gap = np.asarray(data["gap"]).T
        history = data.get("history")
        pdata: dict[str, np.ndarray] = {
            "gap": gap,
            "traction": np.asarray(data["traction"]).T,
            "points_b": pb,
            "arclength": np.asarray(data["arclength"], dtype=float),
            "bond_state": _bond_state(spec.law, gap, history),
        }
        if hasattr(spec.law, "bond_factor"):
            pdata["bond_factor"] = np.asarray(spec.law.bond_factor(gap, history),
                                              dtype=float).reshape(m)
        if history is not None:
            h = np.asarray(history, dtype=float).reshape(m, -1)
            if h.shape[1] > 1:
                pdata["history"] = h
        if self.ribbon:
            points, disp = self._points(np.concatenate([pa, pb]), np.concatenate([pa0, pb0]))
            pdata = {k: np.concatenate([v, v]) for k, v in pdata.items()}
            pdata["side"] = np.repeat([0.0, 1.0], m)
        else:
            points, disp = self._points(pa, pa0)
            pdata["side"] = np.zeros(m)
        pdata["displacement"] = disp
        return _Grid(np.ascontiguousarray(points), list(cells), pdata, vtk_cells=vtk_cells)



# ---------------------------------------------------------------------------
# meshes
# ---------------------------------------------------------------------------


def centerline_mesh(result: Result, beam: Beam, step: int = -1, *,
                    deformed: bool = False) -> meshio.Mesh:
    """Centroid line of a layer at a step.

    Parameters
    ----------
    result : Result
    beam : Beam
        A beam of ``result.model``.
    step : int
        Stored step (default: the last).
    deformed : bool
        Put the points at the deformed node positions instead of the
        reference ones.

    Returns
    -------
    meshio.Mesh
        Points: the reference node positions (the deformed ones for
        ``deformed=True``); cells: one ``"line"`` per element.
        Point data (global components): ``displacement`` (current minus
        reference position: warping the points by it gives the deformed
        line); ``rotation_vector`` of the node quaternion ``q`` (the
        rotation of the global basis onto the frame; angle
        ``2 atan2(|q_v|, q_w)`` in ``[0, 2 pi]``, so it follows the sign of
        the stored quaternion and is continuous along a load path up to a
        full turn); ``rotation_from_initial``, the same for ``q q0*``, the
        rotation from the initial frame; ``quaternion`` (scalar first);
        ``G1``, ``G2``, ``G3`` the current frame vectors. Cell data: the
        arrays of :meth:`Result.element_results` (``strain_material``,
        ``curvature_material``, ``force_mid_material``,
        ``moment_mid_material``, ``force_b_global``, ``moment_b_global``,
        ``force_a_global``, ``moment_a_global``, ...), ``element``
        (index) and, at the step of an error estimate already formed
        (:attr:`Result.error_estimate`), ``error_indicator`` (the local
        indicator of every element, a length). Field data: ``step`` and
        ``load_factor``.

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, np.pi])
    >>> result = sr.solve(model)
    >>> mesh = centerline_mesh(result, beam)
    >>> mesh.points.shape, mesh.cells[0].type, mesh.point_data["G2"].shape
    ((5, 3), 'line', (5, 3))
    >>> (np.round(mesh.point_data["G1"][-1], 12) + 0.0).tolist()  # the tip points back along -x
    [-1.0, 0.0, 0.0]
    >>> tip = mesh.points[-1] + mesh.point_data["displacement"][-1]  # warped by displacement
    >>> bool(np.allclose(tip, result.positions(beam)[:, -1]))
    True
    """
    ib = _beam_index(result.model, beam)
    step = _step_index(result, step)
    b = _Builder(result.model, deformed=deformed)
    grid = b.centerline(result, ib, step, _element_fields(result, beam, step))
    grid.field_data = _field_values(result, step)
    return grid.to_meshio()


def solid_mesh(
    result: Result,
    beam: Beam,
    step: int = -1,
    segments: int = 4,
    circle_points: int = 16,
    size: float | None = None,
    *,
    deformed: bool = False,
) -> meshio.Mesh:
    """A layer as a solid: its cross-section swept along the axis.

    Each element is cut into ``segments`` slices. At a station ``xi`` in
    ``[0, 1]`` of an element the section is placed with the element's exact
    interior kinematics (constant curvature, see
    :func:`skfem_reissner.interface.kernels.point_kinematics`): a section
    point with offset ``s`` (material basis) is at ``p(xi) + R(xi) s``, which
    is the kinematics evaluated at that offset. At the nodes the nodal
    position and frame are used, so neighbouring elements share their end
    sections and a bent element looks curved.

    Sections (``beam.section.shape``):

    * ``"rectangle"``: corners at ``+-width/2`` along G2 and ``+-height/2``
      along G3, one hexahedron per slice;
    * ``"circle"``: a polygon of ``circle_points`` vertices (rounded up to
      an even number, at least 6), cut into kites (centre and three
      consecutive vertices), one hexahedron per slice and kite;
    * ``"tube"``: outer and inner polygons of ``circle_points`` vertices,
      one hexahedron per slice and sector (a tube with ``inner_radius = 0``
      is drawn as a circle);
    * no shape: a square of side ``size`` (default 5 % of the beam's
      reference length), drawn as a rectangle.

    Parameters
    ----------
    result : Result
    beam : Beam
    step : int
        Stored step (default: the last).
    segments : int
        Slices per element (>= 1).
    circle_points : int
        Vertices of a circle / tube polygon (>= 3).
    size : float, optional
        Side of the square drawn for a section without a shape.
    deformed : bool
        Put the points at the deformed positions instead of the reference
        ones (the solid of step 0).

    Returns
    -------
    meshio.Mesh
        ``"hexahedron"`` cells (all of positive volume in the reference
        geometry). Points: the material points of the reference solid (of
        the deformed one for ``deformed=True``). Point data:
        ``displacement`` (global) of each material point from the initial
        state. Cell data: the element arrays of :func:`centerline_mesh`
        copied from the element each cell belongs to (``element`` is its
        index). Field data: ``step`` and ``load_factor``.

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> sec = sr.Section.rectangle(0.1, 0.02, E=1e5, nu=0.3)
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sec)
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, np.pi * sec.EI3])
    >>> result = sr.solve(model)
    >>> mesh = solid_mesh(result, beam, segments=3)
    >>> mesh.cells[0].type, mesh.cells[0].data.shape, mesh.points.shape
    ('hexahedron', (6, 8), (28, 3))
    >>> warped = mesh.points + mesh.point_data["displacement"]
    >>> bool(np.allclose(warped, solid_mesh(result, beam, segments=3, deformed=True).points))
    True
    """
    ib = _beam_index(result.model, beam)
    step = _step_index(result, step)
    b = _Builder(result.model, segments=segments, circle_points=circle_points, size=size,
                 deformed=deformed)
    grid = b.solid(result, ib, step, _element_fields(result, beam, step))
    grid.field_data = _field_values(result, step)
    return grid.to_meshio()


def interface_mesh(
    result: Result, index: int = 0, step: int = -1, ribbon: bool = False, *,
    deformed: bool = False,
) -> meshio.Mesh:
    """Integration points of an interface at a step.

    Parameters
    ----------
    result : Result
    index : int
        Interface index (as returned by ``Model.interface`` /
        ``Model.foundation``).
    step : int
        Stored step (default: the last).
    ribbon : bool
        Also add ``"quad"`` cells between the points on layer A and their
        partners (on layer B, or the fixed initial points of a foundation),
        joining consecutive integration points along A; a quad is left out
        where integration points are missing in between (delaminated parts).
        The partner points are then appended after the points of A, with
        the same point data.
    deformed : bool
        Put the points at their current positions instead of the reference
        ones (those of step 0).

    Returns
    -------
    meshio.Mesh
        Points: the integration points on layer A in the initial state
        (``"vertex"`` cells), for ``deformed=True`` the current ones. Point
        data: ``displacement`` (current minus reference position),
        ``gap`` and ``traction`` (per unit length, on layer A) in the
        interface's basis (global, or the frame of layer A for
        ``frame="interface"``; see :meth:`Result.interface`), ``points_b``
        the current partner positions (global), ``arclength`` along layer A,
        ``side`` (0 on A, 1 on the partner side) and ``bond_state``: for
        laws with a history the history value (its first component), else
        ``law.bond_factor(gap, history)`` if the law has that method, else 1.
        If the law has ``bond_factor`` it is also written as
        ``bond_factor``, and a history with several components is written in
        full as ``history``. Field data: ``step`` and ``load_factor``.

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> from skfem_reissner.interface.laws import Linear
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.foundation(beam, Linear(10.0))
    0
    >>> model.fix(beam, 0, ["theta^1"]); model.force(beam, "end", [0, -0.01, 0])
    >>> mesh = interface_mesh(sr.solve(model), 0, ribbon=True)
    >>> [c.type for c in mesh.cells], mesh.point_data["gap"].shape
    (['vertex', 'quad'], (16, 3))
    """
    i = _interface_index(result.model, index)
    step = _step_index(result, step)
    grid = _Builder(result.model, ribbon=ribbon, deformed=deformed).interface(result, i, step)
    grid.field_data = _field_values(result, step)
    return grid.to_meshio()



# ---------------------------------------------------------------------------
# names
# ---------------------------------------------------------------------------


def _safe_name(name: str, default: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_.") or default


def _unique(base: str, index: int, used: set[str], suffixes: Sequence[str] = ("",)) -> str:
    """``base``, else ``base_{index}``, else ``base_{index}_{k}``: the first name
    none of whose ``name + suffix`` is in ``used`` (compared ignoring case)."""

    def taken(n: str) -> bool:
        return any(f"{n}{x}".casefold() in used for x in suffixes)

    if not taken(base):
        return base
    name, k = f"{base}_{index}", 2
    while taken(name):
        name, k = f"{base}_{index}_{k}", k + 1
    return name


def _output_names(model: Model) -> tuple[list[str], list[str]]:
    """File-safe names of the layers and interfaces, unique in the file names.

    A layer ``L`` writes ``{prefix}_L_{step}.vtu`` and
    ``{prefix}_L_solid_{step}.vtu``, an interface ``I`` writes
    ``{prefix}_I_{step}.vtu`` and ``{prefix}_I.pvd`` next to
    ``{prefix}_centerline.pvd`` and ``{prefix}_solid.pvd``; names are
    compared ignoring case (for case-insensitive file systems).
    """
    used: set[str] = set()
    layers: list[str] = []
    for i, b in enumerate(model.beams):
        base = _safe_name(b.name, f"beam{i}") if b.name else f"beam{i}"
        name = _unique(base, i, used, ("", "_solid"))
        used |= {name.casefold(), f"{name}_solid".casefold()}
        layers.append(name)
    used |= {"centerline", "solid"}
    itfs: list[str] = []
    for i, spec in enumerate(model.interfaces):
        name = getattr(spec, "name", None)
        base = _safe_name(name, f"interface{i}") if name else f"interface{i}"
        name = _unique(base, i, used)
        used.add(name.casefold())
        itfs.append(name)
    return layers, itfs


# ---------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------


def _write_chunk(fh: IO[bytes], chunk: bytes | memoryview) -> None:
    """Write one piece of a file (the single place where file contents are written)."""
    fh.write(chunk)


def _target_error(err: OSError, path: Path) -> OSError:
    """``err`` with ``filename`` the target file (not a temporary one)."""
    if err.filename == str(path):
        return err
    new = OSError(err.errno, err.strerror or str(err), str(path))
    return new


def _atomic_write(path: Path, chunks: Iterable[bytes | memoryview]) -> None:
    """Write ``path`` under a temporary name in its folder, then rename it.

    The temporary file is removed if anything fails; an :class:`OSError` is
    raised with ``filename`` set to ``path``.
    """
    tmp: str | None = None
    try:
        while tmp is None:
            name = os.path.join(path.parent,
                                f".{path.name}.{os.getpid()}.{os.urandom(4).hex()}.tmp")
            try:
                fd = os.open(name, _OPEN_FLAGS, 0o666)
            except FileExistsError:  # pragma: no cover - a clash of random names
                continue
            tmp = name
        with os.fdopen(fd, "wb") as fh:
            for chunk in chunks:
                _write_chunk(fh, chunk)
        os.replace(tmp, path)
        tmp = None
    except OSError as err:
        raise _target_error(err, path) from err
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:  # pragma: no cover - nothing more to do
                pass


def _vtk_cells(cells: Sequence[tuple[str, np.ndarray]]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Connectivity, offsets and cell types of cell blocks, as a ``.vtu`` stores them."""
    if not cells:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0, np.uint8)
    conn = np.concatenate([np.asarray(c, dtype=np.int64).reshape(-1) for _, c in cells])
    sizes = np.concatenate([np.full(c.shape[0], _CELL_TYPES[k][1]) for k, c in cells])
    types = np.concatenate([np.full(c.shape[0], _CELL_TYPES[k][0], dtype=np.uint8)
                            for k, c in cells])
    return conn, np.cumsum(sizes, dtype=np.int64), types


#: VTK names of the array types written as they are.
_VTK_TYPES = {np.dtype(k): v for k, v in (("<f8", "Float64"), ("<f4", "Float32"),
                                          ("<i8", "Int64"), ("<i4", "Int32"),
                                          ("u1", "UInt8"))}


@functools.lru_cache(maxsize=1024)
def _tag(vtype: str, name: str | None, ncomp: int, ntuples: int) -> str:
    """Start of a ``DataArray`` element (up to the value of its offset)."""
    attrs = f'type="{vtype}"'
    if name is not None:
        attrs += f" Name={quoteattr(name)}"
    if ncomp > 1:
        attrs += f' NumberOfComponents="{ncomp}"'
    if ntuples >= 0:
        attrs += f' NumberOfTuples="{ntuples}"'
    return f'<DataArray {attrs} format="appended" offset="'


def _vtk_array(a: np.ndarray) -> tuple[np.ndarray, str]:
    """``a`` as a contiguous little-endian array of a VTK type, and that type's name."""
    a = np.asarray(a)
    vtype = _VTK_TYPES.get(a.dtype)
    if vtype is not None and a.flags.c_contiguous:
        return a, vtype
    kind = a.dtype.kind
    if kind == "b":
        a = a.astype(np.uint8)
    elif kind == "f" and a.dtype.itemsize not in (4, 8):
        a = a.astype(np.float64)
    elif kind in "iu" and not (kind == "u" and a.dtype.itemsize == 1) and not (
            kind == "i" and a.dtype.itemsize in (4, 8)):
        a = a.astype(np.int64)
    elif kind not in "fiu":
        raise TypeError(f"cannot write an array of type {a.dtype} to a .vtu file")
    a = np.ascontiguousarray(a, dtype=a.dtype.newbyteorder("<"))
    vtype = {"f": "Float", "i": "Int", "u": "UInt"}[a.dtype.kind] + str(8 * a.dtype.itemsize)
    return a, vtype


def _vtu_chunks(grid: _Grid) -> list[bytes | memoryview]:
    """The bytes of a ``.vtu`` file (raw appended data, UInt64 headers).

    The arrays are appended in the reverse order of their ``DataArray``
    elements: meshio's reader of raw appended data looks the elements up by
    offset while it renumbers the offsets, which goes wrong when a new
    offset equals an old one further down the file.
    """
    arrays: list[np.ndarray] = []
    tags: list[str] = []

    def array(a: np.ndarray, name: str | None = None, tuples: bool = False) -> int:
        """Index of the array; its element is filled in once the offsets are known."""
        a, vtype = _vtk_array(a)
        ncomp = 1 if a.ndim < 2 else a.shape[1] if a.ndim == 2 else int(np.prod(a.shape[1:]))
        arrays.append(a)
        tags.append(_tag(vtype, name, ncomp, a.shape[0] if tuples else -1))
        return len(tags) - 1

    points = np.asarray(grid.points, dtype=float).reshape(-1, 3)
    conn, offsets, types = grid.vtk_cells or _vtk_cells(grid.cells)
    out: list[str | int] = [
        '<?xml version="1.0"?>',
        ('<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" '
         'header_type="UInt64">'),
        "<UnstructuredGrid>",
    ]
    if grid.field_data:
        out.append("<FieldData>")
        out += [array(np.asarray(v).reshape(-1), k, tuples=True)
                for k, v in grid.field_data.items()]
        out.append("</FieldData>")
    out.append(f'<Piece NumberOfPoints="{points.shape[0]}" NumberOfCells="{types.size}">')
    for tag, data in (("PointData", grid.point_data), ("CellData", grid.cell_data)):
        out.append(f"<{tag}>")
        out += [array(v, k) for k, v in data.items()]
        out.append(f"</{tag}>")
    out += ["<Points>", array(points), "</Points>", "<Cells>",
            array(conn, "connectivity"), array(offsets, "offsets"),
            array(types, "types"), "</Cells>", "</Piece>", "</UnstructuredGrid>",
            '<AppendedData encoding="raw">', "_"]
    # offsets of the arrays laid out last to first
    at = [0] * len(arrays)
    pos = 0
    for i in range(len(arrays) - 1, -1, -1):
        at[i] = pos
        pos += 8 + arrays[i].nbytes
    head = "\n".join(f'{tags[x]}{at[x]}"/>' if isinstance(x, int) else x
                     for x in out).encode("utf-8")
    blocks: list[bytes | memoryview] = [head]
    for a in reversed(arrays):
        blocks.append(np.array([a.nbytes], dtype="<u8").tobytes())
        blocks.append(memoryview(a.reshape(-1)).cast("B"))
    blocks.append(b"\n</AppendedData>\n</VTKFile>\n")
    return blocks


_PVD_HEAD = ('<?xml version="1.0"?>\n'
             '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
             "  <Collection>\n")
_PVD_TAIL = "  </Collection>\n</VTKFile>\n"


def _pvd_lines(entries: Iterable[tuple[float, int, str]]) -> str:
    """The ``DataSet`` lines of ``(timestep, part, relative file)`` entries."""
    return "".join(f'    <DataSet timestep="{float(t)!r}" group="" part="{int(p)}" '
                   f"file={quoteattr(f)}/>\n" for t, p, f in entries)


def _pvd_text(entries: Iterable[tuple[float, int, str]]) -> str:
    """A ``.pvd`` collection of ``(timestep, part, relative file)``."""
    return _PVD_HEAD + _pvd_lines(entries) + _PVD_TAIL



class VtkSeries:
    """Write the steps of a run one by one as ``.vtu`` files and ``.pvd`` series.

    Files in ``folder`` for each written step ``s`` (``{s:04d}``) and each
    layer ``L`` (``beam.name`` made file-safe, or ``beam{i}``):

    * ``{prefix}_{L}_{s}.vtu``: :func:`centerline_mesh`;
    * ``{prefix}_{L}_solid_{s}.vtu``: :func:`solid_mesh` (if ``solid``);
    * ``{prefix}_{I}_{s}.vtu``: :func:`interface_mesh` of each interface
      ``I`` (its name made file-safe, or ``interface{i}``; if
      ``interfaces``);

    and the collections ``{prefix}_centerline.pvd`` and
    ``{prefix}_solid.pvd`` (one part per layer, in the model's order) and
    ``{prefix}_{I}.pvd``, listing the files relative to ``folder``. Open a
    ``.pvd`` in ParaView to load the series. The points are at the reference
    geometry and ``displacement`` takes them to the deformed one (see the
    module's "Output convention"); every file carries the FieldData
    ``step``, ``load_factor`` and the caller's ``field_data``.

    Each step is written when :meth:`write_step` is called (e.g. from a
    ``progress`` callback while the path is followed, or after the run), the
    ``.vtu`` files first and then every ``.pvd`` collection, each file
    atomically: an interrupted run leaves readable files and collections
    that list only complete files. What does not change from step to step
    (the reference geometry, the connectivity) is computed once.

    Parameters
    ----------
    model : Model
        The model whose results are written.
    folder : str or Path
        Output folder (created if missing).
    prefix : str
        Start of every file name.
    solid, interfaces : bool
        Also write the solids / the interfaces.
    segments, circle_points : int
        Slices per element and polygon vertices of round sections of the
        solids (see :func:`solid_mesh`).
    ribbon : bool
        Write the interfaces with their ribbon of quads (see
        :func:`interface_mesh`).
    deformed : bool
        Put the points at the deformed positions instead of the reference
        ones.
    size : float, optional
        Side of the square drawn for a section without a shape.

    Examples
    --------
    >>> import tempfile, numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1),
    ...                name="strip")
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, 1.0])
    >>> result = sr.solve(model, steps=2)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     series = VtkSeries(model, tmp, prefix="run", solid=False)
    ...     for s in range(len(result.states)):
    ...         written = series.write_step(result, s, field_data={"tip_moment": 1.0 * s})
    ...     [f.name for f in written], len(series.files)
    (['run_strip_0002.vtu'], 4)
    """

    def __init__(
        self,
        model: Model,
        folder: str | Path,
        prefix: str = "result",
        *,
        solid: bool = True,
        interfaces: bool = True,
        segments: int = 4,
        circle_points: int = 16,
        ribbon: bool = True,
        deformed: bool = False,
        size: float | None = None,
    ) -> None:
        if not hasattr(model, "beams") or not hasattr(model, "interfaces"):
            raise TypeError(f"model must be a Model, got {type(model).__name__}")
        self.model = model
        self.folder = Path(folder)
        self.prefix = str(prefix)
        self.solid = bool(solid)
        self.interfaces = bool(interfaces)
        self._builder = _Builder(model, segments=segments, circle_points=circle_points,
                                 size=size, ribbon=ribbon, deformed=deformed)
        if self.solid:  # bad section arguments fail here, not at the first step
            for beam in model.beams:
                _section_outline(beam, size, self._builder.circle_points)
        self._layers, itf_names = _output_names(model)
        self._itfs = itf_names if self.interfaces else []
        kinds = ["centerline"] + (["solid"] if self.solid else []) + self._itfs
        # the .pvd lines of each collection and step (so that rewriting a
        # collection costs a join, not a formatting of every entry)
        self._entries: dict[str, dict[int, str]] = {k: {} for k in kinds}
        self._times: dict[int, float] = {}
        self._steps: list[int] = []  # written steps, sorted
        self._files: dict[Path, None] = {}
        self.folder.mkdir(parents=True, exist_ok=True)

    @property
    def files(self) -> list[Path]:
        """Every file written so far (``.vtu`` and ``.pvd``), in the order first written."""
        return list(self._files)

    @property
    def steps(self) -> list[int]:
        """The steps written so far, in increasing order."""
        return list(self._steps)

    def collection(self, kind: str = "centerline") -> Path:
        """Path of a ``.pvd`` collection: ``"centerline"``, ``"solid"`` or an interface name."""
        if kind not in self._entries:
            raise KeyError(f"no collection {kind!r}; there are {sorted(self._entries)}")
        return self.folder / f"{self.prefix}_{kind}.pvd"

    def _check_time(self, step: int, t: float) -> None:
        if not np.isfinite(t):
            raise ValueError(f"the timestep of step {step} must be finite, got {t!r}")
        steps = self._steps
        k = bisect.bisect_left(steps, step)
        if k > 0 and not self._times[steps[k - 1]] < t:
            p = steps[k - 1]
            raise ValueError(
                f"the timesteps do not increase: step {step} has timestep {t!r}, the earlier "
                f"step {p} has {self._times[p]!r}")
        if k < len(steps) and steps[k] == step:
            k += 1
        if k < len(steps) and not t < self._times[steps[k]]:
            n = steps[k]
            raise ValueError(
                f"the timesteps do not increase: step {step} has timestep {t!r}, the later "
                f"step {n} has {self._times[n]!r}")

    def _write(self, path: Path, grid: _Grid) -> Path:
        _atomic_write(path, _vtu_chunks(grid))
        self._files[path] = None
        return path

    def write_step(
        self,
        result: Result,
        step: int,
        *,
        time: float | None = None,
        field_data: Mapping[str, float] | None = None,
        collections: bool = True,
    ) -> list[Path]:
        """Write the ``.vtu`` files of a stored step, then the ``.pvd`` collections.

        Parameters
        ----------
        result : Result
            A result of the series' model (it may still be growing).
        step : int
            Stored step (negative: from the end). Writing a step again
            replaces its files and its entries.
        time : float, optional
            Timestep of the step in the collections (default: the step
            index). Timesteps must increase with the step.
        field_data : dict of str to float, optional
            Scalars written as FieldData next to ``step`` and ``load_factor``.
        collections : bool
            Rewrite the ``.pvd`` collections (else only the ``.vtu`` files are
            written; call :meth:`write_collections` later).

        Returns
        -------
        list of Path
            The ``.vtu`` files written.

        Raises
        ------
        ValueError
            If the timestep does not fit between those of the steps written
            before (the step index always does), or for a result of another
            model.
        OSError
            If a file cannot be written; its ``filename`` is that file. The
            files written before stay complete and listed.
        """
        b = self._builder
        b._check(result)
        s = _step_index(result, step)
        t = float(s) if time is None else float(time)
        self._check_time(s, t)
        fd = _field_values(result, s, field_data)
        written: list[Path] = []
        new: dict[str, list[tuple[int, str]]] = {k: [] for k in self._entries}
        p = self.prefix
        for ib, (beam, name) in enumerate(zip(self.model.beams, self._layers)):
            fields = _element_fields(result, beam, s)
            grid = b.centerline(result, ib, s, fields)
            grid.field_data = fd
            f = f"{p}_{name}_{s:04d}.vtu"
            written.append(self._write(self.folder / f, grid))
            new["centerline"].append((ib, f))
            if self.solid:
                grid = b.solid(result, ib, s, fields)
                grid.field_data = fd
                f = f"{p}_{name}_solid_{s:04d}.vtu"
                written.append(self._write(self.folder / f, grid))
                new["solid"].append((ib, f))
        for i, name in enumerate(self._itfs):
            grid = b.interface(result, i, s)
            grid.field_data = fd
            f = f"{p}_{name}_{s:04d}.vtu"
            written.append(self._write(self.folder / f, grid))
            new[name].append((0, f))
        if s not in self._times:
            bisect.insort(self._steps, s)
        self._times[s] = t
        for kind, entries in new.items():
            self._entries[kind][s] = _pvd_lines((t, part, f) for part, f in entries)
        if collections:
            self.write_collections()
        return written

    def write_collections(self) -> list[Path]:
        """(Re)write every ``.pvd`` collection of the steps written so far.

        Returns
        -------
        list of Path
            The ``.pvd`` files.
        """
        out = []
        for kind, by_step in self._entries.items():
            path = self.collection(kind)
            text = _PVD_HEAD + "".join(by_step.get(s, "") for s in self._steps) + _PVD_TAIL
            _atomic_write(path, [text.encode("utf-8")])
            self._files[path] = None
            out.append(path)
        return out


def _increasing_or_raise(times: np.ndarray, steps: Sequence[int], what: str) -> None:
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"the {what} of the written steps do not increase (step {steps[i]}: "
            f"{float(times[i])!r}, step {steps[i + 1]}: {float(times[i + 1])!r}), so ParaView "
            "cannot order the series by them; use time='step' (the default) and read the "
            "load factor from the FieldData")


def _write_vtu_times(result: Result, chosen: list[int], time: Any) -> np.ndarray:
    """Timestep of each chosen step."""
    lf = np.asarray(result.load_factors, dtype=float)[chosen]
    if isinstance(time, str):
        increasing = bool(np.all(np.diff(lf) > 0))
        if time == "step" or (time == "auto" and not increasing):
            return np.asarray(chosen, dtype=float)
        if time not in ("auto", "load_factor"):
            raise ValueError(f"time must be 'auto', 'load_factor', 'step' or a sequence of "
                             f"numbers, got {time!r}")
        _increasing_or_raise(lf, chosen, "load factors")
        return lf
    t = np.asarray(time, dtype=float).reshape(-1)
    n = len(result.states)
    if t.size == n and t.size != len(chosen):
        t = t[chosen]
    elif t.size != len(chosen):
        raise ValueError(f"time: {t.size} values for {len(chosen)} written steps "
                         f"({n} stored)")
    if not np.all(np.isfinite(t)):
        raise ValueError("time: the timesteps must be finite")
    _increasing_or_raise(t, chosen, "timesteps")
    return t


def write_vtu(
    result: Result,
    folder: str | Path,
    prefix: str = "result",
    steps: Iterable[int] | None = None,
    solid: bool = True,
    interfaces: bool = True,
    *,
    segments: int = 4,
    circle_points: int = 16,
    ribbon: bool = True,
    time: str | Sequence[float] = "step",
    deformed: bool = False,
    field_data: Mapping[str, float | Sequence[float]] | None = None,
    progress: Any = None,
) -> Path:
    """Write the steps of a result as ``.vtu`` files and ``.pvd`` series.

    The files and collections of :class:`VtkSeries` (which this function
    uses, step by step): ``{prefix}_{layer}_{step:04d}.vtu`` (centerline),
    ``{prefix}_{layer}_solid_{step:04d}.vtu`` (if ``solid``),
    ``{prefix}_{interface}_{step:04d}.vtu`` (if ``interfaces``; the
    interface's name or ``interface{i}``), and ``{prefix}_centerline.pvd``,
    ``{prefix}_solid.pvd``, ``{prefix}_{interface}.pvd``. Points at the
    reference geometry with the point array ``displacement`` ("Warp By
    Vector" in ParaView gives the deformed shape); FieldData ``step``,
    ``load_factor`` and ``field_data``. A run that stopped early
    (``result.converged`` False) writes every stored step all the same.

    Parameters
    ----------
    result : Result
    folder : str or Path
        Output folder (created if missing).
    prefix : str
        Start of every file name.
    steps : iterable of int, optional
        Stored steps to write (negative indices count from the end);
        default all.
    solid, interfaces : bool
        Also write the solids / the interfaces.
    segments, circle_points : int
        Passed to :func:`solid_mesh`.
    ribbon : bool
        Passed to :func:`interface_mesh`.
    time : {"step", "load_factor", "auto"} or sequence of float
        Timestep of each step in the ``.pvd`` files: the step index (the
        default; it always increases), the load factor (refused if the
        load factors of the written steps do not increase, as after a limit
        point or on unloading), the load factor if they increase and else
        the step index, or given values, one per written step (or one per
        stored step), increasing.
    deformed : bool
        Put the points at the deformed positions (see :class:`VtkSeries`).
    field_data : dict, optional
        Extra FieldData: name -> a number (the same in every file) or a
        sequence with one number per stored step.
    progress : object, optional
        ``progress.writing(done, total)`` after every written step (e.g.
        :class:`skfem_reissner.progress.Progress`).

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    ValueError
        If the timesteps of the written steps would not increase (the
        message names the steps); nothing is written then.
    OSError
        If a file cannot be written (``filename`` is the file); the files
        and collections written before stay complete.

    Examples
    --------
    >>> import tempfile, numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, 1.0])
    >>> result = sr.solve(model, steps=2)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_vtu(result, tmp)
    ...     sorted(f.name for f in out.iterdir())[:3]
    ['result_beam0_0000.vtu', 'result_beam0_0001.vtu', 'result_beam0_0002.vtu']
    """
    nstored = len(result.states)
    if steps is None:
        chosen = list(range(nstored))
    else:
        chosen = sorted({_step_index(result, s) for s in steps})
    times = _write_vtu_times(result, chosen, time)
    per_step: dict[str, np.ndarray] = {}
    constant: dict[str, Any] = {}
    for key, value in (field_data or {}).items():
        a = np.asarray(value)
        if a.ndim == 0:
            constant[key] = value
        elif a.ndim == 1 and a.size == nstored:
            per_step[key] = a
        else:
            raise ValueError(f"field_data: {key!r} must be a number or have one value per "
                             f"stored step ({nstored}), got shape {a.shape}")
    series = VtkSeries(result.model, folder, prefix, solid=solid, interfaces=interfaces,
                       segments=segments, circle_points=circle_points, ribbon=ribbon,
                       deformed=deformed)
    # the collections are rewritten after 1, 2, 4, 8, ... steps and at the end:
    # an interrupted call leaves collections of complete files, at a cost linear
    # in the number of steps
    next_collections = 1
    for k, (s, t) in enumerate(zip(chosen, times)):
        fd = dict(constant)
        fd.update({key: a[s] for key, a in per_step.items()})
        series.write_step(result, s, time=float(t), field_data=fd,
                          collections=k + 1 == next_collections)
        if k + 1 == next_collections:
            next_collections *= 2
        if progress is not None:
            progress.writing(k + 1, len(chosen))
    series.write_collections()
    return Path(folder)
