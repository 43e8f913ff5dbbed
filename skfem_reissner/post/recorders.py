"""Recorders: chosen quantities of a solution, one row per stored step.

A recorder names a CSV file (``<folder>/<name>.csv``), says which value
columns it writes (:meth:`Recorder.columns`) and computes one row of them
for a stored step of a :class:`~skfem_reissner.solvers.result.Result`
(:meth:`Recorder.values`). The run writer puts the columns ``step`` and
``load_factor`` in front (:meth:`Recorder.header`, :meth:`Recorder.row`).

The recorders:

* :class:`StepsRecorder` -- Newton iterations and the reaction (force and
  moment, global basis) of every support: the file ``steps.csv``.
* :class:`NodeRecorder` -- ``displacement`` (from the initial position),
  ``rotation`` (the rotation vector from the initial frame, global basis,
  the shortest one: angle at most pi) or ``position`` of chosen nodes.
* :class:`ElementRecorder` -- ``strain`` (Gamma), ``curvature`` (kappa),
  ``force`` and ``moment`` (stress resultants) at mid-element, all in the
  material basis of the element.
* :class:`InterfaceRecorder` -- ``gap``, ``traction`` (the interface's
  basis: global, or the interface frame of layer A) or ``bond`` of an
  interface at chosen integration points, or summarised: the minimum,
  maximum and mean over the chosen points of each component. The bond
  state is the law's history when the law has one (e.g. the largest
  distance reached by a damage law: column ``history``), else the law's
  ``bond_factor(gap, history)`` (1 bonded, 0 broken: column
  ``bond_factor``), else 1.
* :class:`ReactionRecorder` -- ``force`` or ``moment`` of the reaction at
  supported nodes (what the support exerts on the beam, global basis).
* :class:`CurveRecorder` -- the force--displacement curve of a support with
  a prescribed displacement, two columns ``displacement`` and ``force``.

Column names say what, where and in which basis:
``lower@end:displacement_global_1``, ``lower@e3:strain_material_2``,
``interface0@p5:gap_interface_1``, ``interface0:traction_global_3_max``,
``upper@end:reaction_force_global_1``. Components are numbered from 1.

In a scene file (:mod:`skfem_reissner.scene`) a recorder is a
``[[recorders]]`` table:

.. code-block:: toml

    [[recorders]]
    name = "tip"               # optional; file stem, default from the rest
    kind = "node"              # node | element | interface | reaction
    layer = "lower"            # node, element, reaction
    at = ["end", 10]           # nodes (names or indices) / elements / "all"
    quantity = "displacement"  # node: displacement | rotation | position
                               # element: strain | curvature | force | moment
                               # interface: gap | traction | bond
                               # reaction: force | moment
    components = [1, 2, 3]     # optional, 1-based (not for bond)

    [[recorders]]
    kind = "interface"
    interface = 0              # index of the [[interfaces]] table
    at = "all"                 # or point indices [0, 5, 9]
    quantity = "gap"
    summary = true             # min / max / mean over the points

and the force--displacement curve is a ``[curve]`` table (see
:mod:`skfem_reissner.scene`).

Examples
--------
>>> import skfem_reissner as sr
>>> section = sr.Section(1e6, 1e6, 1e6, 1, 1, 1)
>>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 8), section, name="b")
>>> model = sr.Model([beam])
>>> model.clamp(beam, "start")
>>> model.force(beam, "end", [0.0, 1e-3, 0.0])  # tip deflection F L^3 / (3 EI)
>>> tip = NodeRecorder(beam, ["end"], "displacement", components=[2])
>>> tip.name, tip.header()
('b_displacement_end', ['step', 'load_factor', 'b@end:displacement_global_2'])
>>> result = sr.solve(model)
>>> row = tip.row(result, 1)
>>> row[0], row[1], round(row[2] / (1e-3 / 3), 2)
(1, 1.0, 1.0)
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks
from ..math import rotations as rot
from ..model import Beam, Model

__all__ = [
    "CurveRecorder",
    "ElementRecorder",
    "InterfaceRecorder",
    "NodeRecorder",
    "ReactionRecorder",
    "Recorder",
    "StepsRecorder",
    "error_estimate_rows",
    "plot_curve",
]

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")

NODE_QUANTITIES = ("displacement", "rotation", "position")
ELEMENT_QUANTITIES = ("strain", "curvature", "force", "moment")
INTERFACE_QUANTITIES = ("gap", "traction", "bond")
REACTION_QUANTITIES = ("force", "moment")
_ELEMENT_KEYS = {"strain": "strain_material", "curvature": "curvature_material",
                 "force": "force_mid_material", "moment": "moment_mid_material"}


def _file_stem(name: str, what: str = "name") -> str:
    """A recorder name usable as a file stem (letters, digits, ``_ . -``)."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise _checks.InputError(
            f"{what} must be a file stem of letters, digits, '_', '.' and '-' (not starting "
            f"with '.' or '-'), got {name!r}")
    return name


