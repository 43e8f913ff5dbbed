"""Bad input is refused before anything is solved, with a message naming the culprit.

Every case builds a tiny object through the public API and checks the type
of the exception (TypeError for a wrong type, ValueError for a wrong value;
the package's errors for wrong types are both) and that the message names
the parameter, node, element, beam or interface. A few inputs that look odd
but are valid (numpy scalars, negative node indices) are checked to give the
right answer.
"""

from __future__ import annotations

import numpy as np
import pytest
from skfem import MeshLine1

import skfem_reissner as sr
from skfem_reissner.beam.section import SectionShape, rectangle_torsion_constant
from skfem_reissner.interface.interfaces import Region
from skfem_reissner.interface.laws import Linear, TanhAdhesive, TanhDamage, Unilateral

NAN, INF = float("nan"), float("inf")
S = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)


def _section(**kw):
    args = dict(zip(("EA", "GA2", "GA3", "GJ", "EI2", "EI3"), S))
    args.update(kw)
    return sr.Section(**args)


def _beam(n=2, name=None, start=(0.0, 0.0, 0.0), end=(1.0, 0.0, 0.0), mesh=None):
    return sr.Beam(mesh if mesh is not None else sr.line_mesh(start, end, n),
                   sr.Section(*S), name=name)


def _model(n=2, name="upper"):
    beam = _beam(n, name)
    return sr.Model([beam]), beam


def _with_model(action):
    """``action(model, beam)`` on a fresh one-beam model."""
    return lambda: action(*_model())


def _call(method, *args, n=2, **kw):
    """``model.method(beam, *args, **kw)`` on a fresh one-beam model."""
    def run():
        model, beam = _model(n)
        return getattr(model, method)(beam, *args, **kw)
    return run


def _twice(first, second):
    """Two supports on the first beam of a fresh model (the second must be refused)."""
    def run():
        model, beam = _model(4)
        getattr(model, first[0])(beam, *first[1:])
        getattr(model, second[0])(beam, *second[1:])
    return run


def _prescribe_twice(**kw2):
    def run():
        model, beam = _model(4)
        model.prescribe(beam, "end", displacement=[1.0, None, None])
        model.prescribe(beam, "end", **kw2)
    return run


def _foundation(*args, **kw):
    def run():
        model, beam = _model(2)
        model.foundation(beam, *args, **kw)
    return run


def _two_layers(dz=0.1, **kw):
    def run():
        a = _beam(2, "a")
        b = _beam(2, "b", start=(0, 0, dz), end=(1, 0, dz))
        model = sr.Model([a, b])
        model.clamp(a, "start")
        model.clamp(b, "start")
        model.interface(a, b, kw.pop("law", Linear(1.0)), **kw)
        return model
    return run


def _bonded(law, offset=0.05):
    """Layer b held by its bond to a clamped layer a only."""
    a = _beam(2, "a")
    b = _beam(2, "b", start=(0, 0, 0.1), end=(1, 0, 0.1))
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.interface(a, b, law, offset_a=[0, 0, offset], offset_b=[0, 0, -offset], cutoff=1.0)
    return model


def _solve(*args, **kw):
    def run():
        model, beam = _model(2)
        model.clamp(beam, "start")
        model.force(beam, "end", [0.0, 1e-3, 0.0])
        return sr.solve(model, *args, **kw)
    return run


def _solve_path(**kw):
    def run():
        model, beam = _model(2)
        model.clamp(beam, "start")
        model.force(beam, "end", [0.0, 1e-3, 0.0])
        return sr.solve_path(model, **kw)
    return run


def _mesh(p, t):
    return MeshLine1(np.asarray(p, dtype=float), np.asarray(t))


def _load(tmp_name, content=None, **kw):
    """load_mesh on a file written into a fresh temporary directory."""
    def run(tmp_path):
        path = tmp_path / tmp_name
        if content is not None:
            content(path)
        return sr.load_mesh(path, **kw)
    return run


def _triangles(path):
    import meshio

    meshio.write(path, meshio.Mesh(np.eye(3), [("triangle", np.array([[0, 1, 2]]))]))


def _line_msh(path):
    sr.save_mesh(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), path)


TE, VE, IE = TypeError, ValueError, IndexError

