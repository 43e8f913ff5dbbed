"""Scenes: a model, its solver controls and outputs, described in a TOML file.

``skfem-reissner run scene.toml`` reads, checks, solves and writes a scene.
Every key is checked before anything is solved (:func:`load_scene`); an
error is a :class:`SceneError` whose one-line message is
``"<file>: <key>: <problem>"``. Types are strict: a boolean is a TOML
boolean (not ``"false"`` or ``1``), an integer is a TOML integer (not
``2.5`` or ``true``), a number is not a string and is finite. Keys that do
not belong to a table (or to its ``kind`` / ``type`` / ``method``) are
refused. The format (all lengths in the scene's units):

.. code-block:: toml

    [solver]                      # optional
    method = "newton"             # or "arc-length"
    steps = 4                     # newton: first load steps
    max_steps = 1000              # newton: attempted steps; arc-length: converged steps
    max_iterations = 25           # both
    initial_increment = 0.01      # arc-length controls
    max_arc_length = 2.0
    max_load_factor = 1.0
    constraint = "cylindrical"    # or "normal-plane"
    tol = 1e-4                    # both: refine the meshes until the estimated
                                  # error (relative to the model size) is below
    max_rounds = 10               # tol's budget: refinements ...
    max_elements = 20000          # ... and elements of the whole model

    [output]                      # optional
    folder = "out/scene"          # default "out/<scene stem>"; relative to the
                                  # current working directory unless absolute
    vtk = true                    # write .vtu files
    every = 1                     # a .vtu file every n steps (and the last) ...
    steps = [0, 10, 20]           # ... or these steps, or "last", or "all"
    deformed = false              # .vtu points: reference geometry plus a
                                  # displacement array (false) or deformed (true)
    checkpoint_every = 10         # steps between checkpoints

    [sections.plate]              # kind: rectangle | circle | tube | stiffness
    kind = "rectangle"
    width = 25.0
    height = 2.0
    E = 7.0e4
    nu = 0.33                     # or G; rectangle/circle/tube also take shear_factor
    # circle: radius; tube: outer_radius, inner_radius;
    # stiffness: EA, GA2, GA3, GJ, EI2, EI3

    [[layers]]
    name = "lower"                # letters, digits, "_", "." and "-"
    section = "plate"
    line = { start = [0, 0, 0], end = [50, 0, 0], nelems = 100 }
    # or arc = {radius, angle, nelems, start, tangent, normal}
    # or helix = {radius, pitch, turns, nelems, axis, center, radial}
    # or mesh = {file = "layers.msh", group = "lower"}   (relative to the scene file)
    # optional: reference = [0, 0, 1], twist = 0.0 (radians, or a list per node)

    [[supports]]
    layer = "lower"
    at = "start"                  # "start", "end", a mesh boundary or a node index
    type = "clamp"                # clamp | pin | fix | prescribe
    # fix: dofs = ["r^2", "theta^1"]
    # prescribe: displacement = [1, 0, "free"], rotation = [0, 0, 0]

    [[loads]]
    layer = "lower"
    at = "end"
    force = [0, 0, -1.0]          # and/or moment = [...]; follower = false (with force)
    # or distributed_force = [...] / distributed_moment = [...] (whole layer, no at)

    [[interfaces]]
    a = "lower"
    b = "upper"                   # leave out for a foundation under "a" (then: offset)
    law = { kind = "tanh", k = 1.25e5, d0 = 0.05, w = 0.02 }
    # kinds: linear {k}, tanh {k, d0, w}, damage {k, d0, w}; k one or three values;
    #        unilateral = {k, component (0, 1 or 2), sign (1 or -1)} added to any of them
    offset_a = [0, 0, 1.0]        # 2 (section plane) or 3 values
    offset_b = [0, 0, -1.0]
    region = [[25.0, 50.0]]       # arc-length intervals of layer a, or mesh tag(s)
    frame = "global"              # or "interface"
    cutoff = 0.2
    order = 2                     # Gauss points per element, 1..8
    name = "adhesive"             # optional: names the output files (else interface<i>)

    [[recorders]]                 # any number; see skfem_reissner.post.recorders
    name = "tip"                  # optional: file stem <folder>/<name>.csv
    kind = "node"                 # node | element | interface | reaction
    layer = "lower"               # node, element, reaction
    at = ["end", 10]              # nodes / element indices / "all"; interface:
                                  # "all" (default) or point indices
    quantity = "displacement"     # node: displacement | rotation | position
                                  # element: strain | curvature | force | moment
                                  # interface: gap | traction | bond
                                  # reaction: force (default) | moment
    components = [1, 2, 3]        # optional, 1-based (not for bond)
    # interface: interface = 0 (needed with several interfaces), summary = true
    #            (min / max / mean over the points)

    [curve]                       # force-displacement curve of a prescribed support
    layer = "upper"               # layer and at: default the only support with a
    at = "end"                    # prescribed displacement
    component = 1                 # default: its prescribed component of largest magnitude
    name = "curve"                # <folder>/<name>.csv (and .png)
    # curve = false (top level) switches the default curve off

The curve's ``displacement`` and ``force`` (the reaction the support exerts
on the beam) are both taken along the direction in which the displacement
is prescribed, so a support pulling a layer out of a bond gives a curve in
the first quadrant. Without a ``[curve]`` table a scene with exactly one
support with a prescribed displacement records that support's curve.

The scene data can be changed before they are checked with overrides
``"dotted.key=value"`` (:func:`apply_overrides`; ``--set`` on the command
line), e.g. ``interfaces.0.law.k=2e5`` or ``output.vtk=false``.

Examples
--------
>>> import pathlib, tempfile
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "beam.toml").write_text('''
... [sections.s]
... kind = "circle"
... radius = 0.1
... E = 2.1e5
... nu = 0.3
... [[layers]]
... name = "beam"
... section = "s"
... line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }
... [[supports]]
... layer = "beam"
... at = "start"
... type = "clamp"
... [[supports]]
... layer = "beam"
... at = "end"
... type = "prescribe"
... displacement = [0, 0, -0.01]
... ''')
>>> scene = load_scene(folder / "beam.toml", ["layers.0.line.nelems=8", "solver.steps=2"])
>>> scene.model.beams[0].nelems, scene.method, scene.solver_options
(8, 'newton', {'steps': 2})
>>> scene.curve.columns(), scene.curve.sign, [r.name for r in scene.recorders]
(['displacement', 'force'], -1, ['steps'])
"""

from __future__ import annotations

import json
import logging
import re
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import _checks
from .beam.section import Section
from .interface import laws as _laws
from .mesh.meshes import arc_mesh, helix_mesh, line_mesh
from .model import DOF_NAMES, Beam, Model
from .post.recorders import (
    ELEMENT_QUANTITIES,
    INTERFACE_QUANTITIES,
    NODE_QUANTITIES,
    REACTION_QUANTITIES,
    CurveRecorder,
    ElementRecorder,
    InterfaceRecorder,
    NodeRecorder,
    ReactionRecorder,
    Recorder,
    StepsRecorder,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scene", "SceneError", "apply_overrides", "load_scene", "run_scene",
           "scene_from_dict"]