def _components(components: Any, n: int = 3, what: str = "components") -> tuple[int, ...]:
    """1-based component numbers, each at most once, as 0-based indices."""
    if components is None:
        return tuple(range(n))
    items = [components] if _checks.is_real(components) or isinstance(
        components, (bool, np.bool_)) else components
    if isinstance(items, (str, bytes)) or not isinstance(items, (list, tuple)):
        raise _checks.InputTypeError(
            f"{what} must be a component number 1..{n} or a list of them, got {components!r}")
    if not items:
        raise _checks.InputError(f"{what} is empty")
    out = [_checks.integer(what, c, minimum=1, maximum=n) - 1 for c in items]
    if len(set(out)) != len(out):
        raise _checks.InputError(f"{what} lists a component twice: {list(items)!r}")
    return tuple(out)


def _label(beam: Beam) -> str:
    return beam.name if beam.name else "beam"


class Recorder:
    """A quantity of a solution written as one CSV row per stored step.

    Subclasses set :attr:`name` and implement :meth:`columns` and
    :meth:`values`.

    Attributes
    ----------
    name : str
        File stem: the recorder writes ``<folder>/<name>.csv``.
    """

    name: str = "recorder"

    def columns(self) -> list[str]:
        """Names of the value columns."""
        raise NotImplementedError

    def values(self, result: Any, step: int) -> list[float]:
        """The value columns at a stored step of ``result``."""
        raise NotImplementedError

    def header(self) -> list[str]:
        """The CSV header: ``step``, ``load_factor``, then :meth:`columns`."""
        return ["step", "load_factor", *self.columns()]

    def row(self, result: Any, step: int) -> list[float]:
        """A CSV row: the step, its load factor, then :meth:`values`."""
        return [step, float(result.load_factors[step]), *self.values(result, step)]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {len(self.columns())} columns)"


class StepsRecorder(Recorder):
    """Newton iterations and the reaction of every support (``steps.csv``).

    Columns ``iterations``, then for each support in the model's order
    ``<layer>@<node>:F1 .. F3, M1 .. M3`` (the reaction the support exerts on
    the beam, global basis; node as an index).

    Parameters
    ----------
    model : Model
    name : str
        File stem, default ``"steps"``.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 2), sr.Section(1, 1, 1, 1, 1, 1),
    ...                name="b")
    >>> model = sr.Model([beam])
    >>> model.clamp(beam, "start")
    >>> StepsRecorder(model).columns()[:3]
    ['iterations', 'b@0:F1', 'b@0:F2']
    """

    def __init__(self, model: Model, name: str = "steps") -> None:
        if not isinstance(model, Model):
            raise _checks.InputTypeError(
                f"StepsRecorder: model must be a Model, got {type(model).__name__}")
        self.name = _file_stem(name, "StepsRecorder: name")
        self.model = model
        self.supports = [(s.beam, s.node) for s in model.supports]

    def columns(self) -> list[str]:
        """``iterations`` and six reaction components per support."""
        cols = ["iterations"]
        for beam, node in self.supports:
            cols += [f"{_label(beam)}@{node}:{c}" for c in ("F1", "F2", "F3", "M1", "M2", "M3")]
        return cols

    def values(self, result: Any, step: int) -> list[float]:
        """Iterations of the step and the reactions."""
        row = [int(result.iterations[step])]
        for beam, node in self.supports:
            row += [float(v) for v in result.reaction(beam, node, step)]
        return row


