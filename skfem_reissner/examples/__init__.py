"""Example scenes shipped with the package.

The scenes are TOML files in this package's folder (``skfem_reissner/examples/``);
the gmsh line meshes they read sit in its ``meshes/`` subfolder, named in a scene
relative to the scene file. :func:`copy_example` copies a scene and the meshes it
reads into a folder of one's own, where ``skfem-reissner run NAME.toml`` solves it.

Examples
--------
>>> from skfem_reissner.examples import list_examples, example_path
>>> list_examples()
['shear_test', 'shear_test_mesh']
>>> example_path("shear_test").name
'shear_test.toml'
"""

from __future__ import annotations

import shutil
import sys
from importlib import resources
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["copy_example", "example_path", "list_examples"]


def _folder() -> Path:
    """The folder of the installed example scenes."""
    return Path(str(resources.files(__name__)))


def list_examples() -> list[str]:
    """The names of the example scenes shipped with the package.

    Returns
    -------
    list of str
        The scene names (the file names without ``.toml``), sorted.

    Examples
    --------
    >>> from skfem_reissner.examples import list_examples
    >>> "shear_test" in list_examples()
    True
    """
    return sorted(p.stem for p in _folder().glob("*.toml"))


def example_path(name: str) -> Path:
    """The scene file of an example inside the installed package.

    Parameters
    ----------
    name : str
        The name of the example, one of :func:`list_examples`.

    Returns
    -------
    pathlib.Path
        The path of the scene file ``NAME.toml``.

    Raises
    ------
    ValueError
        If no example has this name; the message lists the known ones.

    Examples
    --------
    >>> from skfem_reissner.examples import example_path
    >>> example_path("shear_test_mesh").is_file()
    True
    """
    known = list_examples()
    if name not in known:
        raise ValueError(f"unknown example {name!r}; the examples are: {', '.join(known)}")
    return _folder() / f"{name}.toml"


def _mesh_files(scene: Path) -> list[str]:
    """The mesh files a scene reads, as written in it (relative to the scene)."""
    with open(scene, "rb") as f:
        data = tomllib.load(f)
    files = []
    for layer in data.get("layers", []):
        mesh = layer.get("mesh")
        if isinstance(mesh, dict) and "file" in mesh:
            files.append(str(mesh["file"]))
    return files


def copy_example(name: str, folder: str | Path = ".") -> Path:
    """Copy an example scene and the mesh files it reads into a folder.

    The mesh files keep their place relative to the scene (``meshes/...``), so the
    copied scene runs as it stands: ``skfem-reissner run NAME.toml`` in ``folder``.
    Nothing is copied if any of the files exists already.

    Parameters
    ----------
    name : str
        The name of the example, one of :func:`list_examples`.
    folder : str or pathlib.Path, optional
        The folder to copy into (created if missing); the current directory by
        default.

    Returns
    -------
    pathlib.Path
        The path of the copied scene, ``folder / "NAME.toml"``.

    Raises
    ------
    ValueError
        If no example has this name; the message lists the known ones.
    FileExistsError
        If the scene or one of its mesh files exists in ``folder`` already; the
        message names the file.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from skfem_reissner.examples import copy_example
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     scene = copy_example("shear_test_mesh", folder)
    ...     print(scene.name, sorted(p.name for p in (Path(folder) / "meshes").iterdir()))
    shear_test_mesh.toml ['shear_lower.msh', 'shear_upper.msh']
    """
    source = example_path(name)
    target = Path(folder)
    pairs = [(source, target / source.name)]
    for mesh in _mesh_files(source):
        pairs.append((source.parent / mesh, target / mesh))
    for _, dest in pairs:
        if dest.exists():
            raise FileExistsError(
                f"{dest} exists already; copy the example {name!r} into another folder "
                "or remove the file first")
    for src, dest in pairs:
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dest)
    return pairs[0][1]
