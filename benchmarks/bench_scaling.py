"""Scaling of the Newton iteration from 1e2 to 1e6 elements: time, parts, peak memory.

Run from the repository root::

    python benchmarks/bench_scaling.py             # 1e2 ... 1e6 elements (about 5 minutes)
    python benchmarks/bench_scaling.py --quick     # 1e2 ... 1e4 elements
    python benchmarks/bench_scaling.py --sizes 100000 --case bend45 --no-write
    python benchmarks/bench_scaling.py --from-json   # docs/scaling.md from the JSON

Each size runs in a fresh subprocess (``--child N``), so that its peak
memory is its own: the child reads ``VmHWM`` from ``/proc/self/status``
after the imports and the kernel warm-up (baseline) and after one complete
``sr.solve`` (peak of building, compiling and solving the model); the parent
also records ``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` (the largest
child so far). The child then times the Newton iteration with
``bench_beam.measure`` (numba kernel; kernels, band assembly, banded LU, and
the whole in-loop iteration) and splits the banded LU into the factorisation
and the triangular solves (the compiled LU of ``linalg.band.band_lu_solve``
that ``Assembler.solve`` uses).

Case: ``rollup`` (default; straight cantilever rolled up into a full circle,
one load step) or ``bend45`` (45 degree bend, 4 steps), as in
``bench_beam.py``. Output: ``benchmarks/results/scaling.json`` and
``docs/scaling.md``; the slope of log(time per iteration) against
log(elements) from 1e3 to 1e6 elements is the target (<= 1.1).
"""

from __future__ import annotations

import argparse
import gc
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from bench_beam import _median_time

from skfem_reissner.linalg import band as band_kernels

GIB = 1024.0**3
SIZES = [100, 1000, 10_000, 100_000, 1_000_000]
QUICK_SIZES = [100, 1000, 10_000]


def _status_kib(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    return None


def child(case, n):
    """One size in this (fresh) process; prints a JSON line."""
    import bench_beam

    import skfem_reissner as sr
    from skfem_reissner.solvers.system import DiscreteSystem

    sr.solve(bench_beam.rollup(2)[1], kernel="numba")  # compile / load the cache
    out = {"case": case, "nelems": n, "baseline_hwm_kib": _status_kib("VmHWM")}
    # peak memory of one complete solve (build, compile, solve)
    t0 = time.perf_counter()
    beam, model, steps = bench_beam.CASES[case](n)
    out["build_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = sr.solve(model, steps=steps, kernel="numba")
    out["first_solve_s"] = time.perf_counter() - t0
    out["peak_hwm_kib"] = _status_kib("VmHWM")
    out["rss_after_solve_kib"] = _status_kib("VmRSS")
    out["converged"] = bool(result.converged)
    out["iterations"] = [int(i) for i in result.iterations[1:]]
    out["nfree"] = int(DiscreteSystem(model).assembler.nfree) if n <= 10_000 else None
    del result, model, beam
    gc.collect()
    # time per Newton iteration and its parts (bench_beam)
    big = n >= 100_000
    row = bench_beam.measure(case, n, "numba", 1 if big else 3, 3 if big else 11)
    row.pop("tip", None)
    out.update(row)
    # factorisation and triangular solves of the banded LU, separately
    _, model, _ = bench_beam.CASES[case](n)
    comp = DiscreteSystem(model)
    asm = comp.assembler
    K = comp.element_system(comp.initial, 1.0)[1]
    ab = asm.band(K)
    del K
    k = asm.half_bandwidth
    out["half_bandwidth"] = int(k)
    out["nfree"] = int(asm.nfree)
    reps = 3 if big else 11
    nf, ldab = asm.nfree, 3 * k + 1
    work = ab.copy(order="F")
    flat = work.reshape(-1, order="F")
    ipiv = np.empty(nf, dtype=np.int64)
    none = np.zeros((0, nf))

    tau = 0.1  # the default of linalg.band.band_lu_solve (Assembler.solve)

    def factor():  # the compiled banded LU of Assembler.solve, without the solves
        work[...] = ab
        return band_kernels._band_lu_solve(k, flat, nf, ldab, none, ipiv, tau)[1]

    t_copy = _median_time(lambda: work.__setitem__(Ellipsis, ab), reps)
    out["factor_s"] = max(_median_time(factor, reps) - t_copy, 0.0)
    ku = factor()
    x = np.ones(nf)
    out["substitute_s"] = _median_time(
        lambda: band_kernels._band_lu_substitute(k, ku, flat, nf, ldab, x, ipiv), reps)
    out["final_hwm_kib"] = _status_kib("VmHWM")
    print("JSON " + json.dumps(out), flush=True)


def run_size(case, n, timeout):
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(n), "--case", case]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"case": case, "nelems": n, "error": f"timeout after {timeout} s"}
    wall = time.perf_counter() - t0
    maxrss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # KiB on Linux
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("JSON ")]
    if p.returncode != 0 or not lines:
        return {"case": case, "nelems": n, "error": f"exit {p.returncode}",
                "stderr": p.stderr[-2000:]}
    out = json.loads(lines[-1][5:])
    out["child_wall_s"] = wall
    out["ru_maxrss_children_kib"] = maxrss
    return out