class NodeRecorder(Recorder):
    """Displacements, rotations or positions of chosen nodes of a beam.

    Parameters
    ----------
    beam : Beam
    nodes : sequence of int or str
        Node indices (negative ones from the end) or boundary names
        (``"start"``, ``"end"``, named mesh boundaries).
    quantity : {"displacement", "rotation", "position"}
        ``rotation``: the shortest rotation vector of ``q q0^-1`` (global
        basis; its angle is at most pi).
    components : sequence of int, optional
        1-based components, default all three.
    name : str, optional
        Default ``<beam>_<quantity>_<nodes>``.
    """

    def __init__(self, beam: Beam, nodes: Sequence[int | str], quantity: str,
                 components: Sequence[int] | None = None, name: str | None = None) -> None:
        self.beam, self.nodes, self.labels = _resolve(beam, nodes, "NodeRecorder: nodes",
                                                      beam.nnodes, "node")
        self.quantity = _checks.choice("NodeRecorder: quantity", quantity, NODE_QUANTITIES)
        self.components = _components(components, 3, "NodeRecorder: components")
        self.name = _file_stem(name if name is not None else
                               f"{_label(beam)}_{quantity}_{'-'.join(self.labels)}",
                               "NodeRecorder: name")

    def columns(self) -> list[str]:
        """``<beam>@<node>:<quantity>_global_<c>``."""
        return [f"{_label(self.beam)}@{lab}:{self.quantity}_global_{c + 1}"
                for lab in self.labels for c in self.components]

    def values(self, result: Any, step: int) -> list[float]:
        """The chosen components at each node."""
        if self.quantity == "displacement":
            v = result.displacements(self.beam, step)[:, self.nodes]
        elif self.quantity == "position":
            v = result.positions(self.beam, step)[:, self.nodes]
        else:
            q = result.quaternions(self.beam, step)[:, self.nodes]
            q0 = result.quaternions(self.beam, 0)[:, self.nodes]
            v = rot.to_rotation_vector(rot.multiply(q, rot.conjugate(q0)), shortest=True)
        return [float(v[c, j]) for j in range(len(self.nodes)) for c in self.components]


def _resolve(beam: Beam, where: Sequence[int | str], what: str, size: int,
             kind: str) -> tuple[Beam, list[int], list[str]]:
    """Indices and labels of nodes (names or indices) or elements (indices)."""
    if not isinstance(beam, Beam):
        raise _checks.InputTypeError(f"{what}: beam must be a Beam, got {type(beam).__name__}")
    if isinstance(where, (str, int, np.integer)) and not isinstance(where, bool):
        where = [where]
    if not isinstance(where, (list, tuple)) or not where:
        raise _checks.InputTypeError(
            f"{what} must be a non-empty list of {kind}s, got {where!r}")
    idx: list[int] = []
    labels: list[str] = []
    for w in where:
        if kind == "node":
            i = beam._node(w, what)
            lab = w if isinstance(w, str) else str(i)
        else:
            i = _checks.index(f"{what}: element", w, size)
            lab = f"e{i}"
        if i in idx:
            raise _checks.InputError(f"{what}: {kind} {i} is listed twice ({w!r})")
        idx.append(i)
        labels.append(lab)
    return beam, idx, labels


class ElementRecorder(Recorder):
    """Strains, curvatures, section forces or moments of chosen elements.

    Values at mid-element in the material basis (``strain`` Gamma,
    ``curvature`` kappa, ``force`` and ``moment`` the stress resultants);
    see :meth:`skfem_reissner.solvers.result.Result.element_results`.

    Parameters
    ----------
    beam : Beam
    elements : sequence of int
        Element indices (negative ones from the end).
    quantity : {"strain", "curvature", "force", "moment"}
    components : sequence of int, optional
        1-based, default all three.
    name : str, optional
        Default ``<beam>_<quantity>_e<i>-e<j>...``.
    """

    def __init__(self, beam: Beam, elements: Sequence[int], quantity: str,
                 components: Sequence[int] | None = None, name: str | None = None) -> None:
        if isinstance(elements, str):
            raise _checks.InputTypeError(
                f"ElementRecorder: elements must be element indices, got {elements!r}")
        self.beam, self.elements, self.labels = _resolve(
            beam, elements, "ElementRecorder: elements", beam.nelems, "element")
        self.quantity = _checks.choice("ElementRecorder: quantity", quantity,
                                       ELEMENT_QUANTITIES)
        self.components = _components(components, 3, "ElementRecorder: components")
        self.name = _file_stem(name if name is not None else
                               f"{_label(beam)}_{quantity}_{'-'.join(self.labels)}",
                               "ElementRecorder: name")

    def columns(self) -> list[str]:
        """``<beam>@e<i>:<quantity>_material_<c>``."""
        return [f"{_label(self.beam)}@{lab}:{self.quantity}_material_{c + 1}"
                for lab in self.labels for c in self.components]

    def values(self, result: Any, step: int) -> list[float]:
        """The chosen components at each element."""
        v = result.element_results(self.beam, step)[_ELEMENT_KEYS[self.quantity]]
        return [float(v[c, e]) for e in self.elements for c in self.components]


