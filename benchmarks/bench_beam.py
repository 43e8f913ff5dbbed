"""Time per Newton iteration of the beam solver, split by part, for both kernels.

Run from the repository root::

    python benchmarks/bench_beam.py            # all sizes (about 5 minutes)
    python benchmarks/bench_beam.py --quick    # up to 1e4 elements

Cases
-----
rollup
    Straight cantilever (L = 1, EI = 1) rolled up into a full circle by the
    end moment 2 pi EI / L in one load step.
bend45
    The 45 degree bend (radius 100, Bathe-Bolourchi section) under the tip
    force P = 600 in 4 load steps.

For each case, size (10 ... 1e5 elements) and kernel (numpy, numba) the
script solves the model (iterations per step, wall time per Newton iteration
of the whole ``solve``) and then times the parts of one iteration on the
converged state: element kernels (equations + condensation, or the fused
compiled kernel), assembly (the element matrices summed into LAPACK
band storage) and the linear solve (the compiled banded LU of
``linalg.band.band_lu_solve``, ``dgbsv`` without numba), and what
``Assembler.solve`` does instead with numba: both in one sweep
(``linalg.band_sweep.band_sweep_solve``, no band storage). Each part is the median of
several runs in this process. Results go to ``benchmarks/results/beam.json``
and ``docs/performance.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.linalg import lapack

import skfem_reissner as sr
from skfem_reissner import _jit
from skfem_reissner.linalg import band as band_kernels
from skfem_reissner.solvers import newton as newton_module
from skfem_reissner.solvers.system import DiscreteSystem

ROOT = Path(__file__).resolve().parents[1]
BEND_SECTION = {"EA": 1e7, "GA2": 5e6, "GA3": 5e6, "GJ": 5e6 / 6, "EI2": 1e7 / 12,
                "EI3": 1e7 / 12}


def rollup(n):
    L, EI = 1.0, 1.0
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [L, 0, 0], n), sr.Section(1e4, 1e4, 1e4, 1.0, EI, EI))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, 2 * np.pi * EI / L])
    return beam, model, 1


def bend45(n):
    beam = sr.Beam(sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=n),
                   sr.Section(**BEND_SECTION))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    return beam, model, 4


CASES = {"rollup": rollup, "bend45": bend45}
INTERFACE_SECTION = "## Interfaces and the shear test"


def _median_time(fn, repeats):
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _band(asm, K, buffer):
    """Assembly into band storage: one sweep into reused storage (``Assembler.band``)."""
    return asm._band_into(K, buffer)


class _NewtonTimer:
    """Wraps ``skfem_reissner.solvers.newton._newton`` to add up the time spent in Newton loops."""

    def __init__(self):
        self.inner = newton_module._newton
        self.total = 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - t0


def measure(case, n, kernel, solve_repeats, part_repeats):
    beam, model, steps = CASES[case](n)
    times, loops, result = [], [], None
    for _ in range(solve_repeats):
        timer = _NewtonTimer()
        newton_module._newton = timer
        try:
            t0 = time.perf_counter()
            result = sr.solve(model, steps=steps, kernel=kernel)
            times.append(time.perf_counter() - t0)
        finally:
            newton_module._newton = timer.inner
        loops.append(timer.total)
    assert result.converged, result.message
    its = result.iterations[1:]
    newton = float(np.median(loops)) / sum(its)
    wall = float(np.median(times)) / sum(its)

    comp = DiscreteSystem(model)
    state = result.states[-1]
    K = comp.element_system(state, 1.0)[1]
    asm = comp.assembler
    t_kernel = _median_time(lambda: comp.element_system(state, 1.0), part_repeats)
    rhs = np.ones(asm.nfree)
    if asm.banded:
        k = asm.half_bandwidth
        buffer = np.empty(asm._nslots + 1)
        t_asm = _median_time(lambda: _band(asm, K, buffer), part_repeats)
        ab = _band(asm, K, buffer).copy(order="F")
        work = ab.copy(order="F")

        def solve():  # the banded LU that Assembler.solve uses, on a fresh copy
            work[...] = ab
            if _jit.available:
                band_kernels.band_lu_solve(work, k, rhs)
            else:
                lapack.dgbsv(k, k, work, rhs, overwrite_ab=True)

        t_solve = _median_time(solve, part_repeats)
        t_copy = _median_time(lambda: work.__setitem__(Ellipsis, ab), part_repeats)
        t_solve = max(t_solve - t_copy, 0.0)
    else:  # pragma: no cover - chains are banded
        t_asm = float("nan")
        t_solve = _median_time(lambda: asm.solve(K, rhs), part_repeats)
    # what Assembler.solve does: with numba the elements are summed in the
    # elimination sweep (linalg.band_sweep.band_sweep_solve), no band storage
    t_sweep = _median_time(lambda: asm.solve(K, rhs), part_repeats)
    tip = result.positions(beam)[:, -1]
    return {
        "case": case, "nelems": n, "kernel": kernel, "steps": len(its),
        "iterations": its, "iterations_per_step": sum(its) / len(its),
        "newton_total_s": newton, "solve_wall_s": wall, "kernel_s": t_kernel, "assembly_s": t_asm,
        "solve_s": t_solve, "assembler_solve_s": t_sweep, "tip": tip.tolist(),
    }


def machine():
    def run(cmd):
        try:
            return subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return ""

    model = ""
    for line in run(["lscpu"]).splitlines():
        if line.startswith("Model name"):
            model = line.split(":", 1)[1].strip()
    blas = ""
    try:  # the OpenBLAS kernel that numpy / scipy picked at load time
        import ctypes
        import glob

        import scipy

        libdir = Path(scipy.__file__).parent.parent / "scipy.libs"
        for lib in sorted(glob.glob(str(libdir / "*openblas*"))):
            h = ctypes.CDLL(lib)
            for name in ("scipy_openblas_get_corename", "scipy_openblas_get_corename64_"):
                if hasattr(h, name):
                    fn = getattr(h, name)
                    fn.restype = ctypes.c_char_p
                    blas = fn().decode()
                    break
            if blas:
                break
    except (ImportError, OSError, AttributeError):  # informational only
        blas = ""
    info = {
        "nproc": run(["nproc"]).strip(),
        "cpu": model or platform.processor(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": getattr(_jit.numba, "__version__", None),
        "numba_threads": _jit.numba.get_num_threads() if _jit.available
        else None,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "(unset)"),
        "OPENBLAS_L2_SIZE": os.environ.get("OPENBLAS_L2_SIZE", "(unset)"),
        "openblas_core": blas or "unknown",
        "loadavg_start": _loadavg(),
    }
    return info


def _loadavg():
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:  # pragma: no cover - not on every platform
        return None


def us(seconds, n):
    return 1e6 * seconds / n


def table(rows):
    head = ("| case | elements | kernel | it/step | kernel | assembly | solve | "
            "(kernel+asm)/solve | Assembler.solve | Newton iteration | solve() wall / it |")
    lines = [head, "|" + "---|" * 11]
    for r in rows:
        n = r["nelems"]
        ratio = (r["kernel_s"] + r["assembly_s"]) / r["solve_s"] if r["solve_s"] else float("nan")
        lines.append(
            f"| {r['case']} | {n:g} | {r['kernel']} | {r['iterations_per_step']:.2f} | "
            f"{us(r['kernel_s'], n):.2f} | {us(r['assembly_s'], n):.2f} | "
            f"{us(r['solve_s'], n):.2f} | {ratio:.2f} | "
            f"{us(r.get('assembler_solve_s', float('nan')), n):.2f} | "
            f"{us(r['newton_total_s'], n):.2f} | "
            f"{us(r['solve_wall_s'], n):.2f} |"
        )
    return "\n".join(lines)


def speedups(rows):
    by = {(r["case"], r["nelems"], r["kernel"]): r for r in rows}
    lines = ["| case | elements | kernel speed-up | Newton speed-up | tip difference |",
             "|---|---|---|---|---|"]
    for (case, n, kernel), r in by.items():
        if kernel != "numba" or (case, n, "numpy") not in by:
            continue
        p = by[(case, n, "numpy")]
        d = np.abs(np.subtract(r["tip"], p["tip"])).max()
        lines.append(f"| {case} | {n:g} | {p['kernel_s'] / r['kernel_s']:.1f} | "
                     f"{p['newton_total_s'] / r['newton_total_s']:.1f} | {d:.1e} |")
    return "\n".join(lines)


def targets(rows):
    """The targets at 1e4 and 1e5 elements, per case and kernel: the first
    one's (5 µs per element, kernel and assembly no slower than the solve)
    and the compiled iteration's (1.5 µs per element)."""
    head = ("| case | elements | kernel | Newton iteration <= 5 µs/element | "
            "kernel + assembly <= solve | Newton iteration <= 1.5 µs/element |")
    lines = [head, "|---|---|---|---|---|---|"]
    for r in rows:
        n = r["nelems"]
        if n < 10000:
            continue
        total = us(r["newton_total_s"], n)
        ratio = (r["kernel_s"] + r["assembly_s"]) / r["solve_s"]
        lines.append(f"| {r['case']} | {n:g} | {r['kernel']} | "
                     f"{'met' if total <= 5.0 else 'not met'} ({total:.2f}) | "
                     f"{'met' if ratio <= 1.0 else 'not met'} ({ratio:.2f}) | "
                     f"{'met' if total <= 1.5 else 'not met'} ({total:.2f}) |")
    return "\n".join(lines)