def slope(rows, key, lo=1000, hi=1_000_000):
    pts = [(r["nelems"], r[key]) for r in rows
           if "error" not in r and lo <= r["nelems"] <= hi and r.get(key)]
    if len(pts) < 2:
        return None
    x, y = np.log(np.array(pts, dtype=float)).T
    return float(np.polyfit(x, y, 1)[0])


def _gib(kib):
    return None if kib is None else kib * 1024 / GIB


def markdown(report):
    rows = [r for r in report["rows"] if "error" not in r]
    info = report["machine"]
    s_total, s_wall = report["slope_newton"], report["slope_wall"]
    lo, hi = report["slope_range"]
    L = ["# Scaling", "",
         (f"Time per Newton iteration and peak memory of `sr.solve` on the `{report['case']}` "
         "case of `benchmarks/bench_beam.py` (numba kernel), from "
         f"{min(r['nelems'] for r in rows):g} to {max(r['nelems'] for r in rows):g} elements, "
         "measured by `python benchmarks/bench_scaling.py` (raw numbers in "
         "`benchmarks/results/scaling.json`). Each size runs in a fresh process."), "",
         (f"Machine: {info.get('cpu')}, {info.get('nproc')} cores (shared; load average "
         f"{info.get('loadavg_start')} at the start, {info.get('loadavg_end')} at the end), "
         f"{report.get('mem_total_gib', 0):.1f} GiB memory; numba "
         f"{info.get('numba')} ({info.get('numba_threads')} threads)."), "",
         "## Time per Newton iteration", "",
         ("*Newton iteration*: time in the Newton loops (`skfem_reissner.solvers.newton._newton`) over the "
         "iterations; *solve() wall*: the whole `sr.solve` (set-up included) over the "
         "iterations; the parts are medians on the converged state (`bench_beam.measure`): "
         "*kernel* (element equations + condensation), *assembly* (band storage), "
         "*factorisation* (the compiled banded LU), *triangular solves* (its two substitutions); "
         "*other*: Newton iteration minus kernel, assembly and the banded LU (residual checks, "
         "right-hand side, recovery, update, allocations)."), "",
         ("| elements | unknowns | half-bandwidth | iterations | Newton iteration (ms) | "
         "µs / element | solve() wall / it (ms) | kernel | assembly | factorisation | triangular solves | other |"),
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        n, tot = r["nelems"], r["newton_total_s"]
        other = tot - r["kernel_s"] - r["assembly_s"] - r["solve_s"]

        def pct(v, tot=tot):
            return f"{100 * v / tot:.0f} %"
        L.append(f"| {n:g} | {r['nfree']} | {r['half_bandwidth']} | {sum(r['iterations'])} | "
                 f"{1e3 * tot:.3g} | {1e6 * tot / n:.2f} | {1e3 * r['solve_wall_s']:.3g} | "
                 f"{pct(r['kernel_s'])} | {pct(r['assembly_s'])} | {pct(r['factor_s'])} | "
                 f"{pct(r['substitute_s'])} | {pct(max(other, 0.0))} |")
    L += ["", (f"Log-log slope of the time per Newton iteration against the elements, "
          f"{lo:g} to {hi:g} elements (least squares over the sizes in that range): "
          f"**{_fmt(s_total)}** (Newton iteration), {_fmt(s_wall)} (solve() wall / it). "
          f"Target <= 1.1: **{_target(s_total, 1.1)}**."), "",
          "## Peak memory", "",
          ("*peak*: `VmHWM` of the child after one complete `sr.solve` (build, compile, "
          "solve; imports included); *baseline*: `VmHWM` after the imports and the kernel "
          "warm-up; *per element*: (peak - baseline) / elements; *ru_maxrss*: "
          "`getrusage(RUSAGE_CHILDREN)` in the parent after that child (the largest child of "
          "the parent so far, its timing phase included; under `run_all.py` also the peers' "
          "worker process of `bench_precision.py`); *final*: `VmHWM` at the end of the child, "
          "after the timing phase (a second compiled model and the band copies)."), "",
          ("| elements | baseline (GiB) | peak of one solve (GiB) | per element (KiB) | "
          "final VmHWM (GiB) | ru_maxrss (GiB) | first solve (s) | child wall (s) |"),
          "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        n = r["nelems"]
        per = (r["peak_hwm_kib"] - r["baseline_hwm_kib"]) / n
        L.append(f"| {n:g} | {_gib(r['baseline_hwm_kib']):.3f} | {_gib(r['peak_hwm_kib']):.3f} | "
                 f"{per:.2f} | {_gib(r['final_hwm_kib']):.3f} | "
                 f"{_gib(r['ru_maxrss_children_kib']):.3f} | {r['first_solve_s']:.2f} | "
                 f"{r['child_wall_s']:.1f} |")
    fails = [r for r in report["rows"] if "error" in r]
    big = [r for r in rows if r["nelems"] >= 1_000_000]
    if big:
        fit = _gib(big[0]["peak_hwm_kib"]) <= report.get("mem_total_gib", 24.0)
        L += ["", (f"Target: 1e6 elements fit in memory: **{'met' if fit else 'not met'}** "
              f"(peak {_gib(big[0]['peak_hwm_kib']):.2f} GiB of "
              f"{report.get('mem_total_gib', 0):.1f} GiB).")]
    for r in fails:
        L += ["", f"{r['nelems']:g} elements failed: {r['error']}"]
    notes = report.get("notes")
    if notes:
        L += ["", *notes]
    return "\n".join(L) + "\n"


def _fmt(v, f=".3f"):
    return "-" if v is None else format(v, f)


def _target(v, limit):
    if v is None:
        return "not measured"
    return "met" if v <= limit else f"not met (by {v - limit:.2f})"


def _mem_total_gib():
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            return int(line.split()[1]) * 1024 / GIB
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1e2 ... 1e4 elements")
    ap.add_argument("--sizes", type=int, nargs="*", default=None)
    ap.add_argument("--case", default="rollup", choices=["rollup", "bend45"])
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per size")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--docs", default=str(ROOT / "docs"))
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--from-json", action="store_true",
                    help="only rebuild docs/scaling.md from scaling.json")
    args = ap.parse_args(argv)
    if args.from_json:
        report = json.loads((Path(args.results) / "scaling.json").read_text())
        (Path(args.docs) / "scaling.md").write_text(markdown(report))
        return report
    if args.child is not None:
        child(args.case, args.child)
        return None
    from bench_beam import _loadavg, machine

    sizes = args.sizes or (QUICK_SIZES if args.quick else SIZES)
    info = machine()
    rows = []
    for n in sizes:
        r = run_size(args.case, n, args.timeout)
        rows.append(r)
        if "error" in r:
            print(f"{n:>8d}: {r['error']}\n{r.get('stderr', '')}", flush=True)
            continue
        print(f"{n:>8d}: {1e3 * r['newton_total_s']:9.3f} ms / Newton iteration "
              f"({1e6 * r['newton_total_s'] / n:.2f} µs/element), wall/it "
              f"{1e3 * r['solve_wall_s']:.3f} ms, peak {_gib(r['peak_hwm_kib']):.3f} GiB, "
              f"child {r['child_wall_s']:.0f} s", flush=True)
    info["loadavg_end"] = _loadavg()
    hi = max(sizes)
    report = {"machine": info, "case": args.case, "kernel": "numba", "rows": rows,
              "mem_total_gib": _mem_total_gib(), "slope_range": [1000, hi],
              "slope_newton": slope(rows, "newton_total_s", 1000, hi),
              "slope_wall": slope(rows, "solve_wall_s", 1000, hi)}
    print(f"slope {report['slope_newton']} (Newton), {report['slope_wall']} (wall), "
          f"1e3..{hi:g}")
    if not args.no_write:
        out = Path(args.results)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scaling.json").write_text(json.dumps(report, indent=1) + "\n")
        docs = Path(args.docs)
        docs.mkdir(parents=True, exist_ok=True)
        (docs / "scaling.md").write_text(markdown(report))
    return report


if __name__ == "__main__":
    main()
