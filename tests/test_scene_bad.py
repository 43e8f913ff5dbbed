"""Bad scene files: each is refused with a one-line SceneError naming the file and the key."""

import re

import pytest

from skfem_reissner.scene import SceneError, load_scene

BASE = """
[solver]
method = "newton"
steps = 1

[output]
folder = "out"

[sections.s]
kind = "stiffness"
EA = 1e4
GA2 = 1e4
GA3 = 1e4
GJ = 1.0
EI2 = 1.0
EI3 = 1.0

[[layers]]
name = "lower"
section = "s"
line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }

[[layers]]
name = "upper"
section = "s"
line = { start = [0, 0, 0.1], end = [1, 0, 0.1], nelems = 4 }

[[supports]]
layer = "lower"
at = "start"
type = "clamp"

[[supports]]
layer = "upper"
at = "end"
type = "prescribe"
displacement = [0.01, 0, 0]
rotation = [0, 0, 0]

[[loads]]
layer = "lower"
at = "end"
force = [0, 0, -1e-3]

[[interfaces]]
a = "lower"
b = "upper"
law = { kind = "linear", k = 1e3 }
offset_a = [0, 0, 0.05]
offset_b = [0, 0, -0.05]
cutoff = 0.01
"""

LOWER_LINE = "line = { start = [0, 0, 0], end = [1, 0, 0], nelems = 4 }"
LAW = 'law = { kind = "linear", k = 1e3 }'
FORCE = "force = [0, 0, -1e-3]"
CLAMP = 'at = "start"\ntype = "clamp"'
DISP = "displacement = [0.01, 0, 0]"
STEPS = "steps = 1\n"
FOLDER = 'folder = "out"'
EA = "EA = 1e4"
CUTOFF = "cutoff = 0.01"


def rec(body: str) -> str:
    """A [[recorders]] table."""
    return "\n[[recorders]]\n" + body.strip() + "\n"


NODE_REC = 'kind = "node"\nlayer = "lower"\nat = "end"\nquantity = "displacement"\n'
ITF_REC = 'kind = "interface"\nquantity = "gap"\n'
RECT = 'kind = "rectangle"\nwidth = 1.0\nheight = 1.0\nE = 1e4\n'
STIFF = ('kind = "stiffness"\nEA = 1e4\nGA2 = 1e4\nGA3 = 1e4\nGJ = 1.0\nEI2 = 1.0\n'
         "EI3 = 1.0\n")


def case(name, key, old=None, new=None, add="", sets=(), more=()):
    """A bad scene: the base with ``old`` replaced by ``new`` (and the pairs ``more``),
    ``add`` appended and the overrides ``sets``; ``key`` is the key to be named."""
    edits = ((old, new),) if old is not None else ()
    return pytest.param(edits + tuple(more), add, tuple(sets), key, id=name)