CASES = [
    # --- sections -----------------------------------------------------------
    ("section EA bool", lambda: _section(EA=True), TE, "EA"),
    ("section GA2 bool", lambda: _section(GA2=False), TE, "GA2"),
    ("section GA3 bool", lambda: _section(GA3=True), TE, "GA3"),
    ("section GJ bool", lambda: _section(GJ=True), TE, "GJ"),
    ("section EI2 bool", lambda: _section(EI2=True), TE, "EI2 must be a positive finite number, got True"),
    ("section EI3 bool", lambda: _section(EI3=np.bool_(True)), TE, "EI3"),
    ("section EA str", lambda: _section(EA="1e7"), TE, "EA"),
    ("section EI2 str", lambda: _section(EI2="1"), TE, "EI2"),
    ("section GJ None", lambda: _section(GJ=None), TE, "GJ"),
    ("section EA complex", lambda: _section(EA=1 + 0j), TE, "EA"),
    ("section EA nan", lambda: _section(EA=NAN), VE, "EA"),
    ("section GA2 inf", lambda: _section(GA2=INF), VE, "GA2"),
    ("section EI2 negative", lambda: _section(EI2=-1.0), VE, "EI2"),
    ("section GJ zero", lambda: _section(GJ=0), VE, "GJ"),
    ("section EI3 list", lambda: _section(EI3=[1.0]), TE, "EI3"),
    ("rectangle width zero", lambda: sr.Section.rectangle(0.0, 1.0, E=1.0, nu=0.3), VE, "width"),
    ("rectangle width negative", lambda: sr.Section.rectangle(-1.0, 1.0, E=1.0, nu=0.3), VE, "width"),
    ("rectangle height nan", lambda: sr.Section.rectangle(1.0, NAN, E=1.0, nu=0.3), VE, "height"),
    ("rectangle E bool", lambda: sr.Section.rectangle(1.0, 1.0, E=True, nu=0.3), TE, "E must"),
    ("rectangle nu too large", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, nu=0.6), VE, "nu"),
    ("rectangle nu str", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, nu="0.3"), TE, "nu"),
    ("rectangle nu bool", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, nu=False), TE, "nu"),
    ("rectangle G and nu", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, G=1.0, nu=0.3), VE, "G and nu"),
    ("rectangle neither G nor nu", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0), VE, "G and nu"),
    ("rectangle G negative", lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, G=-1.0), VE, "G must"),
    ("rectangle shear factor zero",
     lambda: sr.Section.rectangle(1.0, 1.0, E=1.0, nu=0.3, shear_factor=0), VE, "shear_factor"),
    ("circle radius zero", lambda: sr.Section.circle(0.0, E=1.0, nu=0.3), VE, "radius"),
    ("circle radius str", lambda: sr.Section.circle("1", E=1.0, nu=0.3), TE, "radius"),
    ("tube inner >= outer", lambda: sr.Section.tube(1.0, 1.0, E=1.0, nu=0.3), VE, "inner_radius"),
    ("tube inner negative", lambda: sr.Section.tube(1.0, -0.1, E=1.0, nu=0.3), VE, "inner_radius"),
    ("from_matrices not symmetric",
     lambda: sr.Section.from_matrices([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], np.eye(3)), VE,
     "C_N must be symmetric"),
    ("from_matrices not positive definite",
     lambda: sr.Section.from_matrices(np.eye(3), [[1, 2, 0], [2, 1, 0], [0, 0, 1]]), VE,
     "C_M must be positive definite"),
    ("from_matrices wrong shape", lambda: sr.Section.from_matrices(np.eye(2), np.eye(3)), VE,
     r"C_N must have shape \(3, 3\)"),
    ("from_matrices nan", lambda: sr.Section.from_matrices(np.eye(3), np.diag([1, NAN, 1])), VE,
     "C_M must be finite"),
    ("from_matrices str", lambda: sr.Section.from_matrices([["1", 0, 0], [0, 1, 0], [0, 0, 1]],
                                                           np.eye(3)), TE, "C_N"),
    ("section shape unknown kind", lambda: SectionShape("hexagon", radius=1.0), VE, "hexagon"),
    ("section shape not a shape", lambda: _section(shape="circle"), TE, "shape"),
    ("torsion constant width zero", lambda: rectangle_torsion_constant(0.0, 1.0), VE, "width"),
    # --- meshes ---------------------------------------------------------------
    ("line nelems zero", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), 0), VE, "nelems"),
    ("line nelems negative", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), -3), VE, "nelems"),
    ("line nelems float", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), 2.5), TE, "nelems"),
    ("line nelems bool", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), True), TE, "nelems"),
    ("line nelems str", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), "4"), TE, "nelems"),
    ("line nelems nan", lambda: sr.line_mesh((0, 0, 0), (1, 0, 0), NAN), TE, "nelems"),
    ("line start 2-D", lambda: sr.line_mesh((0, 0), (1, 0, 0), 2), VE, "start"),
    ("line end nan", lambda: sr.line_mesh((0, 0, 0), (1, NAN, 0), 2), VE, "end must be finite"),
    ("line start str", lambda: sr.line_mesh("abc", (1, 0, 0), 2), TE, "start"),
    ("line start bools", lambda: sr.line_mesh((True, False, False), (1, 0, 0), 2), TE, "start"),
    ("line start equals end", lambda: sr.line_mesh((1, 0, 0), (1, 0, 0), 2), VE, "start and end"),
    ("arc radius zero", lambda: sr.arc_mesh(0.0, 1.0, 4), VE, "radius"),
    ("arc radius negative", lambda: sr.arc_mesh(-1.0, 1.0, 4), VE, "radius"),
    ("arc radius nan", lambda: sr.arc_mesh(NAN, 1.0, 4), VE, "radius"),
    ("arc radius bool", lambda: sr.arc_mesh(True, 1.0, 4), TE, "radius"),
    ("arc angle zero", lambda: sr.arc_mesh(1.0, 0.0, 4), VE, "angle"),
    ("arc normal zero", lambda: sr.arc_mesh(1.0, 1.0, 4, normal=(0, 0, 0)), VE, "normal"),
    ("arc tangent parallel", lambda: sr.arc_mesh(1.0, 1.0, 4, tangent=(0, 0, 1)), VE, "tangent"),
    ("arc half turns fold", lambda: sr.arc_mesh(1.0, 2 * np.pi, 2), VE, "folds back.*node 1"),
    ("helix turns zero", lambda: sr.helix_mesh(1.0, 1.0, 0, 4), VE, "turns"),
    ("helix pitch str", lambda: sr.helix_mesh(1.0, "1", 1, 4), TE, "pitch"),
    ("helix pitch nan", lambda: sr.helix_mesh(1.0, NAN, 1, 4), VE, "pitch"),
    ("helix axis zero", lambda: sr.helix_mesh(1.0, 1.0, 1, 4, axis=(0, 0, 0)), VE, "axis"),
    ("helix radial parallel", lambda: sr.helix_mesh(1.0, 1.0, 1, 4, radial=(0, 0, 1)), VE, "radial"),
    ("polyline folds back",
     lambda: sr.polyline_mesh([[0, 0, 0], [1, 0, 0], [0.5, 0, 0]]), VE, "folds back.*node 1"),
    ("polyline folds back later",
     lambda: sr.polyline_mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, -1, 0]]), VE, "node 2"),
    ("polyline nan point", lambda: sr.polyline_mesh([[0, 0, 0], [1, NAN, 0]]), VE, "node 1"),
    ("polyline one point", lambda: sr.polyline_mesh([[0, 0, 0]]), VE, "at least 2"),
    ("polyline transposed", lambda: sr.polyline_mesh(np.zeros((3, 5))), VE, "transposed"),
    ("polyline strings", lambda: sr.polyline_mesh([["0", "0", "0"], ["1", "0", "0"]]), TE, "points"),
    ("polyline duplicate point",
     lambda: sr.polyline_mesh([[0, 0, 0], [1, 0, 0], [1, 0, 0]]), VE, "element 1"),
    ("validate not a mesh", lambda: sr.validate_line_mesh("mesh"), TE, "MeshLine1"),
    ("validate 2-D points", lambda: sr.validate_line_mesh(_mesh([[0, 1, 2], [0, 0, 0]],
                                                                 [[0, 1], [1, 2]])), VE, "shape"),
    ("validate nan node", lambda: sr.validate_line_mesh(
        _mesh([[0, 1, 2], [0, NAN, 0], [0, 0, 0]], [[0, 1], [1, 2]])), VE, "node 1"),
    ("validate unused node", lambda: sr.validate_line_mesh(
        _mesh([[0, 1, 2, 3], [0, 0, 0, 0], [0, 0, 0, 0]], [[0, 1], [1, 2]])), VE, "node 3"),
    ("validate zero length element", lambda: sr.validate_line_mesh(
        _mesh([[0, 1, 1], [0, 0, 0], [0, 0, 0]], [[0, 1], [1, 2]])), VE, "element 1"),
    ("validate broken chain", lambda: sr.validate_line_mesh(
        _mesh([[0, 1, 2, 3], [0, 0, 0, 0], [0, 0, 0, 0]], [[0, 2], [1, 3]])), VE, "element 0"),
    ("beam on a folded mesh", lambda: _beam(mesh=_mesh([[0, 1, 0.5], [0, 0, 0], [0, 0, 0]],
                                                       [[0, 1], [1, 2]])), VE, "folds back"),
    # --- frames and beams -------------------------------------------------------
    ("reference parallel to tangent",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), reference=(1, 0, 0)), VE,
     "parallel to the tangent.*node 0"),
    ("reference zero",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), reference=(0, 0, 0)), VE,
     "node 0 is the zero vector"),
    ("reference wrong shape",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), reference=(0, 1)), VE,
     "reference must have shape"),
    ("reference str",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), reference="z"), TE,
     "reference"),
    ("reference nan at a node",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2),
                            reference=[[0, 0, 0], [1, 1, 1], [0, NAN, 0]]), VE, "node 1"),
    ("twist str", lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), twist="0.1"),
     TE, "twist"),
    ("twist wrong length",
     lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), twist=[0, 1]), VE, "twist"),
    ("twist nan", lambda: sr.node_frames(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), twist=NAN), VE,
     "twist angle at node 0"),
    ("frame matrices not orthonormal",
     lambda: sr.frames_from_matrices(2 * np.eye(3)[:, :, None]), VE, "node 0 is not orthonormal"),
    ("frame matrices reflection",
     lambda: sr.frames_from_matrices(np.diag([1.0, 1.0, -1.0])[:, :, None]), VE,
     "node 0 has determinant -1"),
    ("frame matrices wrong shape", lambda: sr.frames_from_matrices(np.eye(3)), VE, "R must"),
    ("beam section not a Section",
     lambda: sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), {"EA": 1}), TE, "section"),
    ("beam mesh not a mesh", lambda: sr.Beam("mesh.msh", sr.Section(*S)), TE, "MeshLine1"),
    ("beam frames wrong shape",
     lambda: sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), sr.Section(*S),
                     frames=np.zeros((4, 2))), VE, r"frames must have shape \(4, 3\)"),
    ("beam frames not unit",
     lambda: sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 1), sr.Section(*S),
                     frames=np.array([[1.0, 2.0], [0, 0], [0, 0], [0, 0]])), VE,
     "frame of node 1 is not a unit quaternion"),
    ("beam frames and reference",
     lambda: sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 1), sr.Section(*S),
                     frames=np.array([[1.0, 1.0], [0, 0], [0, 0], [0, 0]]), reference=(0, 0, 1)),
     VE, "frames or reference"),
    ("beam strain basis unknown",
     lambda: sr.Beam(sr.line_mesh((0, 0, 0), (1, 0, 0), 1), sr.Section(*S),
                     strain_basis="local"), VE, "strain_basis"),
    ("beam name not a string", lambda: _beam(name=5), TE, "name"),
    ("beam node of a bare beam 2.5", lambda: _beam(4).node(2.5), TE, "node 2.5 is not an integer"),
    # --- models and supports --------------------------------------------------------
    ("model no beams", lambda: sr.Model([]), VE, "at least one beam"),
    ("model a single beam", lambda: sr.Model(_beam()), TE, r"Model\(\[beam\]\)"),
    ("model same beam twice", lambda: sr.Model([_beam()] * 2), VE, "listed twice"),
    ("model not beams", lambda: sr.Model([1.0]), TE, r"beams\[0\] must be a Beam"),
    ("model a string", lambda: sr.Model("beams"), TE, "beams"),
    ("model two beams one name", lambda: sr.Model([_beam(name="x"), _beam(name="x")]), VE,
     "two beams are named 'x'"),
    ("clamp unknown boundary", _call("clamp", "middle"), VE, "unknown boundary 'middle'"),
    ("prescribe node 2.5", _call("prescribe", 2.5, displacement=[1, 0, 0]), TE,
     "Model.prescribe: beam 'upper' node 2.5 is not an integer"),
    ("clamp node True", _call("clamp", True), TE, "node True is not an integer"),
    ("clamp node str digit", _call("clamp", "2"), VE, "unknown boundary '2'"),
    ("clamp node numpy float", _call("clamp", np.float64(1.0)), TE, "node 1.0 is not an integer"),
    ("clamp node None", _call("clamp", None), TE, "node None"),
    ("clamp node out of range", _call("clamp", 3), IE, "node 3 out of range"),
    ("clamp node negative out of range", _call("clamp", -4), IE, "node -4 out of range"),
    ("clamp beam of another model",
     lambda: sr.Model([_beam()]).clamp(_beam(name="other"), "start"), VE,
     "beam 'other' is not part of this model"),
    ("clamp not a beam", lambda: sr.Model([_beam()]).clamp("beam", "start"), TE, "Model.clamp: beam"),
    ("fix unknown dof", _call("fix", "start", ["r^4"]), VE, "unknown dof 'r\\^4'"),
    ("fix dof index 6", _call("fix", "start", [6]), VE, "dof index"),
    ("fix dof index bool", _call("fix", "start", [True]), TE, "dof index"),
    ("fix dof index float", _call("fix", "start", [3.0]), TE, "dof index"),
    ("fix no dofs", _call("fix", "start", []), VE, "no dofs"),
    ("fix dofs a number", _call("fix", "start", 3), TE, "dofs"),
    ("prescribe a dof twice", _prescribe_twice(displacement=[2.0, None, None]), VE,
     r"node 4: dofs \['r\^1'\] would be prescribed twice"),
    ("prescribe after clamp",
     _twice(("clamp", "start"), ("prescribe", "start", [1.0, 0.0, 0.0])), VE,
     "held .* and prescribed"),
    ("clamp after prescribe",
     _twice(("prescribe", "end", None, [0.0, 0.0, 1.0]), ("clamp", "end")), VE,
     r"node 4: dofs .*theta"),
    ("fix theta after prescribed rotation",
     _twice(("prescribe", -1, None, [0.0, 0.0, 1.0]), ("fix", "end", ["theta^1"])), VE,
     r"\['theta\^1'\]"),
    ("pin after prescribed displacement",
     _twice(("prescribe", 2, [None, 0.5, None]), ("pin", 2)), VE, r"node 2: dofs \['r\^2'\]"),
    ("prescribe nothing", _call("prescribe", "end", displacement=[None, None, None]), VE,
     "displacement or a rotation"),
    ("prescribe displacement length 2", _call("prescribe", "end", displacement=[1.0, 0.0]), VE,
     "displacement must have 3 components"),
    ("prescribe displacement str", _call("prescribe", "end", displacement=["1", 0, 0]), TE,
     "displacement"),
    ("prescribe displacement inf", _call("prescribe", "end", displacement=[INF, 0, 0]), VE,
     "displacement must be finite"),
    ("prescribe rotation nan", _call("prescribe", "end", rotation=[0, NAN, 0]), VE,
     "rotation must be finite"),
    ("prescribe rotation scalar", _call("prescribe", "end", rotation=0.5), TE, "rotation"),
    # --- loads --------------------------------------------------------------------------
    ("force two components", _call("force", "end", [1.0, 0.0]), VE, "force must have 3 components"),
    ("force four components", _call("force", "end", [1.0, 0.0, 0.0, 0.0]), VE, "force"),
    ("force nan", _call("force", "end", [NAN, 0.0, 0.0]), VE, r"force must be finite.*component 0"),
    ("force inf", _call("force", "end", [0.0, 0.0, -INF]), VE, "component 2"),
    ("force str", _call("force", "end", "100"), TE, "force"),
    ("force str component", _call("force", "end", [0.0, "1", 0.0]), TE, "force"),
    ("force bool component", _call("force", "end", [0.0, True, 0.0]), TE, "force"),
    ("force None", _call("force", "end", None), TE, "force"),
    ("force follower str", _call("force", "end", [0, 1, 0], follower="false"), TE, "follower"),
    ("force follower int", _call("force", "end", [0, 1, 0], follower=1), TE, "follower"),
    ("force node 2.5", _call("force", 2.5, [0, 1, 0]), TE, "Model.force: beam 'upper' node 2.5"),
    ("moment wrong length", _call("moment", "end", [1.0]), VE, "moment must have 3"),
    ("moment str", _call("moment", "end", ["a", "b", "c"]), TE, "moment"),
    ("distributed force nan", _call("distributed_force", [0, NAN, 0]), VE, "force must be finite"),
    ("distributed element out of range", _call("distributed_force", [0, 1, 0], [2]), IE,
     "element 2 out of range"),
    ("distributed element negative out of range", _call("distributed_force", [0, 1, 0], [-3]),
     IE, "element -3"),
    ("distributed element float", _call("distributed_force", [0, 1, 0], [0.5]), TE,
     "element 0.5 is not an integer"),
    ("distributed element twice", _call("distributed_force", [0, 1, 0], [0, 1, -2]), VE,
     "element 0 is listed twice"),
    ("distributed no element", _call("distributed_force", [0, 1, 0], []), VE, "no element"),
    ("distributed mask wrong length", _call("distributed_force", [0, 1, 0], [True]), VE,
     r"mask must have shape \(2,\)"),
    ("distributed elements scalar", _call("distributed_moment", [0, 1, 0], 0), TE, "elements"),
    ("distributed elements str", _call("distributed_moment", [0, 1, 0], "all"), TE, "elements"),
    # --- laws ---------------------------------------------------------------------------
    ("linear k negative", lambda: Linear(-1.0), VE, "Linear: k"),
    ("linear k nan", lambda: Linear([1.0, NAN, 1.0]), VE, "Linear: k"),
    ("linear k bool", lambda: Linear(True), TE, "Linear: k"),
    ("linear k str", lambda: Linear("1e9"), TE, "Linear: k"),
    ("linear k two values", lambda: Linear([1.0, 2.0]), VE, "Linear: k"),
    ("linear k None", lambda: Linear(None), TE, "Linear: k"),
    ("tanh d0 zero", lambda: TanhAdhesive(1.0, d0=0.0), VE, "TanhAdhesive: d0"),
    ("tanh d0 negative", lambda: TanhAdhesive(1.0, d0=-1.0), VE, "d0"),
    ("tanh w nan", lambda: TanhAdhesive(1.0, w=NAN), VE, "TanhAdhesive: w"),
    ("tanh w bool", lambda: TanhAdhesive(1.0, w=True), TE, "w must"),
    ("tanh k str", lambda: TanhAdhesive("1"), TE, "TanhAdhesive: k"),
    ("damage d0 zero", lambda: TanhDamage(1.0, d0=0), VE, "TanhDamage: d0"),
    ("unilateral law a number", lambda: Unilateral(1.0), TE, "Unilateral: law"),
    ("unilateral component 3", lambda: Unilateral(Linear(1.0), component=3), VE, "component"),
    ("unilateral component bool", lambda: Unilateral(Linear(1.0), component=True), TE, "component"),
    ("unilateral component float", lambda: Unilateral(Linear(1.0), component=1.0), TE, "component"),
    ("unilateral sign zero", lambda: Unilateral(Linear(1.0), sign=0), VE, "sign"),
    ("unilateral sign bool", lambda: Unilateral(Linear(1.0), sign=True), TE, "sign"),
    ("unilateral k negative", lambda: Unilateral(Linear(1.0), k=-1.0), VE, "Unilateral: k"),
    ("unilateral k nan", lambda: Unilateral(Linear(1.0), k=NAN), VE, "Unilateral: k"),
    # --- foundations and interfaces -------------------------------------------------------
    ("foundation law a number", _foundation(1.0), TE, "Model.foundation: law must be a traction law"),
    ("foundation law a class", _foundation(Linear), TE, "create an instance"),
    ("foundation law None", _foundation(None), TE, "law"),
    ("foundation order zero", _foundation(Linear(1.0), order=0), VE, "order"),
    ("foundation order float", _foundation(Linear(1.0), order=2.5), TE, "order"),
    ("foundation order nine", _foundation(Linear(1.0), order=9), VE, "order"),
    ("foundation order bool", _foundation(Linear(1.0), order=True), TE, "order"),
    ("foundation offset four values", _foundation(Linear(1.0), offset=[0, 0, 0, 1]), VE, "offset"),
    ("foundation offset str", _foundation(Linear(1.0), offset="top"), TE, "offset"),
    ("foundation offset nan", _foundation(Linear(1.0), offset=[0, NAN]), VE, "offset"),
    ("foundation region outside the beam", _foundation(Linear(1.0), region=(5.0, 6.0)), VE,
     r"interval \(5.0, 6.0\) lies outside beam 'upper'"),
    ("foundation region reversed", _foundation(Linear(1.0), region=(0.7, 0.2)), VE, "end > start"),
    ("foundation region nan", _foundation(Linear(1.0), region=(0.0, NAN)), VE, "region"),
    ("foundation region str bound", _foundation(Linear(1.0), region=(0.0, "1")), TE, "region"),
    ("foundation region unknown tag", _foundation(Linear(1.0), region="glued"), VE,
     "mesh tag 'glued' not found on beam 'upper'"),
    ("foundation region bool", _foundation(Linear(1.0), region=True), TE, "region"),
    ("foundation region empty", _foundation(Linear(1.0), region=[]), VE, "region is empty"),
    ("region box inverted", lambda: Region(box=((1, 1, 1), (0, 0, 0))), VE, "box"),
    ("region box two values", lambda: Region(box=((0, 0), (1, 1))), VE, "box"),
    ("region tag not a string", lambda: Region(tags=(1,)), TE, "tags"),
    ("foundation name not a string", _foundation(Linear(1.0), name=3), TE, "name"),
    ("interface of a beam with itself",
     _with_model(lambda m, b: m.interface(b, b, Linear(1.0))), VE, "same beam 'upper'"),
    ("interface beam not in the model",
     _with_model(lambda m, b: m.interface(b, _beam(name="stray"), Linear(1.0))), VE,
     "beam_b, beam 'stray' is not part of this model"),
    ("interface cutoff negative", _two_layers(cutoff=-1.0), VE, "cutoff"),
    ("interface cutoff zero", _two_layers(cutoff=0), VE, "cutoff"),
    ("interface cutoff nan", _two_layers(cutoff=NAN), VE, "cutoff"),
    ("interface cutoff str", _two_layers(cutoff="0.2"), TE, "cutoff"),
    ("interface frame unknown", _two_layers(frame="local"), VE, "frame"),
    ("interface law a string", _two_layers(law="linear"), TE, "Model.interface: law"),
    ("interface offset_b wrong length", _two_layers(offset_b=[1.0]), VE, "offset_b"),
    ("interface order float", _two_layers(order=2.0), TE, "order"),
    ("interface layers far apart",
     lambda: sr.solve(_two_layers(dz=100.0)()), VE,
     "interface 0: the layers are 100 apart.*cutoff"),
    ("interface beyond the explicit cutoff",
     lambda: sr.solve(_two_layers(dz=1.0, cutoff=0.5)()), VE,
     "interface 0.*within the cutoff"),
    # --- mechanisms -----------------------------------------------------------------------
    ("centroid foundation leaves the twist free",
     _with_model(lambda m, b: (m.foundation(b, Linear(10.0)), sr.solve(m))),
     sr.MechanismError, r"upper: rotation about axis \[1.0, 0.0, 0.0\] through \[0.0, 0.0, 0.0\]"),
    ("foundation without axial stiffness",
     _with_model(lambda m, b: (m.foundation(b, Linear([0.0, 1.0, 1.0]), offset=[0, 0.1, 0.1]),
                               m.fix(b, 0, ["theta^1"]), sr.solve(m))),
     sr.MechanismError, r"upper: translation along \[1.0, 0.0, 0.0\]"),
    ("bond without shear stiffness", lambda: sr.solve(_bonded(Linear([0.0, 1.0, 1.0]))),
     sr.MechanismError, r"b: translation along \[1.0, 0.0, 0.0\]"),
    ("centroid bond leaves the twist free", lambda: sr.solve(_bonded(Linear(1.0), 0.0)),
     sr.MechanismError, r"b: rotation about axis \[1.0, 0.0, 0.0\] through \[0.0, 0.0, 0.1\]"),
    ("supports leave a rotation free",
     _with_model(lambda m, b: (m.pin(b, "start"), m.pin(b, "end"), sr.solve(m))),
     sr.MechanismError, r"rotation about axis \[1.0, 0.0, 0.0\]"),
    # --- dofs and bases ---------------------------------------------------------------------
    ("dof_index node bool", lambda: sr.dof_index(True, "r^1"), TE, "node"),
    ("dof_index node float", lambda: sr.dof_index(2.5, "r^1"), TE, "node"),
    ("dof_index node negative", lambda: sr.dof_index(-1, "r^1"), VE, "node"),
    ("dof_index unknown name", lambda: sr.dof_index(0, "r^9"), VE, "r\\^9"),
    ("dof_index float array", lambda: sr.dof_index(np.array([0.5]), "r^1"), TE, "node"),
    ("beam_basis intorder float",
     lambda: sr.beam_basis(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), intorder=2.5), TE, "intorder"),
    ("line_basis element a string",
     lambda: sr.line_basis(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), element="P1"), TE, "element"),
    # --- Newton settings and solve() --------------------------------------------------------
    ("newton force_tol negative", lambda: sr.NewtonSettings(force_tol=-1), VE, "force_tol"),
    ("newton force_tol zero", lambda: sr.NewtonSettings(force_tol=0.0), VE, "force_tol"),
    ("newton force_tol nan", lambda: sr.NewtonSettings(force_tol=NAN), VE, "force_tol"),
    ("newton force_tol inf", lambda: sr.NewtonSettings(force_tol=INF), VE, "force_tol"),
    ("newton force_tol bool", lambda: sr.NewtonSettings(force_tol=True), TE, "force_tol"),
    ("newton force_tol str", lambda: sr.NewtonSettings(force_tol="1e-8"), TE, "force_tol"),
    ("newton moment_tol zero", lambda: sr.NewtonSettings(moment_tol=0), VE, "moment_tol"),
    ("newton displacement_tol nan", lambda: sr.NewtonSettings(displacement_tol=NAN), VE,
     "displacement_tol"),
    ("newton rotation_tol negative", lambda: sr.NewtonSettings(rotation_tol=-1e-3), VE,
     "rotation_tol"),
    ("newton max_iterations zero", lambda: sr.NewtonSettings(max_iterations=0), VE, "max_iterations"),
    ("newton max_iterations float", lambda: sr.NewtonSettings(max_iterations=2.5), TE,
     "max_iterations"),
    ("newton max_iterations bool", lambda: sr.NewtonSettings(max_iterations=True), TE,
     "max_iterations"),
    ("newton fast_iterations negative", lambda: sr.NewtonSettings(fast_iterations=-1), VE,
     "fast_iterations"),
    ("newton grow zero", lambda: sr.NewtonSettings(grow=0), VE, "grow"),
    ("newton grow below one", lambda: sr.NewtonSettings(grow=0.5), VE, "grow"),
    ("newton grow nan", lambda: sr.NewtonSettings(grow=NAN), VE, "grow"),
    ("newton cut zero", lambda: sr.NewtonSettings(cut=0.0), VE, "cut"),
    ("newton cut one", lambda: sr.NewtonSettings(cut=1.0), VE, "cut"),
    ("newton cut above one", lambda: sr.NewtonSettings(cut=1.5), VE, "cut"),
    ("newton min_step zero", lambda: sr.NewtonSettings(min_step=0.0), VE, "min_step"),
    ("newton max_step negative", lambda: sr.NewtonSettings(max_step=-1.0), VE, "max_step"),
    ("newton min_step above max_step", lambda: sr.NewtonSettings(min_step=0.5, max_step=0.1), VE,
     "min_step"),
    ("newton kernel unknown", lambda: sr.NewtonSettings(kernel="fortran"), VE, "kernel"),
    ("newton kernel not a string", lambda: sr.NewtonSettings(kernel=1), TE, "kernel"),
    ("solve steps nan", _solve(steps=NAN), TE, "steps"),
    ("solve steps str", _solve(steps="4"), TE, "steps"),
    ("solve steps zero", _solve(steps=0), VE, "steps"),
    ("solve steps float", _solve(steps=2.5), TE, "steps"),
    ("solve steps bool", _solve(steps=True), TE, "steps"),
    ("solve max_steps zero", _solve(max_steps=0), VE, "max_steps"),
    ("solve load factor nan", _solve(load_factors=[0.5, NAN]), VE, r"load_factors\[1\]"),
    ("solve load factors str", _solve(load_factors="1"), TE, "load_factors"),
    ("solve load factor bool", _solve(load_factors=[True]), TE, r"load_factors\[0\]"),
    ("solve load factors empty", _solve(load_factors=[]), VE, "load_factors"),
    ("solve unknown keyword", _solve(max_iteration=3), TE, "unknown settings.*max_iteration"),
    ("solve max_iterations override float", _solve(max_iterations=2.5), TE, "max_iterations"),
    ("solve grow override zero", _solve(grow=0), VE, "grow"),
    ("solve force_tol override negative", _solve(force_tol=-1), VE, "force_tol"),
    ("solve kernel override unknown", _solve(kernel="gpu"), VE, "kernel"),
    ("solve settings a dict", _solve(settings={"force_tol": 1e-8}), TE, "settings"),
    ("solve progress not callable", _solve(progress=5), TE, "progress"),
    ("solve not a model", lambda: sr.solve([1]), TE, "model"),
    # --- arc length ------------------------------------------------------------------------------
    ("arc initial_increment zero", lambda: sr.ArcLengthSettings(initial_increment=0.0), VE,
     "initial_increment"),
    ("arc initial_increment negative", lambda: sr.ArcLengthSettings(initial_increment=-0.1), VE,
     "initial_increment"),
    ("arc initial_increment nan", lambda: sr.ArcLengthSettings(initial_increment=NAN), VE,
     "initial_increment"),
    ("arc constraint unknown", lambda: sr.ArcLengthSettings(constraint="spherical"), VE,
     "constraint"),
    ("arc constraint not a string", lambda: sr.ArcLengthSettings(constraint=1), TE, "constraint"),
    ("arc target_iterations zero", lambda: sr.ArcLengthSettings(target_iterations=0), VE,
     "target_iterations"),
    ("arc target_iterations float", lambda: sr.ArcLengthSettings(target_iterations=4.5), TE,
     "target_iterations"),
    ("arc min_arc_length zero", lambda: sr.ArcLengthSettings(min_arc_length=0.0), VE,
     "min_arc_length"),
    ("arc max_arc_length below min_arc_length",
     lambda: sr.ArcLengthSettings(min_arc_length=0.6, max_arc_length=0.5), VE, "max_arc_length"),
    ("arc max_steps zero", lambda: sr.ArcLengthSettings(max_steps=0), VE, "max_steps"),
    ("arc max_load_factor nan", lambda: sr.ArcLengthSettings(max_load_factor=NAN), VE,
     "max_load_factor"),
    ("arc max_load_factor zero", lambda: sr.ArcLengthSettings(max_load_factor=0.0), VE,
     "max_load_factor"),
    ("arc min_load_factor above max", lambda: sr.ArcLengthSettings(min_load_factor=2.0), VE,
     "min_load_factor"),
    ("arc min_load_factor nan", lambda: sr.ArcLengthSettings(min_load_factor=NAN), VE,
     "min_load_factor"),
    ("solve_path max_load_factor nan", _solve_path(max_load_factor=NAN), VE, "max_load_factor"),
    ("solve_path initial_increment zero", _solve_path(initial_increment=0.0), VE,
     "initial_increment"),
    ("solve_path cut outside", _solve_path(cut=2.0), VE, "cut"),
    ("solve_path unknown keyword", _solve_path(stepz=3), TE, "unknown settings"),
    ("solve_path constraint unknown", _solve_path(constraint="arc"), VE, "constraint"),
    ("solve_path arc a dict", _solve_path(arc={"max_steps": 3}), TE, "arc must be"),
    ("solve_path settings a number", _solve_path(settings=1e-8), TE, "settings"),
    ("solve_path not a model", lambda: sr.solve_path("model"), TE, "model"),
]

