"""Output of results for ParaView: VTK unstructured grids (``.vtu``) and series (``.pvd``).

The functions here build :class:`meshio.Mesh` objects of one converged step
(meshio is imported inside the functions) and :func:`write_vtu` writes a whole
run as ``.vtu`` files with one ``.pvd`` collection per kind of mesh, whose
time steps are the load factors, so that ParaView opens each series at once.

Kinds of mesh
-------------
* :func:`centerline_mesh`: the deformed centroid line of a layer, with the
  nodal displacements and frames and the element strains and resultants.
* :func:`solid_mesh`: the layer as a solid, its cross-section swept along the
  deformed axis with the exact constant-curvature kinematics of each element.
* :func:`interface_mesh`: the integration points of an interface with gaps,
  tractions and the state of the bond.

Vectors named ``*_global`` have global components, ``*_material``
components in the material basis ``(G1, G2, G3)`` of the section.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import rotations as rot
from .beam_kernels import interior_point_kinematics

if TYPE_CHECKING:  # pragma: no cover
    import meshio

    from .model import Beam
    from .solver import Result

__all__ = ["centerline_mesh", "interface_mesh", "solid_mesh", "write_vtu"]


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


def _check_beam(result: Result, beam: Beam) -> None:
    if not any(b is beam for b in result.model.beams):
        raise ValueError("beam is not part of the result's model")


def _element_fields(result: Result, beam: Beam, step: int) -> dict[str, np.ndarray]:
    """Element results, each (nelems, 3), plus the element index."""
    er = result.element_results(beam, step)
    out = {k: np.ascontiguousarray(v.T) for k, v in er.items()}
    out["element"] = np.arange(beam.nelems, dtype=np.int64)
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


def _stations(result: Result, beam: Beam, step: int, xi: np.ndarray):
    """Centroid positions and section rotations at the stations of a beam.

    Station order: node 0, then for each element ``e`` its interior stations
    ``xi[1:-1]`` followed by node ``e + 1``. Returns ``(p (ns, 3),
    R (ns, 3, 3))``.
    """
    model = result.model
    s = result.states[step]
    es = model.element_slice(beam)
    ns = model.node_slice(beam)
    t = beam.mesh.t
    ne = beam.nelems
    r = s.positions[:, ns]
    q = s.quaternions[:, ns]
    Rn = np.moveaxis(rot.to_matrix(q), -1, 0)  # (nnodes, 3, 3)
    inner = xi[1:-1]
    m = inner.size
    nst = 1 + ne * (m + 1)
    p = np.empty((nst, 3))
    R = np.empty((nst, 3, 3))
    # node stations
    node_ids = np.arange(ne + 1) * (m + 1)
    chain = np.concatenate([t[0, :1], t[1]])
    p[node_ids] = r[:, chain].T
    R[node_ids] = Rn[chain]
    if m:
        elems = np.repeat(np.arange(ne), m)
        xis = np.tile(inner, ne)
        ea = t[0, elems]
        kin = interior_point_kinematics(
            beam.geometry, elems, xis, np.zeros((elems.size, 3)),
            r[:, ea].T, q[:, ea].T, s.strains[:, es][:, elems].T, s.curvatures[:, es][:, elems].T,
        )
        ids = (np.arange(ne)[:, None] * (m + 1) + 1 + np.arange(m)[None, :]).ravel()
        p[ids] = kin["p"]
        R[ids] = kin["Rx"]
    return p, R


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


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_") or "beam"


def _layer_names(beams: Sequence[Beam]) -> list[str]:
    """File-safe, unique layer names: ``beam.name`` or ``beam{i}``."""
    names: list[str] = []
    for i, b in enumerate(beams):
        base = _safe_name(b.name) if b.name else f"beam{i}"
        name = base
        if name in names:
            name = f"{base}_{i}"
        names.append(name)
    return names


# ---------------------------------------------------------------------------
# meshes
# ---------------------------------------------------------------------------


def centerline_mesh(result: Result, beam: Beam, step: int = -1) -> meshio.Mesh:
    """Deformed centroid line of a layer at a step.

    Parameters
    ----------
    result : Result
    beam : Beam
        A beam of ``result.model``.
    step : int
        Stored step (default: the last).

    Returns
    -------
    meshio.Mesh
        Points: the node positions; cells: one ``"line"`` per element.
        Point data (global components): ``displacement``;
        ``rotation_vector`` of the node quaternion ``q`` (the rotation of the
        global basis onto the frame; angle ``2 atan2(|q_v|, q_w)`` in
        ``[0, 2 pi]``, so it follows the sign of the stored quaternion and is
        continuous along a load path up to a full turn);
        ``rotation_from_initial``, the same for ``q q0*``, the rotation from
        the initial frame; ``quaternion`` (scalar first);
        ``G1``, ``G2``, ``G3`` the frame vectors. Cell data: the arrays of
        :meth:`Result.element_results` (``strain_material``,
        ``curvature_material``, ``force_mid_material``,
        ``moment_mid_material``, ``force_b_global``, ``moment_b_global``,
        ``force_a_global``, ``moment_a_global``) and ``element`` (index).

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, np.pi])
    >>> mesh = centerline_mesh(sr.solve(model, kernel="numpy"), beam)
    >>> mesh.points.shape, mesh.cells[0].type, mesh.point_data["G2"].shape
    ((5, 3), 'line', (5, 3))
    >>> (np.round(mesh.point_data["G1"][-1], 12) + 0.0).tolist()  # the tip points back along -x
    [-1.0, 0.0, 0.0]
    """
    import meshio

    _check_beam(result, beam)
    step = _step_index(result, step)
    pos = result.positions(beam, step)
    q = result.quaternions(beam, step)
    q0 = result.quaternions(beam, 0)
    R = rot.to_matrix(q)  # (3, 3, n): column i is G_i
    point_data = {
        "displacement": result.displacements(beam, step).T,
        "rotation_vector": _rotation_vector(q).T,
        "rotation_from_initial": _rotation_vector(rot.multiply(q, rot.conjugate(q0))).T,
        "quaternion": q.T,
        "G1": R[:, 0].T,
        "G2": R[:, 1].T,
        "G3": R[:, 2].T,
    }
    cell_data = {k: [v] for k, v in _element_fields(result, beam, step).items()}
    return meshio.Mesh(
        np.ascontiguousarray(pos.T),
        [("line", np.ascontiguousarray(beam.mesh.t.T, dtype=np.int64))],
        point_data={k: np.ascontiguousarray(v) for k, v in point_data.items()},
        cell_data=cell_data,
    )


def solid_mesh(
    result: Result,
    beam: Beam,
    step: int = -1,
    segments: int = 4,
    circle_points: int = 16,
    size: float | None = None,
) -> meshio.Mesh:
    """A layer as a solid: its cross-section swept along the deformed axis.

    Each element is cut into ``segments`` slices. At a station ``xi`` in
    ``[0, 1]`` of an element the section is placed with the element's exact
    interior kinematics (constant curvature, see
    :func:`skfem_reissner.beam_kernels.interior_point_kinematics`): a section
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

    Returns
    -------
    meshio.Mesh
        ``"hexahedron"`` cells (all of positive volume). Point data:
        ``displacement`` (global) of each material point from the initial
        state. Cell data: the element arrays of :func:`centerline_mesh`
        copied from the element each cell belongs to (``element`` is its
        index).

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> sec = sr.Section.rectangle(0.1, 0.02, E=1e5, nu=0.3)
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sec)
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, np.pi * sec.EI3])
    >>> mesh = solid_mesh(sr.solve(model, kernel="numpy"), beam, segments=3)
    >>> mesh.cells[0].type, mesh.cells[0].data.shape, mesh.points.shape
    ('hexahedron', (6, 8), (28, 3))
    """
    import meshio

    _check_beam(result, beam)
    step = _step_index(result, step)
    segments = int(segments)
    if segments < 1:
        raise ValueError(f"segments must be >= 1, got {segments}")
    sec_pts, sec_cells = _section_outline(beam, size, circle_points)
    npts = sec_pts.shape[0]
    xi = np.linspace(0.0, 1.0, segments + 1)
    p, R = _stations(result, beam, step, xi)
    p0, R0 = _stations(result, beam, 0, xi)
    points = (p[:, None, :] + np.einsum("sij,kj->ski", R, sec_pts)).reshape(-1, 3)
    points0 = (p0[:, None, :] + np.einsum("sij,kj->ski", R0, sec_pts)).reshape(-1, 3)
    ne = beam.nelems
    # station index of slice j of element e: e * segments + j (and + 1)
    first = (np.arange(ne)[:, None] * segments + np.arange(segments)[None, :]).ravel()
    lower = first[:, None, None] * npts + sec_cells[None, :, :]
    upper = lower + npts
    cells = np.concatenate([lower, upper], axis=2).reshape(-1, 2 * sec_cells.shape[1])
    elem_of_cell = np.repeat(np.arange(ne), segments * sec_cells.shape[0])
    fields = _element_fields(result, beam, step)
    cell_data = {k: [np.ascontiguousarray(v[elem_of_cell])] for k, v in fields.items()}
    return meshio.Mesh(
        points,
        [("hexahedron", cells.astype(np.int64))],
        point_data={"displacement": points - points0},
        cell_data=cell_data,
    )


def _bond_state(law: Any, gap: np.ndarray, history: np.ndarray | None) -> np.ndarray:
    """Bond state per point: history, else ``law.bond_factor``, else 1."""
    m = gap.shape[0]
    if history is not None:
        h = np.asarray(history, dtype=float)
        return h.reshape(m, -1)[:, 0].copy()
    if hasattr(law, "bond_factor"):
        return np.asarray(law.bond_factor(gap, history), dtype=float).reshape(m)
    return np.ones(m)


def interface_mesh(
    result: Result, index: int = 0, step: int = -1, ribbon: bool = False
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

    Returns
    -------
    meshio.Mesh
        Points: the current integration points on layer A (``"vertex"``
        cells). Point data: ``gap`` and ``traction`` (per unit length, on
        layer A) in the interface's basis (global, or the frame of layer A
        for ``frame="interface"``; see :meth:`Result.interface`),
        ``points_b`` the partner positions (global), ``arclength`` along
        layer A, ``side`` (0 on A, 1 on the partner side) and ``bond_state``:
        for laws with a history the history value (its first component), else
        ``law.bond_factor(gap, history)`` if the law has that method, else 1.
        If the law has ``bond_factor`` it is also written as ``bond_factor``,
        and a history with several components is written in full as
        ``history``.

    Examples
    --------
    >>> import numpy as np, skfem_reissner as sr
    >>> from skfem_reissner.laws import Linear
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.foundation(beam, Linear(10.0))
    0
    >>> model.fix(beam, 0, ["theta^1"]); model.force(beam, "end", [0, -0.01, 0])
    >>> mesh = interface_mesh(sr.solve(model, kernel="numpy"), 0, ribbon=True)
    >>> [c.type for c in mesh.cells], mesh.point_data["gap"].shape
    (['vertex', 'quad'], (16, 3))
    """
    import meshio

    step = _step_index(result, step)
    itfs = result.model.interfaces
    if not -len(itfs) <= index < len(itfs):
        raise IndexError(f"interface {index} out of range: the model has {len(itfs)}")
    spec = itfs[index]
    data = result.interface(index, step)
    pa = np.asarray(data["points_a"]).T
    m = pa.shape[0]
    if "points_b" in data:
        pb = np.asarray(data["points_b"]).T
    else:  # a foundation: the partners are the fixed initial points
        pb = np.asarray(result.interface(index, 0)["points_a"]).T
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
    cells = [("vertex", np.arange(m, dtype=np.int64)[:, None])]
    points = pa
    pdata["side"] = np.zeros(m)
    if ribbon:
        quads = _ribbon_quads(spec, data["arclength"], m)
        points = np.concatenate([pa, pb])
        pdata = {k: np.concatenate([v, v]) for k, v in pdata.items()}
        pdata["side"][m:] = 1.0
        if quads.size:
            cells.append(("quad", quads))
    return meshio.Mesh(
        np.ascontiguousarray(points),
        cells,
        point_data={k: np.ascontiguousarray(v) for k, v in pdata.items()},
    )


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