CASES = [
    # strict booleans
    case("follower string", "loads[0].follower", FORCE, FORCE + '\nfollower = "false"'),
    case("follower integer", "loads[0].follower", FORCE, FORCE + "\nfollower = 0"),
    case("vtk no", "output.vtk", FOLDER, FOLDER + '\nvtk = "no"'),
    case("vtk one", "output.vtk", FOLDER, FOLDER + "\nvtk = 1"),
    case("deformed zero", "output.deformed", FOLDER, FOLDER + "\ndeformed = 0"),
    case("summary yes", "recorders[0].summary", add=rec(ITF_REC + 'summary = "yes"')),
    case("curve true", "curve", sets=["curve=true"]),
    case("set vtk ture", "output.vtk", sets=["output.vtk=ture"]),
    # integers are integers
    case("nelems 2.5", "layers[0].line.nelems", LOWER_LINE, LOWER_LINE.replace("4 }", "2.5 }")),
    case("nelems true", "layers[0].line.nelems", LOWER_LINE,
         LOWER_LINE.replace("4 }", "true }")),
    case("nelems zero", "layers[0].line.nelems", LOWER_LINE, LOWER_LINE.replace("4 }", "0 }")),
    case("support at 2.5", "supports[0].at", CLAMP, CLAMP.replace('"start"', "2.5")),
    case("support at true", "supports[0].at", CLAMP, CLAMP.replace('"start"', "true")),
    case("steps float", "solver.steps", STEPS, "steps = 1.0\n"),
    case("steps zero", "solver.steps", STEPS, "steps = 0\n"),
    case("every float", "output.every", FOLDER, FOLDER + "\nevery = 2.0"),
    case("order true", "interfaces[0].order", CUTOFF, CUTOFF + "\norder = true"),
    case("order nine", "interfaces[0].order", CUTOFF, CUTOFF + "\norder = 9"),
    case("checkpoint negative", "output.checkpoint_every", FOLDER,
         FOLDER + "\ncheckpoint_every = -1"),
    case("checkpoint zero", "output.checkpoint_every", FOLDER, FOLDER + "\ncheckpoint_every = 0"),
    case("max_iterations zero", "solver.max_iterations", STEPS, STEPS + "max_iterations = 0\n"),
    # numbers are numbers
    case("EA true", "sections.s.EA", EA, "EA = true"),
    case("EA string", "sections.s.EA", EA, 'EA = "1e4"'),
    case("EA negative", "sections.s.EA", EA, "EA = -1e4"),
    case("cutoff false", "interfaces[0].cutoff", CUTOFF, "cutoff = false"),
    case("cutoff inf", "interfaces[0].cutoff", CUTOFF, "cutoff = inf"),
    case("force bool component", "loads[0].force", FORCE, "force = [0, true, 0]"),
    case("force nan", "loads[0].force", FORCE, "force = [nan, 0, 0]"),
    case("law k true", "interfaces[0].law.k", LAW, 'law = { kind = "linear", k = true }'),
    case("law k negative", "interfaces[0].law.k", LAW, 'law = { kind = "linear", k = -1.0 }'),
    case("law k two values", "interfaces[0].law.k", LAW,
         'law = { kind = "linear", k = [1.0, 2.0] }'),
    case("nu too large", "sections.s.nu", STIFF, RECT + "nu = 0.7\n"),
    case("G and nu", "sections.s.nu", STIFF, RECT + "nu = 0.3\nG = 1e3\n"),
    case("width negative", "sections.s.width", STIFF,
         RECT.replace("width = 1.0", "width = -1.0") + "nu = 0.3\n"),
    case("arc angle zero", "layers[0].arc.angle", LOWER_LINE,
         "arc = { radius = 1.0, angle = 0.0, nelems = 4 }"),
    # vectors of the right length
    case("force two values", "loads[0].force", FORCE, "force = [0, 0]"),
    case("line start two values", "layers[0].line.start", LOWER_LINE,
         LOWER_LINE.replace("start = [0, 0, 0]", "start = [0, 0]")),
    case("displacement four values", "supports[1].displacement", DISP,
         "displacement = [0.01, 0, 0, 0]"),
    case("displacement text component", "supports[1].displacement", DISP,
         'displacement = [0.01, "x", 0]'),
    case("offset one value", "interfaces[0].offset_a", "offset_a = [0, 0, 0.05]",
         "offset_a = [0]"),
    case("offset string", "interfaces[0].offset_a", "offset_a = [0, 0, 0.05]",
         'offset_a = "top"'),
    case("reference two values", "layers[0].reference", LOWER_LINE,
         LOWER_LINE + "\nreference = [0, 1]"),
    case("twist per node wrong length", "layers[0].twist", LOWER_LINE,
         LOWER_LINE + "\ntwist = [0.0, 0.1]"),
    case("twist string", "layers[0].twist", LOWER_LINE, LOWER_LINE + '\ntwist = "none"'),
    # unknown keys at every level
    case("unknown top key", "colour", "\n[solver]", '\ncolour = "red"\n[solver]'),
    case("unknown solver key", "solver.tolerance", STEPS, STEPS + "tolerance = 1e-8\n"),
    case("unknown output key", "output.format", FOLDER, FOLDER + '\nformat = "vtk"'),
    case("unknown section key", "sections.s.density", EA, EA + "\ndensity = 2.7"),
    case("unknown layer key", "layers[0].colour", LOWER_LINE, LOWER_LINE + '\ncolour = "red"'),
    case("unknown line key", "layers[0].line.ends", LOWER_LINE,
         LOWER_LINE.replace("nelems = 4", "nelems = 4, ends = 2")),
    case("unknown support key", "supports[0].stiffness", CLAMP, CLAMP + "\nstiffness = 1.0"),
    case("unknown load key", "loads[0].forse", FORCE, "forse = [0, 0, -1e-3]"),
    case("unknown interface key", "interfaces[0].gap", CUTOFF, CUTOFF + "\ngap = 0.1"),
    case("unknown law key", "interfaces[0].law.kk", LAW,
         'law = { kind = "linear", k = 1e3, kk = 1.0 }'),
    case("unknown unilateral key", "interfaces[0].law.unilateral.x", LAW,
         'law = { kind = "linear", k = 1e3, unilateral = { k = 1.0, x = 1 } }'),
    case("unknown recorder key", "recorders[0].where", add=rec(NODE_REC + "where = 1")),
    case("unknown curve key", "curve.direction", add="\n[curve]\ndirection = 1\n"),
    case("stiffness section with width", "sections.s.width", EA, EA + "\nwidth = 1.0"),
    case("clamp with displacement", "supports[0].displacement", CLAMP,
         CLAMP + "\ndisplacement = [0, 0, 0]"),
    case("newton with initial_increment", "solver.initial_increment", STEPS,
         STEPS + "initial_increment = 0.1\n"),
    case("arc-length with steps", "solver.steps", sets=['solver.method="arc-length"']),
    case("linear law with d0", "interfaces[0].law.d0", LAW,
         'law = { kind = "linear", k = 1e3, d0 = 0.1 }'),
    # unknown names
    case("unknown section", "layers[0].section", 'section = "s"\nline = { start = [0, 0, 0]',
         'section = "t"\nline = { start = [0, 0, 0]'),
    case("unknown support layer", "supports[0].layer", 'layer = "lower"\nat = "start"',
         'layer = "middle"\nat = "start"'),
    case("unknown interface layer", "interfaces[0].b", 'b = "upper"', 'b = "middle"'),
    case("unknown recorder layer", "recorders[0].layer",
         add=rec(NODE_REC.replace('"lower"', '"middle"'))),
    case("unknown section kind", "sections.s.kind", 'kind = "stiffness"', 'kind = "square"'),
    case("unknown support type", "supports[0].type", CLAMP, CLAMP.replace("clamp", "hinge")),
    case("unknown law kind", "interfaces[0].law.kind", LAW, 'law = { kind = "cubic", k = 1.0 }'),
    case("unknown method", "solver.method", 'method = "newton"', 'method = "euler"'),
    case("unknown constraint", "solver.constraint", STEPS, "",
         sets=['solver.method="arc-length"', 'solver.constraint="sphere"']),
    case("unknown frame", "interfaces[0].frame", CUTOFF, CUTOFF + '\nframe = "local"'),
    # nodes of a layer
    case("support node out of range", "supports[0].at", CLAMP, CLAMP.replace('"start"', "99")),
    case("load node negative out of range", "loads[0].at", 'at = "end"\nforce', "at = -6\nforce"),
    case("load unknown boundary", "loads[0].at", 'at = "end"\nforce', 'at = "tip"\nforce'),
    case("moment without at", "loads[0].at", 'at = "end"\nforce = [0, 0, -1e-3]',
         "moment = [0, 0, 1e-3]"),
    case("distributed load with at", "loads[0].at", FORCE, "distributed_force = [0, 0, -1e-3]"),
    case("load without a vector", "loads[0].force", 'at = "end"\nforce = [0, 0, -1e-3]',
         'at = "end"'),
    case("moment with follower", "loads[0].follower", FORCE,
         "moment = [0, 0, 1e-3]\nfollower = true"),
    # supports
    case("fix with unknown dof", "supports[0].dofs", CLAMP,
         'at = "start"\ntype = "fix"\ndofs = ["r^4"]'),
    case("fix with dof index", "supports[0].dofs", CLAMP, 'at = "start"\ntype = "fix"\ndofs = [0]'),
    case("fix without dofs", "supports[0].dofs", CLAMP, 'at = "start"\ntype = "fix"'),
    case("prescribe all free", "supports[1].displacement", DISP + "\nrotation = [0, 0, 0]",
         'displacement = ["free", "free", "free"]'),
    case("prescribe nothing", "supports[1].displacement", DISP + "\nrotation = [0, 0, 0]", ""),
    case("mechanism", "supports", CLAMP, CLAMP.replace("clamp", "pin"),
         more=[(BASE[BASE.index("[[interfaces]]"):], "")]),
    # layers
    case("no layers", "layers", sets=["layers=[]"]),
    case("layers as a table", "layers", sets=['layers={name="x"}']),
    case("supports as a table", "supports", sets=['supports={layer="lower"}']),
    case("sections not a table", "sections", sets=["sections=5"]),
    case("duplicate layer name", "layers[1].name", 'name = "upper"', 'name = "lower"'),
    case("layer name with a space", "layers[0].name", 'name = "lower"', 'name = "lo wer"'),
    case("two geometries", "layers[0]", LOWER_LINE,
         LOWER_LINE + "\narc = { radius = 1.0, angle = 1.0, nelems = 4 }"),
    case("line of zero length", "layers[0].line", LOWER_LINE,
         LOWER_LINE.replace("end = [1, 0, 0]", "end = [0, 0, 0]")),
    case("mesh file missing", "layers[0].mesh.file", LOWER_LINE,
         'mesh = { file = "nowhere.msh" }'),
    case("mesh file a number", "layers[0].mesh.file", LOWER_LINE, "mesh = { file = 3 }"),
    # interfaces
    case("tanh without d0", "interfaces[0].law.d0", LAW, 'law = { kind = "tanh", k = 1e3, w = 0.1 }'),
    case("unilateral sign two", "interfaces[0].law.unilateral.sign", LAW,
         'law = { kind = "linear", k = 1e3, unilateral = { k = 1.0, sign = 2 } }'),
    case("unilateral component three", "interfaces[0].law.unilateral.component", LAW,
         'law = { kind = "linear", k = 1e3, unilateral = { k = 1.0, component = 3 } }'),
    case("region a number", "interfaces[0].region", CUTOFF, CUTOFF + "\nregion = 5"),
    case("region half interval", "interfaces[0].region", CUTOFF, CUTOFF + "\nregion = [[0.5]]"),
    case("region reversed", "interfaces[0].region", CUTOFF, CUTOFF + "\nregion = [0.8, 0.2]"),
    case("region outside", "interfaces[0].region", CUTOFF, CUTOFF + "\nregion = [5.0, 6.0]"),
    case("region unknown tag", "interfaces[0].region", CUTOFF, CUTOFF + '\nregion = "glued"'),
    case("interface with itself", "interfaces[0].b", 'b = "upper"', 'b = "lower"'),
    case("interface with offset", "interfaces[0].offset", CUTOFF, CUTOFF + "\noffset = [0, 0]"),
    case("foundation with offset_a", "interfaces[0].offset_a", 'b = "upper"\n', ""),
    case("never within reach", "interfaces", CUTOFF, "cutoff = 1e-6",
         more=[("offset_b = [0, 0, -0.05]", "offset_b = [0, 0, 0.05]")]),
    case("law missing", "interfaces[0].law", LAW, ""),
    # solver
    case("negative arc length", "solver.max_arc_length", STEPS, "", sets=[
        'solver.method="arc-length"', "solver.max_arc_length=-1"]),
    # outputs
    case("folder a number", "output.folder", FOLDER, "folder = 5"),
    case("folder empty", "output.folder", FOLDER, 'folder = ""'),
    case("every and steps", "output.steps", FOLDER, FOLDER + "\nevery = 2\nsteps = [0, 4]"),
    case("steps twice", "output.steps", FOLDER, FOLDER + "\nsteps = [1, 1]"),
    case("steps first", "output.steps", FOLDER, FOLDER + '\nsteps = "first"'),
    case("steps negative", "output.steps[0]", FOLDER, FOLDER + "\nsteps = [-1]"),
    case("steps empty", "output.steps", FOLDER, FOLDER + "\nsteps = []"),
    case("output steps float", "output.steps[1]", FOLDER, FOLDER + "\nsteps = [0, 2.5]"),
    # recorders
    case("recorder kind", "recorders[0].kind", add=rec('kind = "stress"')),
    case("recorder quantity", "recorders[0].quantity",
         add=rec(NODE_REC.replace('"displacement"', '"velocity"'))),
    case("recorder quantity missing", "recorders[0].quantity",
         add=rec('kind = "node"\nlayer = "lower"\nat = "end"')),
    case("recorder quantity of another kind", "recorders[0].quantity",
         add=rec('kind = "element"\nlayer = "lower"\nat = 0\nquantity = "displacement"')),
    case("recorder component zero", "recorders[0].components",
         add=rec(NODE_REC + "components = [0]")),
    case("recorder component four", "recorders[0].components",
         add=rec(NODE_REC + "components = [4]")),
    case("recorder component twice", "recorders[0].components",
         add=rec(NODE_REC + "components = [1, 1]")),
    case("recorder component string", "recorders[0].components",
         add=rec(NODE_REC + 'components = ["x"]')),
    case("recorder duplicate name", "recorders[1].name",
         add=rec(NODE_REC + 'name = "a"') + rec(NODE_REC + 'name = "a"')),
    case("recorder duplicate default name", "recorders[1].name",
         add=rec(NODE_REC) + rec(NODE_REC + "components = [1]")),
    case("recorder named steps", "recorders[0].name", add=rec(NODE_REC + 'name = "steps"')),
    case("recorder name with a slash", "recorders[0].name",
         add=rec(NODE_REC + 'name = "a/b"')),
    case("recorder node out of range", "recorders[0].at",
         add=rec(NODE_REC.replace('at = "end"', "at = [0, 99]"))),
    case("recorder node 2.5", "recorders[0].at",
         add=rec(NODE_REC.replace('at = "end"', "at = 2.5"))),
    case("recorder node twice", "recorders[0].at",
         add=rec(NODE_REC.replace('at = "end"', 'at = ["end", 4]'))),
    case("recorder element out of range", "recorders[0].at",
         add=rec('kind = "element"\nlayer = "lower"\nat = [4]\nquantity = "strain"')),
    case("recorder element by name", "recorders[0].at",
         add=rec('kind = "element"\nlayer = "lower"\nat = "end"\nquantity = "strain"')),
    case("recorder reaction without support", "recorders[0].at",
         add=rec('kind = "reaction"\nlayer = "lower"\nat = "end"')),
    case("recorder interface point out of range", "recorders[0].at",
         add=rec(ITF_REC + "at = [0, 10000]")),
    case("recorder interface at a name", "recorders[0].at", add=rec(ITF_REC + 'at = "end"')),
    case("recorder bond with components", "recorders[0].components",
         add=rec('kind = "interface"\nquantity = "bond"\ncomponents = [1]')),
    case("recorder interface index", "recorders[0].interface",
         add=rec(ITF_REC + "interface = 3")),
    case("recorder interface with layer", "recorders[0].layer",
         add=rec(ITF_REC + 'layer = "lower"')),
    case("recorders as a table", "recorders", add='\n[recorders]\nkind = "node"\n'),
    # curve
    case("curve at an unprescribed support", "curve.at",
         add='\n[curve]\nlayer = "lower"\nat = "start"\n'),
    case("curve component four", "curve.component", add="\n[curve]\ncomponent = 4\n"),
    case("curve free component", "curve.component", DISP,
         'displacement = [0.01, "free", 0]', add="\n[curve]\ncomponent = 2\n"),
    case("curve layer without at", "curve.at", add='\n[curve]\nlayer = "upper"\n'),
    case("curve named like a recorder", "curve.name",
         add='\n[curve]\nname = "a"\n' + rec(NODE_REC + 'name = "a"')),
    case("curve a number", "curve", sets=["curve=5"]),
    case("curve without a prescribed support", "curve.layer", DISP + "\nrotation = [0, 0, 0]",
         'rotation = [0, 0, 0]', add="\n[curve]\n"),
    # overrides
    case("set without equals", "--set solver.steps", sets=["solver.steps"]),
    case("set index out of range", "--set interfaces.3.law.k=1", sets=["interfaces.3.law.k=1"]),
    case("set indexing a number", "--set solver.steps.x=1", sets=["solver.steps.x=1"]),
    case("set array with a name", "--set layers.first.name=a", sets=["layers.first.name=a"]),
    case("set empty key", "--set =3", sets=["=3"]),
    case("set empty segment", "--set solver..steps=3", sets=["solver..steps=3"]),
    case("set index of a missing array", "--set recorders.0.kind=node",
         sets=["recorders.0.kind=node"]),
    case("set value refused by the check", "interfaces[0].law.unilateral.k",
         sets=["interfaces.0.law.unilateral.k=ture"]),
    case("set string for integer", "solver.steps", sets=["solver.steps=two"]),
]