FILE_CASES = [
    ("missing mesh file", _load("nowhere.msh"), FileNotFoundError, "nowhere.msh not found"),
    ("mesh file unknown suffix", _load("mesh.xyz123", lambda p: p.write_text("x")), VE, "suffix"),
    ("mesh file without line cells", _load("tri.vtu", _triangles), VE, "no 2-node 'line' cells"),
    ("mesh file unknown group", _load("line.msh", _line_msh, subdomain="plates"), VE, "plates"),
    ("mesh file group not a string", _load("line.msh", _line_msh, subdomain=1), TE, "subdomain"),
    ("mesh file a directory", lambda tmp: sr.load_mesh(tmp / "dir.msh")
     if (tmp / "dir.msh").mkdir() is None else None, VE, "not a file"),
    ("mesh file name a number", lambda tmp: sr.load_mesh(5), TE, "path"),
    ("save mesh name a number",
     lambda tmp: sr.save_mesh(sr.line_mesh((0, 0, 0), (1, 0, 0), 2), 5), TE, "path"),
]


def _params(cases):
    ids = [c[0] for c in cases]
    assert len(set(ids)) == len(ids), "case names must be distinct"
    return [pytest.param(make, exc, match, id=name) for name, make, exc, match in cases]


@pytest.mark.parametrize("make, exc, match", _params(CASES))
def test_bad_input_is_refused_naming_the_culprit(make, exc, match):
    with pytest.raises(exc, match=match):
        make()