log = logging.getLogger(__name__)


class SceneError(ValueError):
    """A scene file that cannot be run: names the file, the key and the problem."""


_TOP = {"solver", "output", "sections", "layers", "supports", "loads", "interfaces",
        "recorders", "curve"}
_REFINE = {"tol", "max_rounds", "max_elements"}
_NEWTON = {"method", "steps", "max_iterations", "max_steps"} | _REFINE
_ARC = {"method", "initial_increment", "max_arc_length", "max_steps", "constraint",
        "max_iterations", "max_load_factor"} | _REFINE
_SOLVER = _NEWTON | _ARC
_OUTPUT = {"folder", "vtk", "every", "steps", "deformed", "checkpoint_every"}
_MODULI = {"E", "G", "nu", "shear_factor"}
_SECTION_KINDS = {
    "stiffness": {"EA", "GA2", "GA3", "GJ", "EI2", "EI3"},
    "rectangle": {"width", "height"} | _MODULI,
    "circle": {"radius"} | _MODULI,
    "tube": {"outer_radius", "inner_radius"} | _MODULI,
}
_SECTION = {"kind"}.union(*_SECTION_KINDS.values())
_LAYER = {"name", "section", "line", "arc", "helix", "mesh", "reference", "twist"}
_SUPPORT_TYPES = {"clamp": set(), "pin": set(), "fix": {"dofs"},
                  "prescribe": {"displacement", "rotation"}}
_SUPPORT = {"layer", "at", "type", "dofs", "displacement", "rotation"}
_LOAD = {"layer", "at", "force", "moment", "follower", "distributed_force",
         "distributed_moment"}
_INTERFACE = {"a", "b", "law", "offset_a", "offset_b", "offset", "region", "frame",
              "cutoff", "order", "name"}
_LAW_KINDS = {"linear": {"kind", "k", "unilateral"},
              "tanh": {"kind", "k", "d0", "w", "unilateral"},
              "damage": {"kind", "k", "d0", "w", "unilateral"}}
_LAW = {"kind", "k", "d0", "w", "unilateral"}
_RECORDER_KINDS = {
    "node": {"name", "kind", "layer", "at", "quantity", "components"},
    "element": {"name", "kind", "layer", "at", "quantity", "components"},
    "reaction": {"name", "kind", "layer", "at", "quantity", "components"},
    "interface": {"name", "kind", "interface", "at", "quantity", "components", "summary"},
}
_RECORDER = set().union(*_RECORDER_KINDS.values())
_CURVE = {"name", "layer", "at", "component"}
_STEM = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
_ARG = "VALUE"  # parameter name given to the validators, cut from their messages


@dataclass
class Scene:
    """A checked scene: the model, its beams by name, solver controls, outputs.

    Attributes
    ----------
    path : Path
        The scene file.
    model : Model
        The model (nothing solved).
    beams : dict of str to Beam
        The layers by name, in the order of the file.
    solver, output : dict
        The ``[solver]`` and ``[output]`` tables as read (after overrides).
    method : {"newton", "arc-length"}
        The solver: :func:`skfem_reissner.solve` or :func:`skfem_reissner.solve_path`.
    solver_options : dict
        Checked keyword arguments for that function (only the keys the scene
        gives): ``solve(model, **solver_options)`` takes ``steps``,
        ``max_steps``, ``max_iterations``; ``solve_path`` takes
        ``initial_increment``, ``max_arc_length``, ``max_steps``,
        ``constraint``, ``max_load_factor``, ``max_iterations``.
    folder : Path
        Output folder, absolute (a relative ``[output] folder`` is taken
        from the current working directory when the scene is loaded).
    vtk : bool
        Whether .vtu files are written.
    vtk_every : int
        A .vtu file every ``vtk_every`` steps (steps 0, n, 2n, ... and the
        last one); 1 when ``vtk_steps`` is a tuple.
    vtk_steps : tuple of int or {"all", "last"}
        The steps with a .vtu file (see :meth:`writes_vtk`).
    deformed : bool
        .vtu points at the deformed positions (true) or at the reference
        geometry with a displacement array (false).
    checkpoint_every : int
        Steps between checkpoints.
    recorders : list of Recorder
        :class:`~skfem_reissner.post.recorders.StepsRecorder` (``steps.csv``)
        first, then the ``[[recorders]]`` in the file's order.
    curve : CurveRecorder or None
        The force-displacement curve (``[curve]``, or the default one).
    text : str
        Canonical text of the scene data after overrides (JSON with sorted
        keys): two loads of the same scene give the same text.
    overrides : tuple of str
        The overrides applied.
    refinement : Refinement or None
        For a scene with ``[solver] tol``, once refined
        (:func:`refined_scene`): how its meshes were refined.
    """

    path: Path
    model: Model
    beams: dict[str, Beam]
    solver: dict[str, Any]
    output: dict[str, Any]
    method: str = "newton"
    solver_options: dict[str, Any] = field(default_factory=dict)
    folder: Path = field(default_factory=lambda: Path("out").absolute())
    vtk: bool = True
    vtk_every: int = 1
    vtk_steps: tuple[int, ...] | str = "all"
    deformed: bool = False
    checkpoint_every: int = 10
    recorders: list[Recorder] = field(default_factory=list)
    curve: Recorder | None = None
    text: str = ""
    overrides: tuple[str, ...] = ()
    refinement: Any = None

    def writes_vtk(self, step: int, last: bool = False) -> bool:
        """Whether the stored step ``step`` gets a .vtu file.

        ``last`` tells that it is the run's final step (written for
        ``every`` and ``"last"``).

        Examples
        --------
        >>> s = Scene(Path("s.toml"), None, {}, {}, {}, vtk_every=5)
        >>> [k for k in range(12) if s.writes_vtk(k, last=k == 11)]
        [0, 5, 10, 11]
        """
        if not self.vtk:
            return False
        if self.vtk_steps == "last":
            return last
        if self.vtk_steps == "all":
            return last or step % self.vtk_every == 0
        return step in self.vtk_steps