@pytest.mark.parametrize("edits, add, sets, key", CASES)
def test_bad_scene_is_refused_naming_the_key(tmp_path, edits, add, sets, key):
    text = BASE
    for old, new in edits:
        assert old in text, f"test case does not apply: {old!r} not in the base scene"
        text = text.replace(old, new, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text + add)
    with pytest.raises(SceneError) as err:
        load_scene(path, sets)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {key}: "), msg
    assert len(msg) > len(f"{path}: {key}: ") + 5  # says what is wrong


def test_enough_bad_cases():
    assert len(CASES) >= 45
    assert len({c.id for c in CASES}) == len(CASES)


def test_the_base_scene_is_good(tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(BASE)
    scene = load_scene(path)
    assert scene.curve is not None and len(scene.model.interfaces) == 1


@pytest.mark.parametrize("text, match", [
    ("[solver\nsteps = 1", "not valid TOML"),
    ("a = 1\na = 2", "not valid TOML"),
])
def test_files_that_are_not_toml(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError, match=match) as err:
        load_scene(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(SceneError, match=re.escape(f"{tmp_path / 'none.toml'}: scene file")):
        load_scene(tmp_path / "none.toml")
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path)  # a folder
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'a = "\xe9"\n')
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(path)
    good = tmp_path / "good.toml"
    good.write_text(BASE)
    with pytest.raises(SceneError, match=r"--set: overrides must be a list"):
        load_scene(good, "solver.steps=2")


