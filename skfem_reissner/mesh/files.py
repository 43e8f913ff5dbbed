"""Reading and writing 3-D line meshes with named subdomains through meshio.

``skfem.Mesh.load`` keeps only the first coordinate of a line mesh; the
functions here keep all three and return the same kind of chain mesh as
:mod:`skfem_reissner.mesh.meshes`.

Where the subdomain names come from (:func:`load_mesh`)
-------------------------------------------------------

Only 2-node ``line`` cells become elements.  A line cell belongs to subdomain

* ``name`` if it is in the meshio cell set ``name`` (gmsh 4.1 physical groups
  as read by meshio; sets whose name starts with ``gmsh:`` are skipped);
* ``name`` if its ``gmsh:physical`` tag is the tag of the physical name
  ``name`` of dimension 1 in ``field_data`` (gmsh 2.2 and 4.1), or ``str(tag)``
  if that tag has no name; tags ``<= 0`` mean "no group";
* ``name`` if its cell data ``skfem:s:name`` is non-zero (what :func:`save_mesh`
  writes to VTU and other non-gmsh formats, and what ``skfem.Mesh.save``
  writes), or if its boolean cell data ``name`` is true;
* for any other integer cell data array ``key``: ``names[v]`` if ``key`` has
  the form ``"a-b-..."`` with ``names = key.split("-")`` and every value ``v``
  in ``-1 .. len(names) - 1`` (meshio's encoding of cell sets as cell data,
  ``-1`` meaning none), else ``f"{key}:{v}"``.

Points of ``vertex`` cells in a named group (gmsh physical points) become
named boundaries (facet index arrays), besides ``"start"`` and ``"end"``.
"""

from __future__ import annotations

import logging
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from skfem import MeshLine1

from .. import _checks
from .meshes import ZERO_LENGTH_RTOL, _chain_mesh, validate_line_mesh

__all__ = ["load_mesh", "save_mesh"]

logger = logging.getLogger(__name__)

_RESERVED_BOUNDARIES = ("start", "end")


def _field_names(field_data: dict[str, Any]) -> dict[tuple[int, int], str]:
    """Map ``(tag, dim)`` to the gmsh physical name."""
    names = {}
    for name, value in field_data.items():
        arr = np.asarray(value).ravel()
        if arr.size >= 2:
            names[(int(arr[0]), int(arr[1]))] = name
    return names


def _collect_groups(
    m: Any, line_blocks: list[int], offsets: dict[int, int], ncells: int
) -> tuple[dict[str, NDArray[np.bool_]], dict[str, NDArray[np.int64]]]:
    """Named line-cell masks and named point sets of a meshio mesh."""
    cell_groups: dict[str, NDArray[np.bool_]] = {}
    point_groups: dict[str, list[NDArray[np.int64]]] = {}
    vertex_blocks = [i for i, b in enumerate(m.cells) if b.type == "vertex"]

    def mark(name: str, block: int, local: NDArray[Any]) -> None:
        local = np.asarray(local, dtype=np.int64).ravel()
        if local.size == 0:
            return
        if name not in cell_groups:
            cell_groups[name] = np.zeros(ncells, dtype=bool)
        cell_groups[name][offsets[block] + local] = True

    def mark_points(name: str, block: int, local: NDArray[Any]) -> None:
        local = np.asarray(local, dtype=np.int64).ravel()
        if local.size > 0:
            point_groups.setdefault(name, []).append(
                np.asarray(m.cells[block].data)[local].ravel()
            )

    # 1. cell sets
    for name, per_block in (m.cell_sets or {}).items():
        if name.startswith("gmsh:"):
            continue
        for b in line_blocks + vertex_blocks:
            if b < len(per_block) and per_block[b] is not None:
                (mark if b in offsets else mark_points)(name, b, per_block[b])

    # 2. gmsh physical tags
    names = _field_names(m.field_data or {})
    physical = (m.cell_data or {}).get("gmsh:physical")
    if physical is not None:
        for b in line_blocks + vertex_blocks:
            tags = np.asarray(physical[b]).ravel()
            dim = 1 if b in offsets else 0
            for tag in np.unique(tags):
                if tag <= 0:
                    continue
                name = names.get((int(tag), dim), str(int(tag)))
                local = np.nonzero(tags == tag)[0]
                (mark if dim == 1 else mark_points)(name, b, local)

    # 3. skfem indicators and 4. other integer cell data
    for key, data in (m.cell_data or {}).items():
        if key.startswith(("gmsh:", "skfem:b:")):
            continue
        arrays = [np.asarray(data[b]) for b in line_blocks]
        if not all(a.ndim == 1 and a.dtype.kind in "iub" for a in arrays):
            continue
        if key.startswith("skfem:s:") or all(a.dtype.kind == "b" for a in arrays):
            name = key.removeprefix("skfem:s:")
            for b, a in zip(line_blocks, arrays):
                mark(name, b, np.nonzero(a)[0])
            continue
        values = np.unique(np.concatenate(arrays).astype(np.int64))
        if values.size == 0:
            continue
        set_names = list(dict.fromkeys(key.split("-")))
        encoded = "-" in key and values.min() >= -1 and values.max() < len(set_names)
        for b, a in zip(line_blocks, arrays):
            a = a.astype(np.int64)
            for v in np.unique(a):
                if encoded:
                    if v < 0:
                        continue
                    name = set_names[v]
                else:
                    name = f"{key}:{v}"
                mark(name, b, np.nonzero(a == v)[0])

    points = {k: np.unique(np.concatenate(v)) for k, v in point_groups.items()}
    return cell_groups, points