class _Reader:
    """Typed look-ups in the tables of one scene file; errors name the key."""

    def __init__(self, path: Path, base: Path | None = None) -> None:
        self.path = path
        self.base = path.parent if base is None else Path(base)

    def fail(self, key: str, problem: str) -> SceneError:
        text = " ".join(str(problem).split())
        return SceneError(f"{self.path}: {key}: {text}")

    @staticmethod
    def key(where: str, key: str) -> str:
        return f"{where}.{key}" if where else key

    @contextmanager
    def guard(self, key: str) -> Iterator[None]:
        """Report a ValueError / TypeError / IndexError of the model as a scene error."""
        try:
            yield
        except SceneError:
            raise
        except (ValueError, TypeError, IndexError, KeyError) as err:
            raise self.fail(key, str(err)) from err

    def check(self, key: str, fn, *args, **kw):
        """``fn(name, *args, **kw)`` of :mod:`skfem_reissner._checks` under ``key``."""
        try:
            return fn(_ARG, *args, **kw)
        except _checks.InputError as err:
            raise self.fail(key, str(err).replace(f"{_ARG} ", "", 1)) from None

    def keys(self, table: Any, allowed: set[str], where: str) -> dict:
        if not isinstance(table, dict):
            raise self.fail(where or "scene",
                            f"must be a table, got {table!r} ({type(table).__name__})")
        for k in table:
            if k not in allowed:
                raise self.fail(self.key(where, k),
                                f"unknown key (known: {', '.join(sorted(allowed))})")
        return table

    def table(self, data: dict, key: str, where: str = "") -> dict:
        """An optional sub-table (empty when absent)."""
        v = data.get(key, {})
        if not isinstance(v, dict):
            raise self.fail(self.key(where, key),
                            f"must be a table ([{key}]), got {v!r} ({type(v).__name__})")
        return v

    def tables(self, data: dict, key: str) -> list[dict]:
        """An optional array of tables (``[[key]]``)."""
        v = data.get(key, [])
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.fail(key, f"must be an array of tables ([[{key}]]), got {v!r}")
        return v

    def _get(self, table: dict, key: str, where: str, default: Any) -> Any:
        if key not in table:
            if default is None:
                raise self.fail(self.key(where, key), "missing")
            return default
        return table[key]

    def number(self, table: dict, key: str, where: str, default=None, positive=False,
               nonnegative=False, minimum=None, maximum=None):
        if key not in table:
            return self._get(table, key, where, default)
        return self.check(self.key(where, key), _checks.real, table[key], positive=positive,
                          nonnegative=nonnegative, minimum=minimum, maximum=maximum)

    def integer(self, table: dict, key: str, where: str, default=None, minimum=None,
                maximum=None):
        if key not in table:
            return self._get(table, key, where, default)
        return self.check(self.key(where, key), _checks.integer, table[key], minimum=minimum,
                          maximum=maximum)

    def boolean(self, table: dict, key: str, where: str, default=None) -> bool:
        if key not in table:
            return self._get(table, key, where, default)
        v = table[key]
        if not isinstance(v, bool):
            raise self.fail(self.key(where, key),
                            f"must be true or false (a TOML boolean), got {v!r}")
        return v

    def vector(self, table: dict, key: str, where: str, n: int = 3, allow_none=False):
        v = table[key]
        k = self.key(where, key)
        free = ' or "free"' if allow_none else ""
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(k, f"must be a list of {n} numbers{free}, got {v!r}")
        out: list[float | None] = []
        for i, c in enumerate(v):
            if allow_none and c == "free":
                out.append(None)
                continue
            if not _checks.is_real(c):
                raise self.fail(k, f"must be a list of {n} numbers{free}, got {v!r} "
                                   f"(component {i + 1} is {c!r})")
            try:
                out.append(_checks.real(_ARG, c))
            except _checks.InputError as err:
                raise self.fail(k, f"component {i + 1} "
                                   + str(err).replace(f"{_ARG} ", "", 1)) from None
        return out

    def string(self, table: dict, key: str, where: str, choices=None, default=None):
        if key not in table:
            return self._get(table, key, where, default)
        v = table[key]
        k = self.key(where, key)
        if not isinstance(v, str):
            raise self.fail(k, f"must be a string, got {v!r}")
        if not v:
            raise self.fail(k, "must not be empty")
        if choices is not None and v not in choices:
            raise self.fail(k, f"must be one of {sorted(choices)}, got {v!r}")
        return v

    def only(self, table: dict, allowed: set[str], where: str, what: str) -> None:
        """Refuse keys that the table's kind does not take."""
        for k in table:
            if k not in allowed:
                raise self.fail(self.key(where, k),
                                f"not a key of {what} (its keys: {', '.join(sorted(allowed))})")


# -- overrides ---------------------------------------------------------------

def _override_value(text: str) -> Any:
    """A TOML value, or the text itself when it is not one."""
    try:
        parsed = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text
    return parsed["v"] if len(parsed) == 1 else text


def apply_overrides(data: dict, items: Sequence[str], path: Path) -> dict:
    """Scene data with ``"dotted.key=value"`` overrides applied (a new dict).

    Integer segments index arrays of tables (``interfaces.0.law.k``);
    missing tables on the way are created (``output.every=5`` without an
    ``[output]`` table), but an index must exist and only arrays can be
    indexed. The value is read as a TOML value (``2e5``, ``true``,
    ``"text"``, ``[1, 0, 0]``), or kept as a string when it is not one
    (``output.folder=res``); the scene check then judges it.

    Parameters
    ----------
    data : dict
        Parsed TOML data of a scene (not changed).
    items : sequence of str
        The overrides, applied in turn.
    path : Path
        The scene file (for messages).

    Returns
    -------
    dict

    Raises
    ------
    SceneError
        ``"<file>: --set <item>: <problem>"``.

    Examples
    --------
    >>> data = {"interfaces": [{"law": {"k": 1.0}}]}
    >>> apply_overrides(data, ["interfaces.0.law.k=2e5", "output.folder=res"], Path("s.toml"))
    {'interfaces': [{'law': {'k': 200000.0}}], 'output': {'folder': 'res'}}
    >>> apply_overrides(data, ["interfaces.1.law.k=2"], Path("s.toml"))
    Traceback (most recent call last):
    ...
    skfem_reissner.scene.SceneError: s.toml: --set interfaces.1.law.k=2: index 1 out of range: interfaces has 1 item
    """
    rd = _Reader(Path(path))
    if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
        raise rd.fail("--set", f"overrides must be a list of 'key=value' strings, got {items!r}")
    out = _copy(data)
    for item in items:
        if not isinstance(item, str):
            raise rd.fail("--set", f"an override must be a 'key=value' string, got {item!r}")
        key = f"--set {item}"
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq:
            raise rd.fail(key, "no '=': write dotted.key=value")
        parts = name.split(".")
        if not name or any(not p.strip() for p in parts):
            raise rd.fail(key, f"bad key {name!r}: dotted names such as solver.max_steps")
        parts = [p.strip() for p in parts]
        node: Any = out
        done: list[str] = []
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            here = ".".join(done) or "the scene"
            if isinstance(node, list):
                if not re.fullmatch(r"\d+", part):
                    raise rd.fail(key, f"{here} is an array: index it with 0, 1, ...; got "
                                       f"{part!r}")
                j = int(part)
                if j >= len(node):
                    n = len(node)
                    raise rd.fail(key, f"index {j} out of range: {here} has {n} item"
                                       + ("" if n == 1 else "s"))
                if last:
                    node[j] = _override_value(text.strip())
                else:
                    node = node[j]
            elif isinstance(node, dict):
                if last:
                    node[part] = _override_value(text.strip())
                elif part in node:
                    node = node[part]
                elif re.fullmatch(r"\d+", parts[i + 1]):
                    raise rd.fail(key, f"{'.'.join([*done, part])} is not in the scene: "
                                       "an index needs an existing array")
                else:
                    node[part] = {}
                    node = node[part]
            else:
                raise rd.fail(key, f"{here} is {node!r} ({type(node).__name__}), which has "
                                   f"no {part!r} to set")
            done.append(part)
    return out