RICH = (BASE.replace(LAW, 'law = { kind = "tanh", k = 1e3, d0 = 0.1, w = 0.01, '
                          "unilateral = { k = 1.0, component = 2, sign = 1 } }")
        .replace(CUTOFF, CUTOFF + '\nregion = [[0.0, 1.0]]\nframe = "global"\norder = 2')
        .replace(STEPS, STEPS + "max_iterations = 20\nmax_steps = 100\n")
        .replace(FOLDER, FOLDER + "\nvtk = true\nevery = 2\ndeformed = false\n"
                                  "checkpoint_every = 3")
        + rec(NODE_REC + "components = [1, 3]") + rec(ITF_REC + "summary = true")
        + rec('kind = "element"\nlayer = "lower"\nat = [0]\nquantity = "strain"')
        + rec('kind = "reaction"\nlayer = "upper"\nat = "end"\nquantity = "moment"')
        + '\n[curve]\nlayer = "upper"\nat = "end"\ncomponent = 1\nname = "c"\n')


def _leaves(data, prefix=()):
    """Dotted paths of every value in scene data."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, (*prefix, str(i)))
    if prefix:
        yield ".".join(prefix)


def test_every_value_of_a_scene_replaced_by_a_wrong_type_is_a_scene_error(tmp_path):
    """Whatever key gets a bool, a string, a fraction or a table: only SceneError, one line."""
    import tomllib

    path = tmp_path / "rich.toml"
    path.write_text(RICH)
    scene = load_scene(path)
    assert len(scene.recorders) == 5 and scene.curve.name == "c"
    leaves = list(_leaves(tomllib.loads(RICH)))
    assert len(leaves) > 100
    refused = 0
    for leaf in leaves:
        for value in ("true", '"x"', "2.5", "{}"):
            try:
                load_scene(path, [f"{leaf}={value}"])
            except SceneError as err:
                msg = str(err)
                assert msg.startswith(f"{path}: ") and "\n" not in msg, (leaf, value, msg)
                refused += 1
    # a few values fit (a folder "x", a length 2.5, a count of steps 2.5 does not): most do not
    assert refused > 0.9 * 4 * len(leaves)


def test_bad_mesh_files_name_the_mesh_keys(tmp_path):
    import numpy as np

    import skfem_reissner as sr

    mesh = sr.line_mesh([0, 0, 0], [1, 0, 0], 4)
    mesh = mesh.with_subdomains({"bonded": np.arange(4)})
    sr.save_mesh(mesh, tmp_path / "lower.msh")
    (tmp_path / "junk.msh").write_text("this is not a mesh\n")
    path = tmp_path / "bad.toml"
    for spec, key in (('mesh = { file = "lower.msh", group = "plates" }', "layers[0].mesh.group"),
                      ('mesh = { file = "junk.msh" }', "layers[0].mesh.file"),
                      ('mesh = { file = "lower.msh", group = 1 }', "layers[0].mesh.group"),
                      ('mesh = { file = "lower.msh", name = "x" }', "layers[0].mesh.name")):
        path.write_text(BASE.replace(LOWER_LINE, spec))
        with pytest.raises(SceneError) as err:
            load_scene(path)
        assert str(err.value).startswith(f"{path}: {key}: ") and "\n" not in str(err.value)
    path.write_text(BASE.replace(LOWER_LINE, 'mesh = { file = "lower.msh", group = "bonded" }'))
    assert load_scene(path).model.beams[0].nelems == 4
