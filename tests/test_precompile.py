"""The compile helper of a first run (skfem_reissner/_precompile.py)."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import time
import types

import numba
import numpy as np
import pytest

import skfem_reissner as sr
from skfem_reissner import _precompile as pc


def _plan_keys():
    return sorted({key for plan in pc.PLANS.values() for key in plan})


def test_the_record_holds_every_kernel_of_the_plans():
    record = pc.load_record()
    for key in _plan_keys():
        disp = getattr(importlib.import_module(key[0]), key[1])
        assert isinstance(disp, numba.core.registry.CPUDispatcher), key
        assert record.get(key), f"{key} has no recorded types: python -m " \
            "skfem_reissner._precompile --record"


def test_the_recorded_types_are_those_a_run_calls_the_kernels_with():
    # a stale record would make the helper compile versions no run loads
    from skfem_reissner.apps.shear_test import ShearTest, run_shear_test

    run_shear_test(ShearTest(nelems=4, max_steps=2))
    beam = sr.Beam(sr.arc_mesh(1.0, np.pi / 4, 4), sr.Section(1e4, 1e4, 1e4, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 1.0])
    assert sr.solve(model).converged
    record = pc.load_record()
    for key in _plan_keys():
        used = set(getattr(importlib.import_module(key[0]), key[1]).signatures)
        assert used & set(record[key]), (key, used, record[key])


def test_the_helper_compiles_into_the_cache_and_says_so(tmp_path):
    key = "skfem_reissner.solvers.passes:_scatter_rows"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), **{pc.ENV: "0"})
    proc = subprocess.run([sys.executable, "-m", "skfem_reissner._precompile", key],
                          capture_output=True, text=True, env=env, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines() == [f"done {key}"]
    assert list(tmp_path.rglob("passes._scatter_rows-*.nbi"))


def _fake_helper(script: str) -> pc.Helper:
    return pc.Helper(subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, text=True))


def test_waiting_ends_when_the_helper_reports_or_ends():
    helper = _fake_helper("import time; time.sleep(0.3); print('done a:b', flush=True); "
                          "time.sleep(0.3)")
    t0 = time.perf_counter()
    assert helper.wait(("a", "b"))
    assert time.perf_counter() - t0 >= 0.25
    assert not helper.wait(("c", "d"))  # the helper ended without it
    assert not helper.alive()


def test_waiting_is_bounded():
    helper = _fake_helper("import time; time.sleep(30)")
    try:
        t0 = time.perf_counter()
        assert not helper.wait(("a", "b"), limit=0.2)
        assert time.perf_counter() - t0 < 5
        # one wait that ran out is enough: the next ones do not wait
        t0 = time.perf_counter()
        assert not helper.wait(("c", "d"), limit=10)
        assert time.perf_counter() - t0 < 1
    finally:
        helper.stop()
    assert helper.process.poll() is not None


def test_a_claimed_kernel_waits_for_the_helper_before_it_compiles(monkeypatch):
    module = types.ModuleType("skfem_reissner_probe_module")

    @numba.njit
    def double(x):
        return 2 * x

    module.double = double
    monkeypatch.setitem(sys.modules, module.__name__, module)
    helper = _fake_helper("import time; time.sleep(0.3); "
                          "print('done skfem_reissner_probe_module:double', flush=True)")
    pc._claim(helper, (module.__name__, "double"))
    t0 = time.perf_counter()
    assert double(21) == 42
    assert time.perf_counter() - t0 >= 0.25  # waited for the report
    assert ("skfem_reissner_probe_module", "double") in helper.done


def test_off_by_environment_or_on_one_core(monkeypatch):
    monkeypatch.setenv(pc.ENV, "0")
    assert not pc.enabled()
    monkeypatch.setenv(pc.ENV, "1")
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert not pc.enabled()
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.delenv("NUMBA_CACHE_LOCATOR_CLASSES", raising=False)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    assert pc.enabled()


def test_an_unreadable_record_means_no_helper(tmp_path):
    bad = tmp_path / "record.pickle"
    bad.write_bytes(b"not a pickle")
    assert pc.load_record(bad) == {}
    assert pc.load_record(tmp_path / "missing.pickle") == {}


@pytest.mark.parametrize(("module", "plan"), [("skfem_reissner.interface.kernels", "interfaces"),
                                              ("skfem_reissner.solvers.passes", "beams"),
                                              ("skfem_reissner.beam.element", "beams")])
def test_the_plan_follows_the_first_kernel(module, plan):
    assert pc.plan_for(module) == plan


def test_a_launched_helper_imports_this_copy_and_reports(tmp_path, monkeypatch):
    # started from another folder: the helper still finds this package (it runs
    # in the folder that holds it) and reports the kernel done
    monkeypatch.chdir(tmp_path)
    key = ("skfem_reissner.solvers.passes", "_scatter_rows")
    helper = pc.launch([key])
    try:
        assert helper.wait(key, limit=300)
    finally:
        helper.stop()