def write_markdown(path, info, rows):
    speedup_text = ("" if not any(r["kernel"] == "numpy" for r in rows) else
                    "\nSpeed-up of the compiled kernel over numpy (same iterations, same tip):"
                    f"\n\n{speedups(rows)}\n")
    text = f"""# Performance

Time per Newton iteration of `sr.solve`, in µs per element, measured by
`python benchmarks/bench_beam.py` (raw numbers in
`benchmarks/results/beam.json`).

Machine: {info['cpu']}, {info['nproc']} cores (`nproc`); Python {info['python']},
numpy {info['numpy']}, numba {info['numba']} ({info['numba_threads']} threads).
OpenBLAS: `OPENBLAS_CORETYPE` {info['OPENBLAS_CORETYPE']},
`OPENBLAS_L2_SIZE` {info['OPENBLAS_L2_SIZE']}; kernel in use {info['openblas_core']}.

Columns:

* *it/step*: Newton iterations per load step (rollup: 1 step, bend45: 4 steps).
* *kernel*: element equations and static condensation, `(g, K, f, X)` per
  element: the fused compiled loop of `skfem_reissner.beam.element` (numba,
  the only element kernel; its numpy oracle lives in `tests/numpy_beam.py`).
* *assembly*: the element matrices summed into LAPACK band storage
  (one compiled sweep along the band, `Assembler.band`).
* *solve*: the banded LU with threshold partial pivoting of the assembled
  system and its triangular solves (`linalg.band.band_lu_solve`, compiled).
* *Assembler.solve*: what the solver does instead: assembly and
  solve in one sweep, each element summed into a ring of band columns just
  before the elimination reaches it and only U kept, from both ends at once
  (one thread each) above `Assembler.TWO_ENDED_MIN` unknowns
  (`linalg.band_sweep.band_sweep_solve`).
* *Newton iteration*: time spent in the Newton loops (`skfem_reissner.solvers.newton._newton`)
  divided by the number of iterations: the parts above plus the residual
  checks, the right-hand side, the recovery of the element unknowns and the
  update, and the extra linearisation that confirms convergence at the end
  of each step.
* *solve() wall / it*: wall time of the whole `sr.solve` per iteration; it
  also holds the set-up (the discrete system of the model, the mechanism
  check), which weighs most when there are few iterations.

Each part is the median of several runs on the converged state, in one
process; the Newton columns are medians of one to three complete solves.
Load average (1, 5, 15 min) at the start {info['loadavg_start']} and the end
{info.get('loadavg_end')} of the run: on a 2-core machine anything above ~0.1
means another process shared the cores, which slows the two-thread numba
kernel most (the numbers are then upper bounds).

The *Newton iteration* column minus kernel, assembly and solve is the rest
of the iteration in `skfem_reissner.solvers`: residual scales and convergence checks,
right-hand side, recovery of the element increments, state update, and the
allocation of the large per-iteration arrays (element matrices and band
storage, page faults at 1e5 elements). The in-loop kernel and assembly times
are therefore somewhat higher than the isolated medians above.

{table(rows)}
{speedup_text}
Targets (per Newton iteration at 1e4 and 1e5 elements): at most 5 µs per
element in total, and kernel + assembly no slower than the linear solve;
for the compiled Newton iteration, at most 1.5 µs per element:

{targets(rows)}
"""
    # the section that bench_interface.py writes stays
    if path.exists() and INTERFACE_SECTION in path.read_text():
        old = path.read_text()
        text = text.rstrip("\n") + "\n\n" + old[old.index(INTERFACE_SECTION):]
    path.write_text(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="sizes up to 1e4 only")
    ap.add_argument("--sizes", type=int, nargs="*", default=None)
    ap.add_argument("--kernels", nargs="*", default=None)
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([10, 100, 1000, 10000] if args.quick
                           else [10, 100, 1000, 10000, 100000])
    kernels = args.kernels or ["numba"]  # the numpy element kernel has left the solver
    info = machine()
    print(json.dumps(info, indent=1))
    if "numba" in kernels:  # compile (or load the cache) before timing
        sr.solve(rollup(2)[1], kernel="numba")
    rows = []
    for case in CASES:
        for n in sizes:
            for kernel in kernels:
                solve_repeats = 3 if n <= 10000 else (1 if kernel == "numpy" else 3)
                part_repeats = 15 if n <= 10000 else 5
                r = measure(case, n, kernel, solve_repeats, part_repeats)
                rows.append(r)
                print(table([r]).splitlines()[-1], flush=True)
    print()
    print(table(rows))
    print()
    print(speedups(rows))
    print()
    print(targets(rows))
    info["loadavg_end"] = _loadavg()
    if not args.no_write:
        out = ROOT / "benchmarks" / "results"
        out.mkdir(parents=True, exist_ok=True)
        (out / "beam.json").write_text(json.dumps({"machine": info, "rows": rows}, indent=1))
        write_markdown(ROOT / "docs" / "performance.md", info, rows)
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
