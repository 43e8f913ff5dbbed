"""Scenes: a model, its solver controls and outputs, described in a TOML file.

``skfem-reissner run scene.toml`` reads, checks, solves and writes a scene.
Every key is checked before anything is solved; an error names the file,
the key and the problem. The format (all lengths in the scene's units):

.. code-block:: toml

    [solver]                      # optional
    method = "newton"             # or "arc-length"
    steps = 4                     # newton: first load steps
    initial_increment = 0.01      # arc-length controls
    max_arc_length = 2.0
    max_steps = 1000
    constraint = "cylindrical"    # or "normal-plane"

    [output]                      # optional
    folder = "out/scene"          # relative to the scene file
    vtk = true

    [sections.plate]              # kind: rectangle | circle | tube | stiffness
    kind = "rectangle"
    width = 25.0
    height = 2.0
    E = 7.0e4
    nu = 0.33                     # or G; rectangle/circle/tube also take shear_factor

    [[layers]]
    name = "lower"
    section = "plate"
    line = { start = [0, 0, 0], end = [50, 0, 0], nelems = 100 }
    # or arc = {radius, angle, nelems, start, tangent, normal}
    # or helix = {radius, pitch, turns, nelems, axis, center}
    # or mesh = {file = "layers.msh", group = "lower"}
    # optional: reference = [0, 0, 1], twist = 0.0 (radians, or a list per node)

    [[supports]]
    layer = "lower"
    at = "start"                  # "start", "end" or a node index
    type = "clamp"                # clamp | pin | fix | prescribe
    # fix: dofs = ["r^2", "theta^1"]; prescribe: displacement = [1, 0, 0], rotation = [0, 0, 0]

    [[loads]]
    layer = "lower"
    at = "end"
    force = [0, 0, -1.0]          # and/or moment = [...]; follower = false
    # or distributed_force = [...] / distributed_moment = [...] (whole layer)

    [[interfaces]]
    a = "lower"
    b = "upper"                   # leave out for a foundation under "a"
    law = { kind = "tanh", k = 1.25e5, d0 = 0.05, w = 0.02 }
    # kinds: linear {k}, tanh {k, d0, w}, damage {k, d0, w},
    #        and unilateral = {k, component} added to any of them
    offset_a = [0, 0, 1.0]
    offset_b = [0, 0, -1.0]
    region = [[25.0, 50.0]]       # arc-length intervals of layer a, or a mesh tag
    frame = "global"              # or "interface"
    cutoff = 0.2
    order = 2
"""

from __future__ import annotations

import csv
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import laws as _laws
from .meshes import arc_mesh, helix_mesh, line_mesh
from .model import Beam, Model
from .section import Section

__all__ = ["Scene", "SceneError", "load_scene", "run_scene"]

log = logging.getLogger(__name__)


class SceneError(ValueError):
    """A scene file that cannot be run: names the file, the key and the problem."""


_TOP = {"solver", "output", "sections", "layers", "supports", "loads", "interfaces"}
_SOLVER = {"method", "steps", "initial_increment", "max_arc_length", "max_steps",
           "constraint", "max_iterations", "max_load_factor"}
_OUTPUT = {"folder", "vtk"}
_SECTION = {"kind", "width", "height", "radius", "outer_radius", "inner_radius", "E", "G",
            "nu", "shear_factor", "EA", "GA2", "GA3", "GJ", "EI2", "EI3"}
_LAYER = {"name", "section", "line", "arc", "helix", "mesh", "reference", "twist"}
_SUPPORT = {"layer", "at", "type", "dofs", "displacement", "rotation"}
_LOAD = {"layer", "at", "force", "moment", "follower", "distributed_force",
         "distributed_moment"}
_INTERFACE = {"a", "b", "law", "offset_a", "offset_b", "offset", "region", "frame",
              "cutoff", "order"}
_LAW = {"kind", "k", "d0", "w", "unilateral"}