def _copy(data: Any) -> Any:
    """A deep copy of TOML data (tables, arrays, scalars)."""
    if isinstance(data, dict):
        return {k: _copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_copy(v) for v in data]
    return data


# -- parts of a scene --------------------------------------------------------

def _section(rd: _Reader, name: str, t: Any) -> Section:
    where = f"sections.{name}"
    rd.keys(t, _SECTION, where)
    kind = rd.string(t, "kind", where, set(_SECTION_KINDS))
    rd.only(t, {"kind"} | _SECTION_KINDS[kind], where, f'kind = "{kind}"')
    if kind == "stiffness":
        values = [rd.number(t, k, where, positive=True)
                  for k in ("EA", "GA2", "GA3", "GJ", "EI2", "EI3")]
        with rd.guard(where):
            return Section(*values)
    E = rd.number(t, "E", where, positive=True)
    if "G" in t and "nu" in t:
        raise rd.fail(f"{where}.nu", "give either G or nu, not both")
    if "G" not in t and "nu" not in t:
        raise rd.fail(f"{where}.nu", "missing (give nu or G)")
    extra = {}
    if "G" in t:
        extra["G"] = rd.number(t, "G", where, positive=True)
    if "nu" in t:
        nu = rd.number(t, "nu", where)
        if not -1.0 < nu < 0.5:
            raise rd.fail(f"{where}.nu", f"must lie in (-1, 0.5), got {nu!r}")
        extra["nu"] = nu
    if "shear_factor" in t:
        extra["shear_factor"] = rd.number(t, "shear_factor", where, positive=True)
    with rd.guard(where):
        if kind == "rectangle":
            return Section.rectangle(rd.number(t, "width", where, positive=True),
                                     rd.number(t, "height", where, positive=True), E, **extra)
        if kind == "circle":
            return Section.circle(rd.number(t, "radius", where, positive=True), E, **extra)
        outer = rd.number(t, "outer_radius", where, positive=True)
        inner = rd.number(t, "inner_radius", where, positive=True)
        if not inner < outer:
            raise rd.fail(f"{where}.inner_radius",
                          f"must be smaller than outer_radius ({outer!r}), got {inner!r}")
        return Section.tube(outer, inner, E, **extra)


def _mesh(rd: _Reader, t: dict, where: str):
    kinds = [k for k in ("line", "arc", "helix", "mesh") if k in t]
    if len(kinds) != 1:
        raise rd.fail(where, "give exactly one of line, arc, helix, mesh"
                      + (f" (got {', '.join(kinds)})" if kinds else ""))
    kind = kinds[0]
    w = f"{where}.{kind}"
    g = t[kind]
    if not isinstance(g, dict):
        raise rd.fail(w, f"must be a table, got {g!r}")
    if kind == "line":
        rd.keys(g, {"start", "end", "nelems"}, w)
        for k in ("start", "end"):
            rd._get(g, k, w, None)
        start, end = rd.vector(g, "start", w), rd.vector(g, "end", w)
        n = rd.integer(g, "nelems", w, minimum=1)
        with rd.guard(w):
            return line_mesh(start, end, n)
    if kind == "arc":
        rd.keys(g, {"radius", "angle", "nelems", "start", "tangent", "normal"}, w)
        opt = {k: rd.vector(g, k, w) for k in ("start", "tangent", "normal") if k in g}
        args = (rd.number(g, "radius", w, positive=True),
                rd.number(g, "angle", w, positive=True), rd.integer(g, "nelems", w, minimum=1))
        with rd.guard(w):
            return arc_mesh(*args, **opt)
    if kind == "helix":
        rd.keys(g, {"radius", "pitch", "turns", "nelems", "axis", "center", "radial"}, w)
        opt = {k: rd.vector(g, k, w) for k in ("axis", "center", "radial") if k in g}
        args = (rd.number(g, "radius", w, positive=True), rd.number(g, "pitch", w),
                rd.number(g, "turns", w, positive=True), rd.integer(g, "nelems", w, minimum=1))
        with rd.guard(w):
            return helix_mesh(*args, **opt)
    rd.keys(g, {"file", "group"}, w)
    from .mesh.files import load_mesh

    file = rd.base / rd.string(g, "file", w)
    if not file.is_file():
        raise rd.fail(f"{w}.file", f"mesh file {file} not found")
    group = rd.string(g, "group", w, default=False) or None
    try:
        return load_mesh(file, subdomain=group)
    except Exception as err:  # meshio raises many kinds of errors
        key = f"{w}.group" if group is not None and group in str(err) else f"{w}.file"
        raise rd.fail(key, f"{type(err).__name__}: {err}" if not isinstance(err, ValueError)
                      else str(err)) from err


def _stiffness(rd: _Reader, t: dict, where: str) -> float | list[float]:
    k = rd._get(t, "k", where, None)
    if isinstance(k, list):
        if len(k) != 3:
            raise rd.fail(f"{where}.k", f"must be a number or a list of 3 numbers, got {k!r}")
        values = rd.vector(t, "k", where)
        if any(v < 0 for v in values):
            raise rd.fail(f"{where}.k", f"must not be negative, got {k!r}")
        return values
    return rd.number(t, "k", where, nonnegative=True)


def _law(rd: _Reader, t: Any, where: str):
    rd.keys(t, _LAW, where)
    kind = rd.string(t, "kind", where, set(_LAW_KINDS))
    rd.only(t, _LAW_KINDS[kind], where, f'kind = "{kind}"')
    k = _stiffness(rd, t, where)
    with rd.guard(f"{where}.k"):
        if kind == "linear":
            law = _laws.Linear(k)
        else:
            cls = _laws.TanhAdhesive if kind == "tanh" else _laws.TanhDamage
            law = cls(k, rd.number(t, "d0", where, positive=True),
                      rd.number(t, "w", where, positive=True))
    if "unilateral" in t:
        w = f"{where}.unilateral"
        u = rd.keys(t["unilateral"], {"k", "component", "sign"}, w)
        uk = rd.number(u, "k", w, positive=True)
        comp = rd.integer(u, "component", w, 2, minimum=0, maximum=2)
        sign = rd.integer(u, "sign", w, 1)
        if sign not in (1, -1):
            raise rd.fail(f"{w}.sign", f"must be 1 or -1, got {sign}")
        with rd.guard(w):
            law = _laws.Unilateral(law, uk, comp, sign)
    return law