class InterfaceRecorder(Recorder):
    """Gaps, tractions or the bond state of an interface.

    Parameters
    ----------
    model : Model
    index : int
        Interface index (``model.interfaces``).
    quantity : {"gap", "traction", "bond"}
        ``gap`` and ``traction`` in the interface's basis (``global`` or
        ``interface``: the frame of layer A); ``bond``: the law's history if
        it has one (column ``history``), else ``law.bond_factor(gap,
        history)`` (column ``bond_factor``), else 1.
    points : sequence of int
        Integration points (indices into ``result.interface(index)``).
    components : sequence of int, optional
        1-based, default all three; not for ``bond``.
    summary : bool
        Columns ``..._min``, ``..._max``, ``..._mean`` over the points for
        each component instead of one column per point and component.
    name : str, optional
        Default ``interface<index>_<quantity>`` (and ``_summary``).
    """

    def __init__(self, model: Model, index: int, quantity: str, points: Sequence[int],
                 components: Sequence[int] | None = None, summary: bool = False,
                 name: str | None = None) -> None:
        if not isinstance(model, Model):
            raise _checks.InputTypeError(
                f"InterfaceRecorder: model must be a Model, got {type(model).__name__}")
        self.index = _checks.index("InterfaceRecorder: index", index, len(model.interfaces),
                                   "interface")
        spec = model.interfaces[self.index]
        self.law = spec.law
        self.basis = spec.frame
        self.quantity = _checks.choice("InterfaceRecorder: quantity", quantity,
                                       INTERFACE_QUANTITIES)
        if quantity == "bond":
            if components is not None:
                raise _checks.InputError(
                    "InterfaceRecorder: components: the bond state has one value per point")
            self.components: tuple[int, ...] = (0,)
            hist = self.law.initial_history(1)
            self.what = ("history" if hist is not None else "bond_factor")
        else:
            self.components = _components(components, 3, "InterfaceRecorder: components")
            self.what = f"{quantity}_{self.basis}"
        if isinstance(points, (str, bytes)) or not isinstance(points, (list, tuple, range)):
            raise _checks.InputTypeError(
                f"InterfaceRecorder: points must be a list of point indices, got {points!r}")
        self.points = [_checks.integer("InterfaceRecorder: point", p, minimum=0) for p in points]
        if not self.points:
            raise _checks.InputError("InterfaceRecorder: points is empty")
        if len(set(self.points)) != len(self.points):
            raise _checks.InputError("InterfaceRecorder: points lists a point twice")
        self.summary = _checks.boolean("InterfaceRecorder: summary", summary)
        default = f"interface{self.index}_{quantity}" + ("_summary" if self.summary else "")
        self.name = _file_stem(name if name is not None else default, "InterfaceRecorder: name")

    def _one(self, c: int) -> str:
        return self.what if self.quantity == "bond" else f"{self.what}_{c + 1}"

    def columns(self) -> list[str]:
        """``interface<i>@p<j>:<what>_<c>``, or ``interface<i>:<what>_<c>_min|max|mean``."""
        head = f"interface{self.index}"
        if self.summary:
            return [f"{head}:{self._one(c)}_{s}" for c in self.components
                    for s in ("min", "max", "mean")]
        return [f"{head}@p{p}:{self._one(c)}" for p in self.points for c in self.components]

    def _field(self, result: Any, step: int) -> np.ndarray:
        data = result.interface(self.index, step)
        if self.quantity in ("gap", "traction"):
            return np.asarray(data[self.quantity])
        gap = np.asarray(data["gap"])
        hist = data.get("history")
        if hist is not None:
            return np.asarray(hist, dtype=float).reshape(1, -1)
        factor = getattr(self.law, "bond_factor", None)
        if factor is None:
            return np.ones((1, gap.shape[1]))
        return np.asarray(factor(gap.T, hist), dtype=float).reshape(1, -1)

    def values(self, result: Any, step: int) -> list[float]:
        """The chosen components at the points, or their min / max / mean."""
        v = self._field(result, step)
        if max(self.points) >= v.shape[1]:
            raise _checks.InputIndexError(
                f"InterfaceRecorder {self.name!r}: point {max(self.points)} out of range for "
                f"{v.shape[1]} points of interface {self.index}")
        v = v[:, self.points]
        if self.summary:
            return [float(f(v[c])) for c in self.components for f in (np.min, np.max, np.mean)]
        return [float(v[c, j]) for j in range(len(self.points)) for c in self.components]


