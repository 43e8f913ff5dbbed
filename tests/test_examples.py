"""Every example runs and checks its own answer (module-level asserts); the example
scenes shipped with the package are listed, found and copied out."""

import runpy
import sys
from pathlib import Path

import pytest

from skfem_reissner.examples import copy_example, example_path, list_examples
from skfem_reissner.scene import load_scene

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))
SCENES = ["shear_test", "shear_test_mesh"]


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_checks_itself(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = runpy.run_path(str(path), run_name="example")
    assert namespace  # ran to the end: its own assertions held


def test_examples_found():
    assert {p.stem for p in EXAMPLES} >= {"shear_test", "bend45", "rollup",
                                          "delaminated_cantilever", "meshes_tour"}


def test_list_examples():
    assert list_examples() == SCENES


@pytest.mark.parametrize("name", SCENES)
def test_example_path_is_the_scene_in_the_package(name):
    path = example_path(name)
    assert path.is_file() and path.name == f"{name}.toml"
    assert path.parent == Path(__file__).parent.parent / "skfem_reissner" / "examples"


@pytest.mark.parametrize("name", SCENES)
def test_example_output_folder_is_relative_to_the_working_directory(name):
    folder = tomllib.loads(example_path(name).read_text())["output"]["folder"]
    assert folder == f"out/{name}_scene"


@pytest.mark.parametrize("call", [example_path, copy_example])
def test_unknown_example_lists_the_known_ones(call, tmp_path):
    with pytest.raises(ValueError, match="'nowhere'.*shear_test, shear_test_mesh"):
        call("nowhere") if call is example_path else call("nowhere", tmp_path)
    assert not any(tmp_path.iterdir())


def test_copy_example_copies_the_scene_alone(tmp_path):
    scene = copy_example("shear_test", tmp_path)
    assert scene == tmp_path / "shear_test.toml"
    assert scene.read_bytes() == example_path("shear_test").read_bytes()
    assert [p.name for p in tmp_path.iterdir()] == ["shear_test.toml"]


def test_copy_example_copies_the_meshes_a_scene_reads(tmp_path):
    folder = tmp_path / "new" / "folder"  # created
    scene = copy_example("shear_test_mesh", folder)
    assert scene == folder / "shear_test_mesh.toml"
    source = example_path("shear_test_mesh").parent
    copied = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    assert copied == ["meshes/shear_lower.msh", "meshes/shear_upper.msh",
                      "shear_test_mesh.toml"]
    for name in copied:
        assert (folder / name).read_bytes() == (source / name).read_bytes()
    model = load_scene(scene)  # the copy stands alone: its meshes are found
    assert model is not None


def test_copy_example_into_the_working_directory_by_default(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = copy_example("shear_test")
    assert scene == Path("shear_test.toml") and scene.is_file()


@pytest.mark.parametrize("existing", ["shear_test_mesh.toml", "meshes/shear_upper.msh"])
def test_copy_example_refuses_to_overwrite(tmp_path, existing):
    (tmp_path / existing).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / existing).write_text("mine")
    with pytest.raises(FileExistsError, match=Path(existing).name):
        copy_example("shear_test_mesh", tmp_path)
    assert (tmp_path / existing).read_text() == "mine"  # untouched
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert files == [tmp_path / existing]  # nothing else copied either
