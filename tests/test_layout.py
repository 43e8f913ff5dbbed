"""The package layout: imports run downward, and the old module names still import."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import skfem_reissner as sr

PACKAGE = Path(sr.__file__).parent

# Layers from the bottom up (docs/index.md, "Package layout"): a module may
# import from its own layer and the layers below it.
LAYER = {"_jit": 0, "_precompile": 0, "_parallel": 0, "_threads": 0, "_checks": 0, "_modules": 0, "_moved": 0,
         "progress": 0, "math": 1, "mesh": 2, "linalg": 3, "beam": 4, "interface": 5,
         "model": 6, "solvers": 7, "post": 8, "scene": 9, "runs": 9, "testing": 9,
         "examples": 9, "apps": 10, "cli": 11, "__init__": 12, "__main__": 12}

# Upward imports made inside a function, where the layer below needs an object
# of the one above at run time only; each is named here so that a new one is a
# decision, not an accident.
LAZY_UPWARD = {
    ("interface/interfaces", "solvers.state"),  # the state of the pairing's reference
    ("model", "solvers.state"),  # Model.initial_state
    ("solvers/adaptive", "post.recorders"),  # the rounds' outputs on refined meshes
}


def _imports():
    """(module path, imported module, made inside a function) of the package."""
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("").as_posix()
        parts = ["skfem_reissner", *rel.split("/")[:-1]]
        tree = ast.parse(path.read_text())
        top = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = parts[: len(parts) - node.level + 1]
                base += node.module.split(".") if node.module else []
                names = [base] if node.module else [base + [a.name] for a in node.names]
                for name in names:
                    if len(name) > 1:
                        yield rel, ".".join(name[1:]), id(node) not in top


def test_every_module_has_a_layer():
    tops = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in PACKAGE.rglob("*.py")}
    assert tops - {"__pycache__"} <= set(LAYER), tops - set(LAYER)


def test_imports_run_downward():
    upward, lazy = [], set()
    for rel, target, inside in _imports():
        mine, theirs = rel.split("/")[0], target.split(".")[0]
        if theirs not in LAYER:  # a name of the package (__version__), not a module
            continue
        if mine == theirs or LAYER[theirs] <= LAYER[mine]:
            continue
        if inside and (rel, target) in LAZY_UPWARD:
            lazy.add((rel, target))
        else:
            upward.append(f"{rel} imports {target}")
    assert not upward, upward
    assert lazy == LAZY_UPWARD  # an entry no longer needed is taken out


def test_the_linear_algebra_knows_nothing_of_beams():
    for rel, target, _ in _imports():
        if rel.startswith("linalg/"):
            assert target.split(".")[0] in ("linalg", "math", "_jit", "_parallel", "_threads",
                                            "_checks"), (rel, target)


@pytest.mark.parametrize("old", sorted(sr.MOVED_MODULES))
def test_old_module_names_give_the_module_itself(old):
    new = importlib.import_module(f"skfem_reissner.{sr.MOVED_MODULES[old]}")
    assert importlib.import_module(f"skfem_reissner.{old}") is new
    assert getattr(sr, old) is new
    # it keeps its own spec: relative imports inside its functions check that
    # the spec's parent is the module's package (an ImportWarning otherwise)
    assert new.__spec__.name == new.__name__ and new.__spec__.parent == new.__package__


def test_the_old_solver_module_keeps_its_names():
    from skfem_reissner.solver import (  # noqa: F401 - importable is the test
        DOF_NAMES,
        ArcLengthSettings,
        Checkpoint,
        MechanismError,
        NewtonSettings,
        Result,
        State,
        StepObserver,
        apply_increment,
        load_result,
        solve,
        solve_path,
    )

    assert solve is sr.solve and State is sr.State and NewtonSettings is sr.NewtonSettings
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = importlib.import_module("skfem_reissner.solver").nothing


def test_an_unknown_module_is_still_an_error():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("skfem_reissner.fast_kernels")
    with pytest.raises(AttributeError):
        sr.fast_kernels  # noqa: B018