class ReactionRecorder(Recorder):
    """Reaction force or moment at supported nodes (global basis).

    The reaction is what the support exerts on the beam
    (:meth:`skfem_reissner.solvers.result.Result.reaction`).

    Parameters
    ----------
    model : Model
    beam : Beam
    nodes : sequence of int or str
        Nodes that carry a support.
    quantity : {"force", "moment"}
    components : sequence of int, optional
        1-based, default all three.
    name : str, optional
        Default ``<beam>_reaction_<quantity>_<nodes>``.
    """

    def __init__(self, model: Model, beam: Beam, nodes: Sequence[int | str], quantity: str,
                 components: Sequence[int] | None = None, name: str | None = None) -> None:
        self.beam, self.nodes, self.labels = _resolve(
            beam, nodes, "ReactionRecorder: nodes", beam.nnodes, "node")
        supported = {s.node for s in model.supports if s.beam is beam}
        for n, lab in zip(self.nodes, self.labels):
            if n not in supported:
                raise _checks.InputError(
                    f"ReactionRecorder: nodes: node {lab} of {beam.label()} has no support "
                    f"(supported nodes: {sorted(supported)})")
        self.quantity = _checks.choice("ReactionRecorder: quantity", quantity,
                                       REACTION_QUANTITIES)
        self.components = _components(components, 3, "ReactionRecorder: components")
        self.name = _file_stem(name if name is not None else
                               f"{_label(beam)}_reaction_{quantity}_{'-'.join(self.labels)}",
                               "ReactionRecorder: name")

    def columns(self) -> list[str]:
        """``<beam>@<node>:reaction_<quantity>_global_<c>``."""
        return [f"{_label(self.beam)}@{lab}:reaction_{self.quantity}_global_{c + 1}"
                for lab in self.labels for c in self.components]

    def values(self, result: Any, step: int) -> list[float]:
        """The chosen reaction components at each node."""
        shift = 0 if self.quantity == "force" else 3
        out = []
        for n in self.nodes:
            r = result.reaction(self.beam, n, step)
            out += [float(r[shift + c]) for c in self.components]
        return out


class CurveRecorder(Recorder):
    """Force--displacement curve of a support with a prescribed displacement.

    ``displacement`` is the displacement component ``component`` of the
    node, ``force`` the same component of the reaction (the force the
    support exerts on the beam), both taken along the direction in which
    the displacement is prescribed (multiplied by the sign of the
    prescribed component). A support that pulls (or pushes) the beam
    against its resistance so gives positive values: the force and the
    displacement point the same way.

    Parameters
    ----------
    beam : Beam
    node : int or str
    component : int
        1, 2 or 3.
    sign : {1, -1}
        The sign of the prescribed displacement component.
    name : str
        File stem, default ``"curve"``.
    """

    def __init__(self, beam: Beam, node: int | str, component: int, sign: int = 1,
                 name: str = "curve") -> None:
        self.beam, nodes, labels = _resolve(beam, [node], "CurveRecorder: node", beam.nnodes,
                                            "node")
        self.node, self.label = nodes[0], labels[0]
        self.component = _checks.integer("CurveRecorder: component", component, minimum=1,
                                         maximum=3) - 1
        self.sign = _checks.integer("CurveRecorder: sign", sign)
        if self.sign not in (1, -1):
            raise _checks.InputError(f"CurveRecorder: sign must be 1 or -1, got {sign}")
        self.name = _file_stem(name, "CurveRecorder: name")

    def columns(self) -> list[str]:
        """``displacement``, ``force``."""
        return ["displacement", "force"]

    def values(self, result: Any, step: int) -> list[float]:
        """Displacement and reaction along the prescribed direction."""
        u = result.displacements(self.beam, step)[self.component, self.node]
        f = result.reaction(self.beam, self.node, step)[self.component]
        return [float(self.sign * u), float(self.sign * f)]

    def monitor(self, point: Any) -> float:
        """The curve's force at a path point (``monitor=`` of
        :func:`skfem_reissner.solve_path`: its maxima are located between the
        path points)."""
        return float(self.sign * point.reaction(self.beam, self.node)[self.component])

    def located_peak(self, result: Any) -> tuple[float, float] | None:
        """(displacement, force) of the largest located maximum of the force
        (a result of a path followed with :meth:`monitor`), or None."""
        best = None
        for loc in getattr(result, "located_extrema", []):
            if loc.kind != "maximum" or loc.point is None:
                continue
            if best is None or loc.value > best[1]:
                u = loc.point.displacements(self.beam)[self.component, self.node]
                best = (float(self.sign * u), float(loc.value))
        return best

    def title(self) -> str:
        """A plot title: ``<beam>@<node>, direction <c>``."""
        return f"{_label(self.beam)}@{self.label}, direction {self.component + 1}"


