"""Every example runs and checks its own answer (module-level asserts)."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_checks_itself(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = runpy.run_path(str(path), run_name="example")
    assert namespace  # ran to the end: its own assertions held


def test_examples_found():
    assert {p.stem for p in EXAMPLES} >= {"shear_test", "bend45", "rollup",
                                          "delaminated_cantilever", "meshes_tour"}