@pytest.mark.parametrize("make, exc, match", _params(FILE_CASES))
def test_bad_mesh_files_are_refused(tmp_path, make, exc, match):
    with pytest.raises(exc, match=match):
        make(tmp_path)


def test_type_errors_are_value_errors_too():
    """Wrong types raise errors that are both TypeError and ValueError."""
    with pytest.raises(TypeError) as err:
        _section(EI2=True)
    assert isinstance(err.value, ValueError)
    with pytest.raises(IndexError) as err:
        _call("clamp", 3)()
    assert isinstance(err.value, ValueError)


# --- inputs that look odd but are valid --------------------------------------------


def test_numpy_scalars_are_numbers():
    s = _section(EI2=np.float32(2.0), EA=np.int64(3))
    assert (s.EI2, s.EA) == (2.0, 3.0)
    m = sr.line_mesh(np.zeros(3), np.array([2.0, 0, 0]), np.int64(4))
    assert m.nelements == 4
    settings = sr.NewtonSettings(max_iterations=np.int32(7), force_tol=np.float64(1e-9))
    assert settings.max_iterations == 7 and isinstance(settings.max_iterations, int)


def test_negative_node_indices_count_from_the_end():
    model, beam = _model(4)
    assert model.global_node(beam, -1) == model.global_node(beam, "end") == 4
    assert model.global_node(beam, np.int64(-5)) == model.global_node(beam, "start") == 0