def plot_curve(displacement: Sequence[float], force: Sequence[float], path: str | Path,
               title: str = "") -> Path:
    """Write a force--displacement curve as a PNG (matplotlib's Agg canvas, no pyplot).

    Parameters
    ----------
    displacement, force : sequence of float
        The curve's points, as many of each.
    path : str or Path
        The PNG file; its folder must exist.
    title : str

    Returns
    -------
    Path

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> plot_curve([0, 1, 2], [0, 1, 0.5], folder / "curve.png", "test").exists()
    True
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    u = _checks.real_array("plot_curve: displacement", displacement)
    f = _checks.real_array("plot_curve: force", force)
    if u.shape != f.shape or u.ndim != 1:
        raise _checks.InputError(
            f"plot_curve: displacement and force must be 1-D of one length, got {u.shape} and "
            f"{f.shape}")
    path = Path(path)
    fig = Figure(figsize=(6, 4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot(u, f, "-", lw=1.5)
    ax.set_xlabel("displacement")
    ax.set_ylabel("force")
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def error_estimate_rows(result) -> tuple[list[str], list[list]]:
    """The error estimate of a result's last step as CSV rows (``error_estimate.csv``).

    Long format, one value a row: ``quantity, layer, index, component,
    estimated_error``. Quantities: ``available`` (1 or 0; where 0 the
    other rows are left out and the log says why), ``position`` (largest
    over the nodes, a length) and ``rotation`` (radians), ``layer_position``
    per layer, ``element_indicator`` per element (index: the element),
    ``reaction_force_global`` and ``reaction_moment_global`` per supported
    node (index: the node, component 1 to 3). Computing the estimate costs
    one more solve on the coarsened meshes (see
    :mod:`skfem_reissner.solvers.estimates`).

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1e4, 1e4, 1e4, 1, 1, 1),
    ...                name="b")
    >>> model = sr.Model([beam]); model.clamp(beam, "start"); model.force(beam, "end", [0, 1, 0])
    >>> header, rows = error_estimate_rows(sr.solve(model))
    >>> header
    ['quantity', 'layer', 'index', 'component', 'estimated_error']
    >>> [r[0] for r in rows[:4]]
    ['available', 'position', 'rotation', 'layer_position']
    """
    header = ["quantity", "layer", "index", "component", "estimated_error"]
    est = result.error_estimate
    rows: list[list] = [["available", "", "", "", int(est.available)]]
    if not est.available:
        return header, rows
    model = result.model

    def _label(beam):
        return beam.name or f"beam{model.beams.index(beam)}"

    rows += [["position", "", "", "", est.position], ["rotation", "", "", "", est.rotation]]
    for beam in model.beams:
        rows.append(["layer_position", _label(beam), "", "", est.beam(beam)])
    for beam in model.beams:
        rows += [["element_indicator", _label(beam), e, "", float(v)]
                 for e, v in enumerate(est.elements(beam))]
    seen = set()
    for sup in model.supports:
        if (id(sup.beam), sup.node) in seen:
            continue
        seen.add((id(sup.beam), sup.node))
        err = est.reaction(sup.beam, sup.node)
        for k, what in enumerate(("force", "moment")):
            rows += [[f"reaction_{what}_global", _label(sup.beam), sup.node, c + 1,
                      float(err[3 * k + c])] for c in range(3)]
    return header, rows