def _index(rd: _Reader, value: Any, size: int, what: str, key: str) -> int:
    """An index of an element or an interface point (negative: from the end)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise rd.fail(key, f"{what} {value!r} is not an integer index")
    if not -size <= value < size:
        raise rd.fail(key, f"{what} {value} out of range for {size} {what}s (0..{size - 1}, "
                           f"or -{size}..-1 from the end)")
    return value % size


def _node(rd: _Reader, beam: Beam, value: Any, key: str) -> int:
    """A node of a beam: a boundary name or an index (negative: from the end)."""
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise rd.fail(key, f"must be a boundary name or a node index, got {value!r}")
    try:
        return beam._node(value, beam.label())
    except _checks.InputError as err:
        raise rd.fail(key, str(err)) from None


def _region(rd: _Reader, value: Any, beam: Beam, key: str):
    from .interface.interfaces import Region

    ok = isinstance(value, str) or (isinstance(value, list) and value and (
        all(isinstance(v, str) for v in value)
        or all(_checks.is_real(v) for v in value)
        or all(isinstance(v, list) and all(_checks.is_real(c) for c in v) for v in value)))
    if not ok:
        raise rd.fail(key, "must be a mesh tag, a list of tags, a [start, end] interval or a "
                           f"list of intervals, got {value!r}")
    if isinstance(value, list) and _checks.is_real(value[0]) and len(value) != 2:
        raise rd.fail(key, f"an interval is [start, end], got {value!r}")
    try:
        region = Region.coerce(value, "region")
        region.check(beam, "region")
    except _checks.InputError as err:
        raise rd.fail(key, str(err).replace("region: ", "", 1)) from None
    return region


def _offset(rd: _Reader, t: dict, key: str, where: str) -> list[float] | None:
    if key not in t:
        return None
    v = t[key]
    if not isinstance(v, list) or len(v) not in (2, 3):
        raise rd.fail(f"{where}.{key}", "must be a list of 2 (section plane) or 3 numbers, "
                                        f"got {v!r}")
    return rd.vector(t, key, where, len(v))


def _solver(rd: _Reader, s: dict) -> tuple[str, dict[str, Any]]:
    from .solvers.path import ArcLengthSettings
    from .solvers.settings import NewtonSettings

    method = rd.string(s, "method", "solver", {"newton", "arc-length"}, "newton")
    rd.only(s, _NEWTON if method == "newton" else _ARC, "solver", f'method = "{method}"')
    opts: dict[str, Any] = {}
    for k in ("steps", "max_steps", "max_iterations"):
        if k in s:
            opts[k] = rd.integer(s, k, "solver", minimum=1)
    for k in ("initial_increment", "max_arc_length", "max_load_factor"):
        if k in s:
            opts[k] = rd.number(s, k, "solver", positive=True)
    if "constraint" in s:
        opts["constraint"] = rd.string(s, "constraint", "solver",
                                       {"cylindrical", "normal-plane"})
    if "tol" in s:
        from .solvers.adaptive import RefinementSettings

        opts["tol"] = rd.number(s, "tol", "solver", positive=True)
        budget = {k: rd.integer(s, k, "solver", minimum=low)
                  for k, low in (("max_rounds", 0), ("max_elements", 1)) if k in s}
        opts["refinement"] = RefinementSettings(**budget)
    else:
        for k in ("max_rounds", "max_elements"):
            if k in s:
                raise rd.fail(f"solver.{k}", "the budget of tol: give solver.tol too")
    newton = {k: v for k, v in opts.items() if k == "max_iterations"}
    arc = {k: v for k, v in opts.items() if k in ArcLengthSettings.__dataclass_fields__}
    try:
        NewtonSettings(**newton)
        if method == "arc-length":
            ArcLengthSettings(**arc)
    except _checks.InputError as err:
        named = [k for k in opts if k in str(err)]
        raise rd.fail(f"solver.{named[0]}" if named else "solver", str(err)) from None
    return method, opts


def _output(rd: _Reader, o: dict, path: Path) -> dict[str, Any]:
    w = "output"
    folder = Path(rd.string(o, "folder", w, default=f"out/{path.stem}"))
    if not folder.is_absolute():
        folder = Path.cwd() / folder
    out: dict[str, Any] = {
        "folder": folder,
        "vtk": rd.boolean(o, "vtk", w, True),
        "vtk_every": rd.integer(o, "every", w, 1, minimum=1),
        "deformed": rd.boolean(o, "deformed", w, False),
        "checkpoint_every": rd.integer(o, "checkpoint_every", w, 10, minimum=1),
        "vtk_steps": "all",
    }
    if "steps" in o:
        if "every" in o:
            raise rd.fail("output.steps", "give either every or steps, not both")
        v = o["steps"]
        if isinstance(v, str):
            out["vtk_steps"] = rd.string(o, "steps", w, {"all", "last"})
        elif isinstance(v, list) and v:
            steps = [rd.check(f"output.steps[{i}]", _checks.integer, s, minimum=0)
                     for i, s in enumerate(v)]
            if len(set(steps)) != len(steps):
                raise rd.fail("output.steps", f"lists a step twice: {v!r}")
            out["vtk_steps"] = tuple(sorted(steps))
        else:
            raise rd.fail("output.steps",
                          f'must be a non-empty list of step numbers, "all" or "last", got {v!r}')
    return out


def _stem(rd: _Reader, value: Any, key: str) -> str:
    if not isinstance(value, str) or not _STEM.match(value):
        raise rd.fail(key, "must be a file stem of letters, digits, '_', '.' and '-' (not "
                           f"starting with '.' or '-'), got {value!r}")
    return value


def _components(rd: _Reader, t: dict, where: str) -> list[int] | None:
    if "components" not in t:
        return None
    v = t["components"]
    key = f"{where}.components"
    items = v if isinstance(v, list) else [v]
    if not items:
        raise rd.fail(key, "is empty")
    out = [rd.check(key, _checks.integer, c, minimum=1, maximum=3) for c in items]
    if len(set(out)) != len(out):
        raise rd.fail(key, f"lists a component twice: {v!r}")
    return out


def _recorders(rd: _Reader, data: dict, beams: dict[str, Beam], model: Model,
               comp: Any, layer) -> list[Recorder]:
    out: list[Recorder] = []
    names: dict[str, str] = {}
    for i, t in enumerate(rd.tables(data, "recorders")):
        where = f"recorders[{i}]"
        rd.keys(t, _RECORDER, where)
        kind = rd.string(t, "kind", where, set(_RECORDER_KINDS))
        rd.only(t, _RECORDER_KINDS[kind], where, f'kind = "{kind}"')
        if "name" in t:
            _stem(rd, t["name"], f"{where}.name")
        name = t.get("name")
        comps = _components(rd, t, where)
        at = t.get("at", "all")
        key_at = f"{where}.at"
        if kind == "interface":
            if not model.interfaces:
                raise rd.fail(f"{where}.kind", "the scene has no interfaces")
            n = len(model.interfaces)
            index = rd.integer(t, "interface", where, 0 if n == 1 else None,
                               minimum=0, maximum=n - 1)
            quantity = rd.string(t, "quantity", where, set(INTERFACE_QUANTITIES))
            if quantity == "bond" and comps is not None:
                raise rd.fail(f"{where}.components", "the bond state has one value per point")
            npoints = comp.interfaces[index].npoints
            if at == "all":
                points = list(range(npoints))
            elif isinstance(at, list) and at:
                points = [_index(rd, p, npoints, "point", key_at) for p in at]
                if len(set(points)) != len(points):
                    raise rd.fail(key_at, f"lists a point twice: {at!r}")
            else:
                raise rd.fail(key_at, f'must be "all" or a non-empty list of point indices '
                                      f"(0..{npoints - 1}), got {at!r}")
            summary = rd.boolean(t, "summary", where, False)
            with rd.guard(where):
                rec: Recorder = InterfaceRecorder(model, index, quantity, points, comps,
                                                  summary, name)
        else:
            beam = layer(t, where)
            if kind == "node":
                quantity = rd.string(t, "quantity", where, set(NODE_QUANTITIES))
            elif kind == "element":
                quantity = rd.string(t, "quantity", where, set(ELEMENT_QUANTITIES))
            else:
                quantity = rd.string(t, "quantity", where, set(REACTION_QUANTITIES), "force")
            items = at if isinstance(at, list) else [at]
            if not items:
                raise rd.fail(key_at, "is empty")
            if kind == "element":
                if at == "all":
                    where_at: list[Any] = list(range(beam.nelems))
                else:
                    where_at = [_index(rd, e, beam.nelems, "element", key_at) for e in items]
                    if len(set(where_at)) != len(where_at):
                        raise rd.fail(key_at, f"lists an element twice: {at!r}")
            else:
                supported = sorted({s.node for s in model.supports if s.beam is beam})
                if at == "all":
                    where_at = list(range(beam.nnodes)) if kind == "node" else supported
                else:
                    nodes = [_node(rd, beam, v, key_at) for v in items]
                    if len(set(nodes)) != len(nodes):
                        raise rd.fail(key_at, f"lists a node twice: {at!r}")
                    if kind == "reaction":
                        for v, n in zip(items, nodes):
                            if n not in supported:
                                raise rd.fail(key_at, f"node {v!r} of layer {beam.name!r} has "
                                                      f"no support (supported: {supported})")
                    where_at = items
                if not where_at:
                    raise rd.fail(f"{where}.layer", f"layer {beam.name!r} has no support")
            if name is None and at == "all":
                name = f"{beam.name}_{'reaction_' if kind == 'reaction' else ''}{quantity}_all"
            with rd.guard(key_at):
                if kind == "node":
                    rec = NodeRecorder(beam, where_at, quantity, comps, name)
                elif kind == "element":
                    rec = ElementRecorder(beam, where_at, quantity, comps, name)
                else:
                    rec = ReactionRecorder(model, beam, where_at, quantity, comps, name)
        if rec.name == "steps":
            raise rd.fail(f"{where}.name", "'steps' is the file of the steps recorder")
        if rec.name in names:
            raise rd.fail(f"{where}.name", f"recorder name {rec.name!r} is used twice (also "
                                           f"{names[rec.name]}); give each recorder a name")
        names[rec.name] = where
        out.append(rec)
    return out


def _curve(rd: _Reader, data: dict, model: Model, beams: dict[str, Beam], layer,
           recorders: list[Recorder]) -> CurveRecorder | None:
    prescribed = [s for s in model.supports if s.displacement is not None]
    v = data.get("curve")
    if v is False:
        return None
    if v is None:
        if len(prescribed) != 1:
            return None
        t: dict[str, Any] = {}
    elif isinstance(v, dict):
        t = rd.keys(v, _CURVE, "curve")
    else:
        raise rd.fail("curve", f"must be a table ([curve]) or false, got {v!r}")
    if ("layer" in t) != ("at" in t):
        raise rd.fail("curve.at" if "layer" in t else "curve.layer",
                      "missing (give both layer and at)")
    if "layer" in t:
        beam = layer(t, "curve")
        node = _node(rd, beam, t["at"], "curve.at")
        here = [s for s in prescribed if s.beam is beam and s.node == node]
        if not here:
            raise rd.fail("curve.at", f"no prescribed displacement at node {t['at']!r} of "
                                      f"layer {beam.name!r}")
        sup = here[0]
    else:
        if len(prescribed) != 1:
            raise rd.fail("curve.layer", f"missing (the scene has {len(prescribed)} supports "
                                         "with a prescribed displacement)")
        sup = prescribed[0]
    disp = np.asarray(sup.displacement, dtype=float)
    free = ~np.isfinite(disp)
    if "component" in t:
        c = rd.integer(t, "component", "curve", minimum=1, maximum=3) - 1
        if free[c]:
            raise rd.fail("curve.component", f"component {c + 1} of the displacement at node "
                                             f"{sup.node} of layer {sup.beam.name!r} is free")
    else:
        c = int(np.argmax(np.where(free, -1.0, np.abs(np.nan_to_num(disp)))))
    sign = -1 if disp[c] < 0 else 1
    name = _stem(rd, t["name"], "curve.name") if "name" in t else "curve"
    if name == "steps" or name in {r.name for r in recorders}:
        raise rd.fail("curve.name", f"{name!r} is already the name of a recorder")
    label = t.get("at", sup.node)
    with rd.guard("curve"):
        return CurveRecorder(sup.beam, label, c + 1, sign, name)


def _read(path: Path) -> dict:
    if not path.is_file():
        raise SceneError(f"{path}: scene file not found")
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as err:
        raise SceneError(f"{path}: not UTF-8 text: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {' '.join(str(err).split())}") from err
    except OSError as err:
        raise SceneError(f"{path}: cannot be read: {err}") from err


def _moves_something(model: Model) -> bool:
    """Whether a load or a prescribed motion of the model is not zero."""
    loads = [*model.point_loads, *model.distributed_loads]
    if any(np.any(ld.force != 0) or np.any(ld.moment != 0) for ld in loads):
        return True
    for sup in model.supports:
        for v in (sup.displacement, sup.rotation):
            if v is not None and np.any(np.nan_to_num(np.asarray(v, dtype=float)) != 0):
                return True
    return False


def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read and check a scene file; build its model (nothing is solved).

    Parameters
    ----------
    path : str or Path
        The TOML scene file; mesh files are found relative to it.
    overrides : sequence of str
        ``"dotted.key=value"`` changes of the scene data, applied before
        anything is checked (:func:`apply_overrides`).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        Naming the file, the key and the problem: unknown keys, wrong types,
        missing mesh files, physical groups not found, interfaces whose
        layers never come within reach, supports that leave a mechanism,
        bad solver controls, outputs or recorders, bad overrides.

    Examples
    --------
    >>> load_scene("no/such/scene.toml")
    Traceback (most recent call last):
    ...
    skfem_reissner.scene.SceneError: no/such/scene.toml: scene file not found
    """
    if not isinstance(path, (str, Path)):
        raise SceneError(f"{path!r}: the scene must be a file path")
    path = Path(path)
    return _build(_Reader(path), _read(path), path, overrides)