def test_negative_node_index_load_gives_the_end_load():
    def tip(where):
        model, beam = _model(2)
        model.clamp(beam, "start")
        model.force(beam, where, [0.0, np.float32(1e-4), 0.0])
        return sr.solve(model, steps=np.int64(1)).displacements(beam)[1, -1]

    w = tip(-1)
    assert w == tip("end")
    assert w == pytest.approx(1e-4 / 3 + 1e-4, rel=2e-2)  # bending PL^3/3EI plus shear PL/GA


def test_negative_element_indices_count_from_the_end():
    model, beam = _model(4)
    model.distributed_force(beam, [0, 1, 0], elements=[-1, 0])
    assert model.distributed_loads[0].elements.tolist() == [3, 0]


def test_distinct_components_of_a_node_may_be_prescribed_separately():
    model, beam = _model(2)
    model.clamp(beam, "start")
    model.prescribe(beam, "end", displacement=[None, 1e-3, None])
    model.prescribe(beam, "end", displacement=[None, None, 2e-3])
    model.fix(beam, "start", ["r^1"])  # held twice at its initial value: harmless
    r = sr.solve(model)
    assert r.displacements(beam)[1:, -1] == pytest.approx([1e-3, 2e-3], rel=1e-9)


def test_a_foundation_holds_what_its_points_hold():
    """No mechanism: an offset foundation on a curve, or a centroid one with the twist held."""
    from skfem_reissner.solvers.system import DiscreteSystem, _mechanism_message

    beam = sr.Beam(sr.arc_mesh(1.0, np.pi / 2, 4), sr.Section(*S))
    model = sr.Model([beam])
    model.foundation(beam, Linear(100.0), offset=[0.0, 0.0, 0.1])
    comp = DiscreteSystem(model)
    assert comp.interfaces[0].npoints == 8
    assert _mechanism_message(model, comp) == ""
    model, beam = _model(2)
    model.foundation(beam, Linear(10.0))
    model.fix(beam, 1, ["theta^1"])
    assert _mechanism_message(model, DiscreteSystem(model)) == ""