# ---------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------


def _write_pvd(path: Path, entries: Iterable[tuple[float, int, str]]) -> None:
    """Write a ``.pvd`` collection of ``(timestep, part, relative file)``."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for timestep, part, file in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(timestep)), group="",
                      part=str(int(part)), file=file)
    ET.indent(root)
    path.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n",
                    encoding="utf-8")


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
    time: str = "auto",
) -> Path:
    """Write the steps of a result as ``.vtu`` files and ``.pvd`` series.

    For each requested step and each beam (layer name ``beam.name`` made
    file-safe, or ``beam{i}``) the files are

    * ``{prefix}_{layer}_{step:04d}.vtu``: :func:`centerline_mesh`;
    * ``{prefix}_{layer}_solid_{step:04d}.vtu``: :func:`solid_mesh`
      (if ``solid``);
    * ``{prefix}_interface{i}_{step:04d}.vtu``: :func:`interface_mesh` of
      each interface ``i`` (if ``interfaces``);

    and the collections ``{prefix}_centerline.pvd``, ``{prefix}_solid.pvd``
    (one part per layer) and ``{prefix}_interface{i}.pvd``, with the load
    factor of each step (``result.load_factors``) as its time and the files
    referenced relative to ``folder``. Open a ``.pvd`` in ParaView to load
    the whole series. A run that stopped early (``result.converged`` False)
    writes every stored step all the same.

    ParaView orders a series by time, so the load factors serve as times only
    if they increase from step to step; after unloading or along a path
    past a limit point they do not, and by default (``time="auto"``) the
    step index is used instead (the files keep the step in their names; the
    load factor of step ``s`` is ``result.load_factors[s]``).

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
    time : {"auto", "load_factor", "step"}
        Time of each step in the ``.pvd`` files: the load factor, the step
        index, or the load factor if the written steps have increasing load
        factors and else the step index.

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    ValueError
        For ``time="load_factor"`` if the load factors of the written steps
        do not increase.

    Examples
    --------
    >>> import tempfile, numpy as np, skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.moment(beam, "end", [0, 0, 1.0])
    >>> result = sr.solve(model, steps=2, kernel="numpy")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_vtu(result, tmp)
    ...     sorted(f.name for f in out.iterdir())[:3]
    ['result_beam0_0000.vtu', 'result_beam0_0001.vtu', 'result_beam0_0002.vtu']
    """
    import meshio

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    nstored = len(result.states)
    if steps is None:
        chosen = list(range(nstored))
    else:
        chosen = sorted({_step_index(result, s) for s in steps})
    lf = np.asarray(result.load_factors, dtype=float)
    increasing = bool(np.all(np.diff(lf[chosen]) > 0))
    if time == "step" or (time == "auto" and not increasing):
        times = np.arange(nstored, dtype=float)
    elif time in ("auto", "load_factor"):
        if not increasing:
            raise ValueError(
                "the load factors of the written steps do not increase, so ParaView "
                "cannot order the series by them; use time='step' or 'auto'"
            )
        times = lf
    else:
        raise ValueError(f"time must be 'auto', 'load_factor' or 'step', got {time!r}")
    beams = result.model.beams
    names = _layer_names(beams)
    nitf = len(result.model.interfaces) if interfaces else 0
    series: dict[str, list[tuple[float, int, str]]] = {"centerline": []}
    if solid:
        series["solid"] = []
    for i in range(nitf):
        series[f"interface{i}"] = []
    for s in chosen:
        for part, (beam, name) in enumerate(zip(beams, names)):
            f = f"{prefix}_{name}_{s:04d}.vtu"
            meshio.write(folder / f, centerline_mesh(result, beam, s))
            series["centerline"].append((times[s], part, f))
            if solid:
                f = f"{prefix}_{name}_solid_{s:04d}.vtu"
                meshio.write(folder / f, solid_mesh(result, beam, s, segments, circle_points))
                series["solid"].append((times[s], part, f))
        for i in range(nitf):
            f = f"{prefix}_interface{i}_{s:04d}.vtu"
            meshio.write(folder / f, interface_mesh(result, i, s, ribbon=ribbon))
            series[f"interface{i}"].append((times[s], 0, f))
    for kind, entries in series.items():
        _write_pvd(folder / f"{prefix}_{kind}.pvd", entries)
    return folder