def scene_from_dict(data: dict, base: str | Path, name: str = "scene",
                    overrides: Sequence[str] = ()) -> Scene:
    """Check a scene given as parsed TOML data; build its model (nothing is solved).

    The same checks as :func:`load_scene`, for scene data that are not in a
    file (e.g. made by a program).

    Parameters
    ----------
    data : dict
        The scene as :func:`tomllib.loads` gives it (not changed).
    base : str or Path
        The folder that mesh files (``layers.*.mesh.file``) are relative to.
    name : str
        The scene's name: the start of error messages, the stem of the
        default output folder ``out/<name>`` and of the ``.vtu`` files;
        ``Scene.path`` is ``base / name``.
    overrides : sequence of str
        ``"dotted.key=value"`` changes applied first (:func:`apply_overrides`).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        ``"<name>: <key>: <problem>"``, as :func:`load_scene`.

    Examples
    --------
    >>> data = {"sections": {"s": {"kind": "circle", "radius": 0.1, "E": 2.1e5, "nu": 0.3}},
    ...         "layers": [{"name": "beam", "section": "s",
    ...                     "line": {"start": [0, 0, 0], "end": [1, 0, 0], "nelems": 4}}],
    ...         "supports": [{"layer": "beam", "at": "start", "type": "clamp"}],
    ...         "loads": [{"layer": "beam", "at": "end", "force": [0, 0, -1.0]}]}
    >>> scene = scene_from_dict(data, ".", "rod", ["layers.0.line.nelems=6"])
    >>> scene.model.beams[0].nelems, scene.folder.name, scene.path.name
    (6, 'rod', 'rod')
    >>> scene_from_dict(data, ".", "rod", ["solver.steps=0"])
    Traceback (most recent call last):
    ...
    skfem_reissner.scene.SceneError: rod: solver.steps: must be an integer >= 1, got 0
    """
    if not isinstance(data, dict):
        raise SceneError(f"{name}: the scene data must be a dict (parsed TOML), got "
                         f"{type(data).__name__}")
    return _build(_Reader(Path(name), Path(base)), data, Path(base) / name, overrides)


