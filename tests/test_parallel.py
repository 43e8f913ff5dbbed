"""The threaded chunks of the compiled loops, the block helpers' single
signatures and the compile notice."""

import subprocess
import sys
import threading
import types

import numba
import numpy as np
import pytest

from skfem_reissner import progress
from skfem_reissner._parallel import run_chunks, run_tasks
from skfem_reissner.linalg import blocks as block_kernels
from skfem_reissner.linalg.blocks import _get, _put


def _fill(A, B):
    _put(A, 3, 0, B)
    _put(A, 0, 3, B)
    return _get(A, 3, 0)


def test_chunks_cover_the_range_once_and_run_on_several_threads():
    seen = []
    names = set()
    lock = threading.Lock()

    def record(out, start, stop):
        with lock:
            seen.append((start, stop))
            names.add(threading.current_thread().name)
        out[start:stop] += 1.0

    out = np.zeros(1001)
    run_chunks(record, 1001, 4, out)
    assert np.all(out == 1.0)  # every item once
    assert min(seen)[0] == 0 and max(seen)[1] == 1001 and len(seen) == 4
    assert len(names) >= 2  # the caller's thread and the pool's
    # one chunk: the caller's thread only; more chunks than items: one per item
    seen.clear()
    run_chunks(record, 3, 8, np.zeros(3))
    assert sorted(seen) == [(0, 1), (1, 2), (2, 3)]


def test_an_error_in_a_chunk_reaches_the_caller_after_every_chunk_finished():
    done = []

    def fail_late(out, start, stop):
        if start > 0:
            raise ZeroDivisionError(f"chunk at {start}")
        done.append(start)

    with pytest.raises(ZeroDivisionError, match="chunk at"):
        run_chunks(fail_late, 100, 3, None)
    assert done == [0]
    with pytest.raises(ValueError, match="second"):
        run_tasks(lambda: 1, lambda: (_ for _ in ()).throw(ValueError("second")))


def test_block_helpers_compile_once_and_take_constant_offsets():
    # a new kernel calls the helpers with constant offsets, which numba types
    # as literals: each helper keeps its one int64 signature (without it,
    # every combination of constants compiles a version of its own)
    # a kernel of the package, as numba sees it (the kernels' first
    # compilation compiles the helpers first)
    fill = types.FunctionType(_fill.__code__, {"_put": _put, "_get": _get}, "fill")
    fill.__module__ = "skfem_reissner._probe"
    fill = numba.njit(fill)
    A = np.zeros((6, 6))
    B = tuple(float(i) for i in range(9))
    assert fill(A, B) == B
    assert np.array_equal(A[3:, :3], np.arange(9.0).reshape(3, 3))
    assert np.array_equal(A[:3, 3:], np.arange(9.0).reshape(3, 3))
    for helper in (block_kernels._put, block_kernels._get):
        assert len(helper.signatures) == 1
        assert all(t == numba.int64 for t in helper.signatures[0][1:3])


def test_the_first_compilation_of_a_kernel_prints_one_line(capsys, monkeypatch):
    monkeypatch.setattr(progress, "_announced", False)

    def probe(x):
        return x + 1

    # a function of the package (as numba sees it) compiled now, not cached
    probe = types.FunctionType(probe.__code__, {}, "probe")
    probe.__module__ = "skfem_reissner._probe"
    assert numba.njit(probe)(1) == 2
    assert numba.njit(probe)(2) == 3  # a second compilation says nothing more
    err = capsys.readouterr().err
    assert err.count(progress.COMPILATION_NOTICE) == 1
    # functions of other packages do not raise it
    monkeypatch.setattr(progress, "_announced", False)
    other = types.FunctionType(probe.__code__, {}, "other")
    other.__module__ = "someone_else"
    numba.njit(other)(1)
    assert progress.COMPILATION_NOTICE not in capsys.readouterr().err
    assert "skfem_reissner" in sys.modules


def test_a_free_beam_neither_compiles_nor_loads_the_interface_passes():
    # in a process of its own (this one ran interfaces already): the element
    # kernel and the solver run; the interface passes and their copies of the
    # 3 x 3 helpers stay untouched (a dispatcher lists what it compiled or
    # loaded from the cache), also when the kernels compile (on a fresh cache)
    code = (
        "import skfem_reissner as sr\n"
        "from skfem_reissner.interface import kernels as ik\n"
        "from numba.core.registry import CPUDispatcher\n"
        "beam = sr.Beam(sr.arc_mesh(1.0, 1.0, 6), sr.Section(1e4, 1e4, 1e4, 1, 1, 1))\n"
        "model = sr.Model([beam])\n"
        "model.clamp(beam, 'start')\n"
        "model.force(beam, 'end', [0, 0, 1.0])\n"
        "assert sr.solve(model).converged\n"
        "used = [n for n, d in vars(ik).items() if isinstance(d, CPUDispatcher)\n"
        "        and d.py_func.__module__ == ik.__name__ and d.overloads]\n"
        "from skfem_reissner.beam import element as fk\n"
        "assert fk._element_loop.overloads\n"
        "print(used)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"