@dataclass
class Scene:
    """A checked scene: the model, its beams by name, solver controls, outputs."""

    path: Path
    model: Model
    beams: dict[str, Beam]
    solver: dict[str, Any]
    output: dict[str, Any]


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, problem: str) -> SceneError:
        return SceneError(f"{self.path}: {key}: {problem}")

    def keys(self, table: Any, allowed: set[str], where: str) -> dict:
        if not isinstance(table, dict):
            raise self.fail(where, f"must be a table, got {type(table).__name__}")
        for k in table:
            if k not in allowed:
                raise self.fail(f"{where}.{k}" if where else k,
                                f"unknown key (known: {', '.join(sorted(allowed))})")
        return table

    def number(self, table: dict, key: str, where: str, default=None, positive=False):
        if key not in table:
            if default is None:
                raise self.fail(f"{where}.{key}", "missing")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(f"{where}.{key}", f"must be a number, got {v!r}")
        if positive and not v > 0:
            raise self.fail(f"{where}.{key}", f"must be positive, got {v!r}")
        return float(v)

    def integer(self, table: dict, key: str, where: str, default=None):
        if key not in table:
            if default is None:
                raise self.fail(f"{where}.{key}", "missing")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(f"{where}.{key}", f"must be an integer, got {v!r}")
        return v

    def vector(self, table: dict, key: str, where: str, n: int = 3, allow_none=False):
        v = table[key]
        ok = isinstance(v, list) and len(v) == n and all(
            (isinstance(c, (int, float)) and not isinstance(c, bool))
            or (allow_none and isinstance(c, str) and c == "free") for c in v)
        if not ok:
            raise self.fail(f"{where}.{key}", f"must be a list of {n} numbers, got {v!r}")
        return [None if isinstance(c, str) else float(c) for c in v]

    def string(self, table: dict, key: str, where: str, choices=None, default=None):
        if key not in table:
            if default is None:
                raise self.fail(f"{where}.{key}", "missing")
            return default
        v = table[key]
        if not isinstance(v, str):
            raise self.fail(f"{where}.{key}", f"must be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise self.fail(f"{where}.{key}", f"must be one of {sorted(choices)}, got {v!r}")
        return v


def _section(rd: _Reader, name: str, t: dict) -> Section:
    where = f"sections.{name}"
    rd.keys(t, _SECTION, where)
    kind = rd.string(t, "kind", where, {"rectangle", "circle", "tube", "stiffness"})
    try:
        if kind == "stiffness":
            return Section(*(rd.number(t, k, where, positive=True)
                             for k in ("EA", "GA2", "GA3", "GJ", "EI2", "EI3")))
        E = rd.number(t, "E", where, positive=True)
        extra = {k: rd.number(t, k, where) for k in ("G", "nu", "shear_factor") if k in t}
        if kind == "rectangle":
            return Section.rectangle(rd.number(t, "width", where, positive=True),
                                     rd.number(t, "height", where, positive=True), E, **extra)
        if kind == "circle":
            return Section.circle(rd.number(t, "radius", where, positive=True), E, **extra)
        return Section.tube(rd.number(t, "outer_radius", where, positive=True),
                            rd.number(t, "inner_radius", where, positive=True), E, **extra)
    except ValueError as err:
        if isinstance(err, SceneError):
            raise
        raise rd.fail(where, str(err)) from err


def _mesh(rd: _Reader, t: dict, where: str):
    kinds = [k for k in ("line", "arc", "helix", "mesh") if k in t]
    if len(kinds) != 1:
        raise rd.fail(where, "give exactly one of line, arc, helix, mesh")
    kind = kinds[0]
    g = t[kind]
    w = f"{where}.{kind}"
    if not isinstance(g, dict):
        raise rd.fail(w, "must be a table")
    try:
        if kind == "line":
            rd.keys(g, {"start", "end", "nelems"}, w)
            return line_mesh(rd.vector(g, "start", w), rd.vector(g, "end", w),
                             rd.integer(g, "nelems", w))
        if kind == "arc":
            rd.keys(g, {"radius", "angle", "nelems", "start", "tangent", "normal"}, w)
            opt = {k: rd.vector(g, k, w) for k in ("start", "tangent", "normal") if k in g}
            return arc_mesh(rd.number(g, "radius", w, positive=True),
                            rd.number(g, "angle", w, positive=True), rd.integer(g, "nelems", w),
                            **opt)
        if kind == "helix":
            rd.keys(g, {"radius", "pitch", "turns", "nelems", "axis", "center"}, w)
            opt = {k: rd.vector(g, k, w) for k in ("axis", "center") if k in g}
            return helix_mesh(rd.number(g, "radius", w, positive=True), rd.number(g, "pitch", w),
                              rd.number(g, "turns", w, positive=True),
                              rd.integer(g, "nelems", w), **opt)
        rd.keys(g, {"file", "group"}, w)
        from .mesh_io import load_mesh

        file = rd.path.parent / rd.string(g, "file", w)
        if not file.exists():
            raise rd.fail(f"{w}.file", f"mesh file {file} not found")
        group = g.get("group")
        if group is not None and not isinstance(group, str):
            raise rd.fail(f"{w}.group", "must be a string")
        try:
            return load_mesh(file, subdomain=group)
        except ValueError as err:
            key = f"{w}.group" if group is not None and group in str(err) else f"{w}.file"
            raise rd.fail(key, str(err)) from err
    except SceneError:
        raise
    except (ValueError, TypeError) as err:
        raise rd.fail(w, str(err)) from err


def _law(rd: _Reader, t: Any, where: str):
    rd.keys(t, _LAW, where)
    kind = rd.string(t, "kind", where, {"linear", "tanh", "damage"})
    k = t.get("k")
    if k is None:
        raise rd.fail(f"{where}.k", "missing")
    try:
        if kind == "linear":
            law = _laws.Linear(k)
        else:
            cls = _laws.TanhAdhesive if kind == "tanh" else _laws.TanhDamage
            law = cls(k, rd.number(t, "d0", where, positive=True),
                      rd.number(t, "w", where, positive=True))
        if "unilateral" in t:
            u = rd.keys(t["unilateral"], {"k", "component", "sign"}, f"{where}.unilateral")
            law = _laws.Unilateral(law, rd.number(u, "k", f"{where}.unilateral", positive=True),
                                   rd.integer(u, "component", f"{where}.unilateral", 2),
                                   rd.integer(u, "sign", f"{where}.unilateral", 1))
    except SceneError:
        raise
    except (ValueError, TypeError) as err:
        raise rd.fail(where, str(err)) from err
    return law


def _at(rd: _Reader, t: dict, where: str):
    v = t.get("at")
    if v is None:
        raise rd.fail(f"{where}.at", "missing")
    if isinstance(v, bool) or not isinstance(v, (str, int)):
        raise rd.fail(f"{where}.at", f"must be a boundary name or a node index, got {v!r}")
    return v


def load_scene(path: str | Path) -> Scene:
    """Read and check a scene file; build its model (nothing is solved).

    Raises
    ------
    SceneError
        Naming the file, the key and the problem: unknown keys, wrong types,
        missing mesh files, physical groups not found, interfaces whose
        layers never come within reach, supports that leave a mechanism.
    """
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    path = Path(path)
    rd = _Reader(path)
    if not path.exists():
        raise SceneError(f"{path}: scene file not found")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from err
    rd.keys(data, _TOP, "")
    solver = rd.keys(data.get("solver", {}), _SOLVER, "solver")
    output = rd.keys(data.get("output", {}), _OUTPUT, "output")
    sections = {}
    for name, t in rd.keys(data.get("sections", {}), set(data.get("sections", {})),
                           "sections").items():
        sections[name] = _section(rd, name, t)
    layers = data.get("layers")
    if not isinstance(layers, list) or not layers:
        raise rd.fail("layers", "give at least one [[layers]] table")
    beams: dict[str, Beam] = {}
    for i, t in enumerate(layers):
        where = f"layers[{i}]"
        rd.keys(t, _LAYER, where)
        name = rd.string(t, "name", where)
        if name in beams:
            raise rd.fail(f"{where}.name", f"layer {name!r} defined twice")
        sec = rd.string(t, "section", where)
        if sec not in sections:
            raise rd.fail(f"{where}.section", f"unknown section {sec!r} "
                          f"(defined: {sorted(sections)})")
        mesh = _mesh(rd, t, where)
        opt = {}
        if "reference" in t:
            opt["reference"] = rd.vector(t, "reference", where)
        if "twist" in t:
            opt["twist"] = np.asarray(t["twist"], dtype=float)
        try:
            beams[name] = Beam(mesh, sections[sec], name=name, **opt)
        except ValueError as err:
            raise rd.fail(where, str(err)) from err
    model = Model(list(beams.values()))

    def layer(t, where, key="layer"):
        v = rd.string(t, key, where)
        if v not in beams:
            raise rd.fail(f"{where}.{key}", f"unknown layer {v!r} (defined: {sorted(beams)})")
        return beams[v]

    for i, t in enumerate(data.get("supports", [])):
        where = f"supports[{i}]"
        rd.keys(t, _SUPPORT, where)
        b = layer(t, where)
        at = _at(rd, t, where)
        kind = rd.string(t, "type", where, {"clamp", "pin", "fix", "prescribe"})
        try:
            if kind == "clamp":
                model.clamp(b, at)
            elif kind == "pin":
                model.pin(b, at)
            elif kind == "fix":
                if "dofs" not in t:
                    raise rd.fail(f"{where}.dofs", "missing")
                model.fix(b, at, t["dofs"])
            else:
                model.prescribe(
                    b, at,
                    displacement=(rd.vector(t, "displacement", where, allow_none=True)
                                  if "displacement" in t else None),
                    rotation=rd.vector(t, "rotation", where) if "rotation" in t else None)
        except SceneError:
            raise
        except (ValueError, IndexError, TypeError) as err:
            raise rd.fail(where, str(err)) from err
    for i, t in enumerate(data.get("loads", [])):
        where = f"loads[{i}]"
        rd.keys(t, _LOAD, where)
        b = layer(t, where)
        try:
            if "force" in t:
                model.force(b, _at(rd, t, where), rd.vector(t, "force", where),
                            follower=bool(t.get("follower", False)))
            if "moment" in t:
                model.moment(b, _at(rd, t, where), rd.vector(t, "moment", where))
            if "distributed_force" in t:
                model.distributed_force(b, rd.vector(t, "distributed_force", where))
            if "distributed_moment" in t:
                model.distributed_moment(b, rd.vector(t, "distributed_moment", where))
        except SceneError:
            raise
        except (ValueError, IndexError) as err:
            raise rd.fail(where, str(err)) from err
    for i, t in enumerate(data.get("interfaces", [])):
        where = f"interfaces[{i}]"
        rd.keys(t, _INTERFACE, where)
        a = layer(t, where, "a")
        if "law" not in t:
            raise rd.fail(f"{where}.law", "missing")
        law = _law(rd, t["law"], f"{where}.law")
        region = t.get("region")
        try:
            if "b" in t:
                model.interface(
                    a, layer(t, where, "b"), law,
                    offset_a=t.get("offset_a"), offset_b=t.get("offset_b"), region=region,
                    frame=rd.string(t, "frame", where, {"global", "interface"}, "global"),
                    cutoff=rd.number(t, "cutoff", where, positive=True) if "cutoff" in t
                    else None, order=rd.integer(t, "order", where, 2))
            else:
                model.foundation(a, law, region=region, offset=t.get("offset"),
                                 order=rd.integer(t, "order", where, 2))
        except SceneError:
            raise
        except (ValueError, TypeError) as err:
            raise rd.fail(where, str(err)) from err
    # compile: pairs the interfaces, checks regions and mechanisms before solving
    from .solver import MechanismError, _Compiled, _mechanism_message

    try:
        comp = _Compiled(model)
    except ValueError as err:
        key = "interfaces" if "interface" in str(err) or "tag" in str(err) else "model"
        raise rd.fail(key, str(err)) from err
    msg = _mechanism_message(model, comp)
    if msg:
        raise rd.fail("supports", msg) from MechanismError(msg)
    return Scene(path, model, beams, solver, output)


def run_scene(path: str | Path, progress=None) -> tuple[Any, dict[str, Path]]:
    """Load, solve and write a scene; returns the result and the files written.

    A run that stops part-way still writes every converged step.
    ``progress(step, load_factor, iterations)`` is called after each step.
    """
    from .solver import solve, solve_path

    scene = load_scene(path)
    rd = _Reader(scene.path)
    s = scene.solver
    method = rd.string(s, "method", "solver", {"newton", "arc-length"}, "newton")
    opts = {k: s[k] for k in ("max_iterations",) if k in s}
    if method == "newton":
        result = solve(scene.model, steps=rd.integer(s, "steps", "solver", 1),
                       progress=progress, **opts)
    else:
        for k in ("initial_increment", "max_arc_length", "max_load_factor"):
            if k in s:
                opts[k] = rd.number(s, k, "solver")
        for k in ("max_steps",):
            if k in s:
                opts[k] = rd.integer(s, k, "solver")
        if "constraint" in s:
            opts["constraint"] = rd.string(s, "constraint", "solver",
                                           {"cylindrical", "normal-plane"})
        result = solve_path(scene.model, progress=progress, **opts)
    folder = scene.path.parent / scene.output.get("folder", f"out/{scene.path.stem}")
    folder.mkdir(parents=True, exist_ok=True)
    files = {"steps": _write_steps(result, scene, folder / "steps.csv")}
    if scene.output.get("vtk", True):
        from .vtk import write_vtu

        files["vtk"] = Path(write_vtu(result, folder / "vtk", prefix=scene.path.stem))
    return result, files


def _write_steps(result, scene: Scene, path: Path) -> Path:
    """Load factor, iterations and the reaction at every support per step."""
    supports = [(name, s.node) for s in scene.model.supports
                for name, b in scene.beams.items() if b is s.beam]
    with path.open("w", newline="") as fh:
        wr = csv.writer(fh)
        head = ["step", "load_factor", "iterations"]
        for name, node in supports:
            head += [f"{name}@{node}:{c}" for c in ("F1", "F2", "F3", "M1", "M2", "M3")]
        wr.writerow(head)
        for i in range(len(result.load_factors)):
            row = [i, result.load_factors[i], result.iterations[i]]
            for name, node in supports:
                row += list(result.reaction(scene.beams[name], node, i))
            wr.writerow(row)
    return path