def _build(rd: _Reader, data: dict, path: Path, overrides: Sequence[str]) -> Scene:
    """The checked scene of TOML data (``rd`` names it in messages; ``path`` is Scene.path)."""
    data = apply_overrides(data, overrides, rd.path)
    rd.keys(data, _TOP, "")
    solver = rd.table(data, "solver")
    rd.keys(solver, _SOLVER, "solver")
    method, solver_options = _solver(rd, solver)
    output = rd.table(data, "output")
    rd.keys(output, _OUTPUT, "output")
    out = _output(rd, output, path)
    sections = {}
    for name, t in rd.table(data, "sections").items():
        sections[name] = _section(rd, name, t)
    if "layers" not in data:
        raise rd.fail("layers", "missing: give at least one [[layers]] table")
    layers = rd.tables(data, "layers")
    if not layers:
        raise rd.fail("layers", "give at least one [[layers]] table")
    beams: dict[str, Beam] = {}
    for i, t in enumerate(layers):
        where = f"layers[{i}]"
        rd.keys(t, _LAYER, where)
        name = rd.string(t, "name", where)
        if not _STEM.match(name):
            raise rd.fail(f"{where}.name", "must be made of letters, digits, '_', '.' and '-' "
                                           f"(not starting with '.' or '-'), got {name!r}")
        if name in beams:
            raise rd.fail(f"{where}.name", f"layer {name!r} defined twice")
        sec = rd.string(t, "section", where)
        if sec not in sections:
            raise rd.fail(f"{where}.section", f"unknown section {sec!r} "
                          f"(defined: {sorted(sections)})")
        mesh = _mesh(rd, t, where)
        opt: dict[str, Any] = {}
        if "reference" in t:
            opt["reference"] = rd.vector(t, "reference", where)
        if "twist" in t:
            tw = t["twist"]
            n = mesh.p.shape[1]
            if isinstance(tw, list):
                if len(tw) != n:
                    raise rd.fail(f"{where}.twist", f"must be a number or a list of {n} numbers "
                                                    f"(one per node), got {len(tw)} values")
                opt["twist"] = np.array(rd.vector(t, "twist", where, n))
            else:
                opt["twist"] = rd.number(t, "twist", where)
        with rd.guard(where):
            beams[name] = Beam(mesh, sections[sec], name=name, **opt)
    model = Model(list(beams.values()))

    def layer(t, where, key="layer"):
        v = rd.string(t, key, where)
        if v not in beams:
            raise rd.fail(f"{where}.{key}", f"unknown layer {v!r} (defined: {sorted(beams)})")
        return beams[v]

    for i, t in enumerate(rd.tables(data, "supports")):
        where = f"supports[{i}]"
        rd.keys(t, _SUPPORT, where)
        b = layer(t, where)
        kind = rd.string(t, "type", where, set(_SUPPORT_TYPES))
        rd.only(t, {"layer", "at", "type"} | _SUPPORT_TYPES[kind], where, f'type = "{kind}"')
        at = _node(rd, b, rd._get(t, "at", where, None), f"{where}.at")
        with rd.guard(where):
            if kind == "clamp":
                model.clamp(b, at)
            elif kind == "pin":
                model.pin(b, at)
            elif kind == "fix":
                dofs = rd._get(t, "dofs", where, None)
                items = dofs if isinstance(dofs, list) else [dofs]
                if not items or not all(isinstance(d, str) and d in DOF_NAMES for d in items):
                    raise rd.fail(f"{where}.dofs", f"must be dof names from {list(DOF_NAMES)}, "
                                                   f"got {dofs!r}")
                if len(set(items)) != len(items):
                    raise rd.fail(f"{where}.dofs", f"lists a dof twice: {dofs!r}")
                model.fix(b, at, items)
            else:
                if "displacement" not in t and "rotation" not in t:
                    raise rd.fail(f"{where}.displacement",
                                  "missing (prescribe needs a displacement and/or a rotation)")
                disp = (rd.vector(t, "displacement", where, allow_none=True)
                        if "displacement" in t else None)
                if disp is not None and all(d is None for d in disp):
                    raise rd.fail(f"{where}.displacement", "every component is free")
                rotv = rd.vector(t, "rotation", where) if "rotation" in t else None
                model.prescribe(b, at, displacement=disp, rotation=rotv)
    for i, t in enumerate(rd.tables(data, "loads")):
        where = f"loads[{i}]"
        rd.keys(t, _LOAD, where)
        b = layer(t, where)
        point = "force" in t or "moment" in t
        if not point and not ("distributed_force" in t or "distributed_moment" in t):
            raise rd.fail(f"{where}.force", "missing (give force, moment, distributed_force "
                                            "or distributed_moment)")
        if point:
            at = _node(rd, b, rd._get(t, "at", where, None), f"{where}.at")
        elif "at" in t:
            raise rd.fail(f"{where}.at", "a distributed load acts on the whole layer (no at)")
        if "follower" in t and "force" not in t:
            raise rd.fail(f"{where}.follower", "only for a force")
        follower = rd.boolean(t, "follower", where, False)
        vectors = {k: rd.vector(t, k, where) for k in
                   ("force", "moment", "distributed_force", "distributed_moment") if k in t}
        with rd.guard(where):
            if "force" in vectors:
                model.force(b, at, vectors["force"], follower=follower)
            if "moment" in vectors:
                model.moment(b, at, vectors["moment"])
            if "distributed_force" in vectors:
                model.distributed_force(b, vectors["distributed_force"])
            if "distributed_moment" in vectors:
                model.distributed_moment(b, vectors["distributed_moment"])
    itf_names: set = set()
    for i, t in enumerate(rd.tables(data, "interfaces")):
        where = f"interfaces[{i}]"
        rd.keys(t, _INTERFACE, where)
        a = layer(t, where, "a")
        if "law" not in t:
            raise rd.fail(f"{where}.law", "missing")
        law = _law(rd, t["law"], f"{where}.law")
        region = _region(rd, t["region"], a, f"{where}.region") if "region" in t else None
        order = rd.integer(t, "order", where, 2, minimum=1, maximum=8)
        itf_name = _stem(rd, t["name"], f"{where}.name") if "name" in t else None
        if itf_name is not None and itf_name in itf_names:
            raise rd.fail(f"{where}.name", f"interface {itf_name!r} defined twice")
        itf_names.add(itf_name)
        if "b" in t:
            b = layer(t, where, "b")
            if b is a:
                raise rd.fail(f"{where}.b", f"layer {a.name!r} is also a: an interface joins "
                                            "two layers (leave out b for a foundation)")
            if "offset" in t:
                raise rd.fail(f"{where}.offset", "only for a foundation (no b): "
                                                 "use offset_a and offset_b")
            frame = rd.string(t, "frame", where, {"global", "interface"}, "global")
            cutoff = rd.number(t, "cutoff", where, positive=True) if "cutoff" in t else None
            off_a, off_b = _offset(rd, t, "offset_a", where), _offset(rd, t, "offset_b", where)
            with rd.guard(where):
                model.interface(a, b, law, offset_a=off_a, offset_b=off_b, region=region,
                                frame=frame, cutoff=cutoff, order=order, name=itf_name)
        else:
            for k in ("offset_a", "offset_b", "frame", "cutoff"):
                if k in t:
                    raise rd.fail(f"{where}.{k}", "only for an interface between two layers "
                                                  "(give b); a foundation takes offset")
            off = _offset(rd, t, "offset", where)
            with rd.guard(where):
                model.foundation(a, law, region=region, offset=off, order=order,
                                 name=itf_name)
    if not _moves_something(model):
        raise rd.fail("loads", "the scene has no loads and no prescribed displacements or "
                               "rotations other than zero: nothing to solve")
    # compile: pairs the interfaces, checks regions and mechanisms before solving
    from .solvers.system import DiscreteSystem, MechanismError, _mechanism_message

    try:
        comp = DiscreteSystem(model)
    except ValueError as err:
        key = "interfaces" if "interface" in str(err) or "tag" in str(err) else "model"
        raise rd.fail(key, str(err)) from err
    msg = _mechanism_message(model, comp)
    if msg:
        raise rd.fail("supports", msg) from MechanismError(msg)
    recorders: list[Recorder] = [StepsRecorder(model)]
    recorders += _recorders(rd, data, beams, model, comp, layer)
    curve = _curve(rd, data, model, beams, layer, recorders)
    if "tol" in solver_options:
        from .solvers.adaptive import carry_recorder

        for i, rec in enumerate(recorders[1:]):
            try:
                carry_recorder(rec, model, model)
            except _checks.InputError as err:
                raise rd.fail(f"recorders[{i}]", f"{err} (solver.tol refines the meshes)"
                              ) from None
    return Scene(path, model, beams, solver, output, method=method,
                 solver_options=solver_options, folder=out["folder"], vtk=out["vtk"],
                 vtk_every=out["vtk_every"], vtk_steps=out["vtk_steps"],
                 deformed=out["deformed"], checkpoint_every=out["checkpoint_every"],
                 recorders=recorders, curve=curve,
                 text=json.dumps(data, sort_keys=True, default=str),
                 overrides=tuple(overrides))