def test_default_cutoff_bonds_facing_layers_and_not_the_overhang():
    a = _beam(4, "a", end=(2.0, 0.0, 0.0))
    b = _beam(2, "b", start=(0.0, 0.0, 0.1), end=(1.0, 0.0, 0.1))
    model = sr.Model([a, b])
    model.clamp(a, "start")
    model.clamp(b, "start")
    model.interface(a, b, Linear(1.0), offset_a=[0, 0, 0.05], offset_b=[0, 0, -0.05])
    from skfem_reissner.solvers.system import DiscreteSystem

    itf = DiscreteSystem(model).interfaces[0]
    # the points of a up to one element length (0.5) beyond the end of b
    assert itf.arclength.max() <= 1.5 and itf.arclength.min() < 0.2
    explicit = sr.Model([a, b])
    explicit.interface(a, b, Linear(1.0), offset_a=[0, 0, 0.05], offset_b=[0, 0, -0.05],
                       cutoff=10.0)
    assert DiscreteSystem(explicit).interfaces[0].npoints == 8  # all of a's Gauss points


def test_far_layers_bond_with_an_explicit_cutoff():
    model = _two_layers(dz=100.0, cutoff=200.0)()
    from skfem_reissner.solvers.system import DiscreteSystem

    assert DiscreteSystem(model).interfaces[0].npoints == 4


def test_case_count():
    assert len(CASES) + len(FILE_CASES) >= 150


def test_arc_length_bounds_below_the_first_step_are_valid():
    # a path sampled finer than its first step (the benchmarks' resolution
    # studies): max_arc_length < 1 is a valid bound, only min > max is not
    arc = sr.ArcLengthSettings(max_arc_length=0.7)
    assert arc.max_arc_length == 0.7