def _walk(
    start: int, incidence: NDArray[np.int64], cells: NDArray[np.int64],
    visited: NDArray[np.bool_], first_cell: int | None = None,
) -> tuple[list[int], list[int]]:
    """Follow unvisited cells from ``start``; returns points and cells in order."""
    seq, order = [start], []
    cur = start
    nxt_cell = first_cell
    while True:
        if nxt_cell is None:
            cand = [c for c in incidence[cur] if c >= 0 and not visited[c]]
            if not cand:
                break
            nxt_cell = cand[0]
        c = nxt_cell
        nxt_cell = None
        visited[c] = True
        a, b = cells[c]
        cur = b if a == cur else a
        seq.append(int(cur))
        order.append(int(c))
        if cur == start:
            break
    return seq, order


def _order_chain(
    cells: NDArray[np.int64], npoints: int, cell_ids: NDArray[np.int64], where: str
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Order line cells into one chain.

    Returns the point sequence (length ``ncells + 1``) and, for each element
    of the chain, the row of ``cells`` it comes from.
    """
    ncells = cells.shape[0]
    pairs = np.sort(cells, axis=1)
    _, inverse, counts = np.unique(pairs, axis=0, return_inverse=True, return_counts=True)
    if np.any(counts > 1):
        dup = np.nonzero(counts[inverse.ravel()] > 1)[0]
        raise ValueError(
            f"{where}: line cells {cell_ids[dup[0]]} and {cell_ids[dup[1]]} join the same points"
        )
    degree = np.bincount(cells.ravel(), minlength=npoints)
    branch = np.nonzero(degree > 2)[0]
    if len(branch) > 0:
        p = branch[0]
        raise ValueError(
            f"{where}: point {p} is shared by {degree[p]} line cells (the mesh branches); "
            "a beam mesh must be one chain, select one with subdomain=..."
        )
    incidence = np.full((npoints, 2), -1, dtype=np.int64)
    fill = np.zeros(npoints, dtype=np.int64)
    for c, (a, b) in enumerate(cells):
        incidence[a, fill[a]] = c
        fill[a] += 1
        incidence[b, fill[b]] = c
        fill[b] += 1

    visited = np.zeros(ncells, dtype=bool)
    components: list[tuple[list[int], list[int], bool]] = []
    for p in np.nonzero(degree == 1)[0]:
        if not visited[incidence[p, 0]]:
            seq, order = _walk(int(p), incidence, cells, visited)
            components.append((seq, order, False))
    while not visited.all():
        c = int(np.nonzero(~visited)[0][0])
        seq, order = _walk(int(cells[c, 0]), incidence, cells, visited, first_cell=c)
        components.append((seq, order, True))
    if len(components) > 1:
        nloops = sum(1 for comp in components if comp[2])
        raise ValueError(
            f"{where}: the line cells form {len(components)} disconnected pieces "
            f"({len(components) - nloops} open chains, {nloops} closed loops); "
            "a beam mesh must be one chain, select one with subdomain=..."
        )
    seq, order, closed = components[0]
    if closed:
        logger.info("%s: closed loop of line cells opened at point %d", where, seq[0])
    else:
        forward = sum(1 for i, c in enumerate(order) if cells[c, 0] == seq[i])
        if 2 * forward < ncells or (2 * forward == ncells and seq[-1] < seq[0]):
            seq, order = seq[::-1], order[::-1]
    return np.asarray(seq, dtype=np.int64), np.asarray(order, dtype=np.int64)


def _path(value: Any, what: str) -> Path:
    """A file name (str or path-like) as a :class:`~pathlib.Path`."""
    if isinstance(value, bytes):
        value = value.decode()
    if not isinstance(value, (str, PathLike)):
        raise _checks.InputTypeError(
            f"{what} must be a file name (str or path-like), got {value!r} "
            f"({type(value).__name__})")
    return Path(value)


def _read(path: Path) -> Any:
    """Read with the meshio reader of the suffix, without meshio's fallbacks.

    ``meshio.read`` prints and exits the interpreter when no reader succeeds;
    here a failure raises :class:`ValueError`.
    """
    import meshio

    suffix = path.suffix.lower()
    formats = ["gmsh"] if suffix == ".msh" else list(meshio.extension_to_filetypes.get(suffix, []))
    if formats and not path.is_file():
        if path.exists():
            raise _checks.InputError(f"load_mesh: {path} is not a file")
        raise FileNotFoundError(f"load_mesh: mesh file {path} not found")
    errors = []
    for fmt in formats:
        reader = getattr(getattr(meshio, fmt, None), "read", None)
        if reader is None:
            continue
        try:
            return reader(str(path))
        except meshio.ReadError as err:
            errors.append(f"{fmt}: {err}")
    if not formats:
        raise ValueError(f"{path}: unknown mesh file suffix {suffix!r}")
    raise ValueError(f"{path}: cannot read the file as {', '.join(formats)} ({'; '.join(errors)})")


def load_mesh(path: str | PathLike[str], subdomain: str | None = None) -> MeshLine1:
    """Read a 3-D line mesh (gmsh ``.msh`` 2.2/4.1, ``.vtu``, ...) with meshio.

    The 2-node line cells are ordered into one chain starting at a free end
    and every element is oriented along it: the chain is run in the direction
    in which most cells are stored (on a tie, from the end with the lower
    point index).  A single closed loop is opened at the first point of its
    first cell, which then becomes two nodes with the same coordinates.
    Unused points are dropped; all three coordinates are kept.  Named groups
    become ``mesh.subdomains`` (element index arrays), see
    :mod:`skfem_reissner.mesh.files` for the rules.

    Parameters
    ----------
    path
        File name; the format follows from the suffix (as in
        :func:`meshio.read`).
    subdomain
        If given, only the line cells of this subdomain are used (they must
        form one chain); the other subdomains are intersected with it and
        kept if not empty.

    Returns
    -------
    skfem.MeshLine1
        Chain mesh, points ``(3, nnodes)``, boundaries ``"start"``/``"end"``.

    Raises
    ------
    FileNotFoundError
        If there is no file ``path``.
    TypeError
        If ``path`` is not a file name or ``subdomain`` not a string (the
        error is also a ValueError).
    ValueError
        If there are no line cells, the cells branch or form several
        pieces, a cell is degenerate, coordinates are not finite, the chain
        folds back on itself, or ``subdomain`` is unknown.

    Examples
    --------
    >>> import tempfile, os
    >>> from skfem_reissner.mesh.meshes import helix_mesh
    >>> m = helix_mesh(1.0, 0.2, 1, 12).with_subdomains({"coil": lambda x: x[2] > 0.1})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     m2 = load_mesh(save_mesh(m, os.path.join(tmp, "helix.msh")))
    >>> bool(abs(m2.p - m.p).max() < 1e-14), list(m2.subdomains)
    (True, ['coil'])
    """
    path = _path(path, "load_mesh: path")
    where = str(path)
    if subdomain is not None and not isinstance(subdomain, str):
        raise _checks.InputTypeError(
            f"load_mesh: subdomain must be a group name (a string) or None, got {subdomain!r}")
    m = _read(path)
    pts = np.asarray(m.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] > 3:
        raise ValueError(f"{where}: points must have 1 to 3 coordinates, got shape {pts.shape}")
    if pts.shape[1] < 3:
        pts = np.hstack((pts, np.zeros((pts.shape[0], 3 - pts.shape[1]))))
    line_blocks = [i for i, b in enumerate(m.cells) if b.type == "line"]
    if not line_blocks:
        types = sorted({b.type for b in m.cells})
        raise ValueError(f"{where}: no 2-node 'line' cells found (cell types: {types})")
    offsets = {}
    total = 0
    for b in line_blocks:
        offsets[b] = total
        total += len(m.cells[b].data)
    cells = np.vstack([np.asarray(m.cells[b].data, dtype=np.int64) for b in line_blocks])
    groups, point_groups = _collect_groups(m, line_blocks, offsets, total)

    cell_ids = np.arange(total)
    if subdomain is not None:
        if subdomain not in groups:
            raise ValueError(
                f"{where}: subdomain {subdomain!r} not found; available: {sorted(groups)}"
            )
        cell_ids = np.nonzero(groups[subdomain])[0]
        where = f"{where} (subdomain {subdomain!r})"

    sel = cells[cell_ids]
    used = np.unique(sel)
    bad = used[~np.all(np.isfinite(pts[used]), axis=1)]
    if len(bad) > 0:
        raise ValueError(f"{where}: point {bad[0]} has a non-finite coordinate")
    loops = np.nonzero(sel[:, 0] == sel[:, 1])[0]
    if len(loops) > 0:
        c = loops[0]
        raise ValueError(
            f"{where}: line cell {cell_ids[c]} joins point {sel[c, 0]} to itself "
            "(duplicate consecutive nodes)"
        )
    lengths = np.linalg.norm(pts[sel[:, 1]] - pts[sel[:, 0]], axis=1)
    tiny = np.nonzero(lengths <= ZERO_LENGTH_RTOL * lengths.mean())[0]
    if len(tiny) > 0:
        c = tiny[0]
        raise ValueError(
            f"{where}: line cell {cell_ids[c]} (points {sel[c, 0]} -> {sel[c, 1]}) has zero "
            "length: duplicate consecutive nodes"
        )
    seq, order = _order_chain(sel, pts.shape[0], cell_ids, where)
    elem_cells = cell_ids[order]
    subdomains = {}
    for name, mask in groups.items():
        elems = np.nonzero(mask[elem_cells])[0].astype(np.int32)
        if len(elems) > 0:
            subdomains[name] = elems
    mesh = _chain_mesh(pts[seq].T.copy(), subdomains)

    extra = {}
    for name, points in point_groups.items():
        if name in _RESERVED_BOUNDARIES:
            logger.warning("%s: point group %r ignored, the name is reserved", where, name)
            continue
        nodes = np.nonzero(np.isin(seq, points))[0]
        facets = np.nonzero(np.isin(mesh.facets[0], nodes))[0].astype(np.int32)
        if len(facets) > 0:
            extra[name] = facets
    if extra:
        mesh = mesh.with_boundaries(extra)
    return mesh


def _subdomain_tags(mesh: MeshLine1, where: str) -> tuple[NDArray[np.int64], list[str]]:
    """Physical tag per element (0 = none) for disjoint subdomains."""
    subdomains = mesh.subdomains or {}
    tags = np.zeros(mesh.nelements, dtype=np.int64)
    owner: dict[int, str] = {}
    names = list(subdomains)
    for k, name in enumerate(names):
        for e in np.asarray(subdomains[name], dtype=np.int64):
            if tags[e] != 0:
                raise ValueError(
                    f"{where}: element {e} is in subdomains {owner[e]!r} and {name!r}; a .msh "
                    "file stores one physical group per element, save overlapping "
                    "subdomains as .vtu"
                )
            tags[e] = k + 1
            owner[int(e)] = name
    return tags, names


def save_mesh(
    mesh: MeshLine1, path: str | PathLike[str], file_format: str | None = None
) -> Path:
    """Write a 3-D line mesh and its subdomains with meshio.

    ``.msh`` files are written as ASCII gmsh 2.2 (``file_format="gmsh22"``,
    the default for this suffix) or 4.1 (``file_format="gmsh"``); each
    subdomain becomes a physical group of dimension 1 (tags 1, 2, ... in the
    order of ``mesh.subdomains``, elements in no subdomain get tag 0), so the
    subdomains must not overlap.  Any other suffix (``.vtu``, ``.vtk``,
    ``.xdmf``, ...) is written by meshio with one 0/1 cell data array
    ``skfem:s:<name>`` per subdomain, as ``skfem.Mesh.save`` does; there
    subdomains may overlap.  Boundaries are not written: :func:`load_mesh`
    names the chain ends again.

    Parameters
    ----------
    mesh
        A valid chain line mesh with points ``(3, nnodes)``.
    path
        Output file name.
    file_format
        meshio format name; default from the suffix (``"gmsh22"`` for
        ``.msh``).

    Returns
    -------
    pathlib.Path
        ``path``, so that ``load_mesh(save_mesh(mesh, path))`` reads it back.

    Examples
    --------
    >>> import tempfile, os
    >>> from skfem_reissner.mesh.meshes import arc_mesh
    >>> m = arc_mesh(1.0, 3.0, 6).with_subdomains({"a": lambda x: x[0] > 0.5})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     m2 = load_mesh(save_mesh(m, os.path.join(tmp, "arc.vtu")))
    >>> m2.subdomains["a"].tolist() == m.subdomains["a"].tolist()
    True
    """
    import meshio

    validate_line_mesh(mesh)
    path = _path(path, "save_mesh: path")
    where = str(path)
    if file_format is not None and not isinstance(file_format, str):
        raise _checks.InputTypeError(
            f"save_mesh: file_format must be a meshio format name or None, got {file_format!r}")
    points = np.ascontiguousarray(np.asarray(mesh.p, dtype=np.float64).T)
    t = np.asarray(mesh.t, dtype=np.int64)
    fmt = file_format
    if fmt is None and path.suffix.lower() == ".msh":
        fmt = "gmsh22"
    if fmt in ("gmsh22", "gmsh"):
        tags, names = _subdomain_tags(mesh, where)
        field_data = {name: np.array([k + 1, 1]) for k, name in enumerate(names)}
        entity = np.where(tags > 0, tags, len(names) + 1)
        if fmt == "gmsh22":
            out = meshio.Mesh(
                points,
                [("line", t.T.copy())],
                cell_data={"gmsh:physical": [tags], "gmsh:geometrical": [entity]},
                field_data=field_data,
            )
        else:
            blocks, physical, geometrical = [], [], []
            for g in dict.fromkeys(entity.tolist()):
                ix = np.nonzero(entity == g)[0]
                blocks.append(("line", t[:, ix].T.copy()))
                physical.append(tags[ix])
                geometrical.append(entity[ix])
            dim_tags = np.ones((points.shape[0], 2), dtype=np.int64)
            dim_tags[t[0], 1] = entity
            dim_tags[t[1], 1] = entity  # every element owns its second node
            out = meshio.Mesh(
                points,
                blocks,
                point_data={"gmsh:dim_tags": dim_tags},
                cell_data={"gmsh:physical": physical, "gmsh:geometrical": geometrical},
                field_data=field_data,
            )
        meshio.write(path, out, file_format=fmt, binary=False)
        return path
    cell_data = {}
    for name, elems in (mesh.subdomains or {}).items():
        indicator = np.zeros(mesh.nelements, dtype=np.int32)
        indicator[np.asarray(elems, dtype=np.int64)] = 1
        cell_data[f"skfem:s:{name}"] = [indicator]
    out = meshio.Mesh(points, [("line", t.T.copy())], cell_data=cell_data)
    meshio.write(path, out, file_format=fmt)
    return path