def refined_scene(scene: Scene) -> Scene:
    """A scene with ``[solver] tol`` on the meshes that meet it.

    The refinement rounds (:mod:`skfem_reissner.solvers.adaptive`) run unstreamed;
    the scene returned has the refined model, its layers, recorders and
    curve carried over (nodes named by index keep naming the same point),
    ``solver_options`` without ``tol`` and ``refinement`` set, so that
    running it streams the final solve (the last round's solve once more).
    A scene without ``tol`` is returned as it is.
    """
    if "tol" not in scene.solver_options:
        return scene
    from dataclasses import replace as _replace

    from .solvers.adaptive import carry_recorder
    from .solvers.newton import solve
    from .solvers.path import solve_path

    opts = dict(scene.solver_options)
    solver = solve if scene.method == "newton" else solve_path
    curve = scene.curve
    if curve is not None and scene.method == "arc-length":
        carried: dict[int, Any] = {}

        def monitor(point):  # the curve on whichever meshes the round solves
            c = carried.get(id(point.model))
            if c is None:
                c = carried[id(point.model)] = carry_recorder(curve, scene.model, point.model)
            return c.monitor(point)

        opts["monitor"] = monitor
    result = solver(scene.model, **opts)
    model = result.model
    opts.pop("tol")
    opts.pop("refinement", None)
    beams = dict(zip(scene.beams, model.beams))
    return _replace(scene, model=model, beams=beams, solver_options=opts,
                    recorders=[carry_recorder(r, scene.model, model) for r in scene.recorders],
                    curve=None if curve is None else carry_recorder(curve, scene.model, model),
                    refinement=result.refinement)


def run_scene(path: str | Path, progress=None, *, overrides: Sequence[str] = (),
              resume: bool = False, stop=None) -> tuple[Any, dict[str, Path]]:
    """Load, solve and write a scene; returns the result and the files written.

    The outputs stream into ``scene.folder`` as the solver goes (see
    :mod:`skfem_reissner.runs`): an interrupted or failed run keeps every
    converged step. ``progress(step, load_factor, iterations)`` is called
    after each step; ``overrides`` are ``"dotted.key=value"`` items
    (:func:`apply_overrides`); ``resume`` continues the last checkpoint in
    the output folder; ``stop`` is a :class:`skfem_reissner.runs.StopRequest`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> text = "\\n".join([
    ...     '[sections.s]', 'kind = "circle"', 'radius = 0.01', 'E = 2e11', 'nu = 0.3',
    ...     '[[layers]]', 'name = "rod"', 'section = "s"',
    ...     'line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }',
    ...     '[[supports]]', 'layer = "rod"', 'at = "start"', 'type = "clamp"',
    ...     '[[loads]]', 'layer = "rod"', 'at = "end"', 'force = [0, -10.0, 0]'])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     scene = Path(tmp) / "rod.toml"
    ...     _ = scene.write_text(text)
    ...     result, files = run_scene(scene, overrides=[
    ...         "output.vtk=false", f"output.folder={str(Path(tmp) / 'out')!r}"])
    ...     sorted(files), files["steps"].read_text().count("\\n")
    (['error_estimate', 'steps'], 3)
    >>> result.converged
    True
    """
    from .runs import execute, scene_spec

    class _Steps:
        def step(self, step, load_factor, iterations):
            if progress is not None:
                progress(step, load_factor, iterations)

        def note(self, text):
            log.info("%s", text)

    scene = load_scene(path, overrides)
    outcome = execute(scene_spec(scene), resume=resume, stop=stop, progress=_Steps())
    return outcome.result, outcome.files
