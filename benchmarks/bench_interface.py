"""Cost of bonded interfaces in a Newton iteration.

Run from the repository root::

    python benchmarks/bench_interface.py            # 1e3 and 1e4 elements + shear test
    python benchmarks/bench_interface.py --quick    # 1e3 elements + shear test (200 el.)

Cases
-----
layers
    Two cantilevered layers (``L = 1``, ``EA = 1e4``, ``EI = 1``) of n
    elements each, bonded along their whole length (two Gauss points per
    element) or left unbonded, with a tip force on the upper layer. One
    Newton iteration (``_linearize`` + ``_increment`` + ``_recover``) is
    timed on the state after one iteration from the initial state, median of
    31 runs in this process, free and bonded alternated; the parts of the
    iteration (``contribute`` of the interface alone among them, and the
    solve of ``Assembler.solve`` with, for reference, its one-ended sweep)
    are medians of 5.
shear
    The adhesive shear test, ``ShearTest(nelems=200, max_arc_length=0.7)``
    (>= 300 path steps): total wall time and steps.

Results go to ``benchmarks/results/interface.json`` and, for the full run, to
the section "Interfaces and the shear test" of ``docs/performance.md``
(replaced; ``bench_beam.py`` keeps it when it rewrites the rest).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from functools import partial
from pathlib import Path

import bench_beam
import numpy as np

import skfem_reissner as sr
from skfem_reissner import _jit
from skfem_reissner.apps.shear_test import ShearTest, run_shear_test
from skfem_reissner.interface.laws import Linear
from skfem_reissner.linalg import band_sweep as sweep_kernels
from skfem_reissner.linalg.assembly import Assembler
from skfem_reissner.solvers.iteration import _increment, _linearize, _recover
from skfem_reissner.solvers.system import DiscreteSystem

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUTPUT = ROOT / "benchmarks" / "results" / "interface.json"
BIG = 1e9
REPEATS = 5
REPEATS_ITERATION = 31  # the timed iterations of free and bonded layers, alternated


def layers(n, bonded):
    L, EA, EI = 1.0, 1e4, 1.0
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, BIG, BIG, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [L, 0, h / 2], n), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [L, 0, -h / 2], n), sec)
    model = sr.Model([top, bot])
    model.clamp(top, "start")
    model.clamp(bot, "start")
    if bonded:
        model.interface(top, bot, Linear([1e5, BIG, BIG]), offset_a=[0, 0, -h / 2],
                        offset_b=[0, 0, h / 2])
    model.force(top, "end", [0.0, 0.0, -1e-6])
    return model


def _median_time(fn, repeats=REPEATS):
    """Median wall time of ``fn`` (see ``bench_beam``)."""
    return bench_beam._median_time(fn, repeats)


def _iteration(comp, state, fast):
    lin = _linearize(comp, state, 1.0)
    dx = comp.targets(1.0, state)
    _increment(comp, lin, dx)
    return _recover(comp, state, lin, dx)[0]


def _parts(comp, state, fast):
    """Median times of the parts of one iteration on ``state``."""
    out = {"element_s": _median_time(partial(comp.element_system, state, 1.0))}
    lin = _linearize(comp, state, 1.0)
    mats = [m for _, m in lin.groups]
    asm = comp.assembler
    rhs = np.ones(asm.nfree)
    # the solve of Assembler.solve: elements summed in the elimination sweep,
    # from both ends at once above Assembler.TWO_ENDED_MIN unknowns
    out["solve_s"] = _median_time(partial(asm.solve, mats if len(mats) > 1 else mats[0], rhs))
    out["two_ended"] = asm._two_ended() is not None
    if _jit.available:  # the same from one end (one thread), for reference
        groups, factors = asm._groups(mats)
        work = {}
        out["solve_one_end_s"] = _median_time(partial(
            sweep_kernels.band_sweep_solve, asm._schedule, asm._locs, groups,
            asm.half_bandwidth, asm.nfree, rhs, factors=factors, work=work))
    out["half_bandwidth"] = asm.half_bandwidth
    if comp.interfaces:
        itf = comp.interfaces[0]
        _, K, _, X = comp.element_system(state, 1.0)
        K, X = K.copy(), X.copy()
        out["interface_kinematics_s"] = _median_time(partial(itf._gaps, comp, state))
        out["interface_s"] = _median_time(partial(itf.contribute, comp, state, X, None, K))
    return out


def measure_layers(n):
    """Free and bonded layers, timed alternately in this process."""
    out = {"nelems": n}
    runs = {}
    for bonded in (False, True):
        comp = DiscreteSystem(layers(n, bonded))
        fast = None  # unused: every model takes the compiled kernel
        state = _iteration(comp, comp.initial, fast)
        _iteration(comp, state, fast)  # warm-up (compilation)
        runs[bonded] = (comp, state, fast)
    times = {False: [], True: []}
    for _ in range(REPEATS_ITERATION):  # alternate: both see the same machine load
        for bonded, (comp, state, fast) in runs.items():
            t0 = time.perf_counter()
            _iteration(comp, state, fast)
            times[bonded].append(time.perf_counter() - t0)
    out["free_s"] = float(np.median(times[False]))
    out["bonded_s"] = float(np.median(times[True]))
    out["ratio"] = out["bonded_s"] / out["free_s"]
    # each bonded run over the free run just before it
    paired = np.array(times[True]) / np.array(times[False])
    out["ratio_quartiles"] = [float(v) for v in np.percentile(paired, [25, 75])]
    for bonded, (comp, state, fast) in runs.items():
        key = "bonded" if bonded else "free"
        out[key] = _parts(comp, state, fast)
    out["npoints"] = runs[True][0].interfaces[0].npoints
    return out


def measure_shear():
    t0 = time.perf_counter()
    res = run_shear_test(ShearTest(nelems=200, max_arc_length=0.7))
    wall = time.perf_counter() - t0
    r = res.result
    its = int(np.sum(r.iterations)) if len(r.iterations) else 0
    return {"nelems": 200, "max_arc_length": 0.7, "wall_s": wall,
            "steps": len(r.load_factors), "iterations": its,
            "peak_force": float(np.max(res.force))}


SECTION = "## Interfaces and the shear test"


def tables(rows, shear) -> list[str]:
    """Markdown tables of the measurements."""
    L = [("| elements per layer | points | free layers (ms / iteration) | bonded layers | ratio "
          "| quartiles of the paired ratios |"),
         "|---|---|---|---|---|---|"]
    for r in rows:
        q = r.get("ratio_quartiles")
        qs = f"{q[0]:.2f} to {q[1]:.2f}" if q else "-"
        L.append(f"| {r['nelems']} | {r['npoints']} | {1e3 * r['free_s']:.2f} | "
                 f"{1e3 * r['bonded_s']:.2f} | {r['ratio']:.2f} | {qs} |")
    L += ["", "Parts of one iteration (ms, medians, timed one at a time):", "",
          ("| elements per layer | layers | half-bandwidth | element kernel | interface terms "
          "(of which point kinematics) | assembly and solve | the same from one end |"),
          "|---|---|---|---|---|---|---|"]
    for r in rows:
        for key in ("free", "bonded"):
            p = r[key]
            itf = (f"{1e3 * p['interface_s']:.2f} ({1e3 * p['interface_kinematics_s']:.2f})"
                   if "interface_s" in p else "-")
            how = " (both ends)" if p.get("two_ended") else ""
            one = f"{1e3 * p['solve_one_end_s']:.2f}" if "solve_one_end_s" in p else "-"
            L.append(f"| {r['nelems']} | {key} | {p['half_bandwidth']} | "
                     f"{1e3 * p['element_s']:.2f} | {itf} | {1e3 * p['solve_s']:.2f}{how} | "
                     f"{one} |")
    if shear is not None:
        L += ["", ("| shear test | path steps | Newton iterations | wall (s) | ms / step | "
              "peak force |"), "|---|---|---|---|---|---|",
              (f"| nelems=200, max_arc_length=0.7 | {shear['steps']} | {shear['iterations']} | "
              f"{shear['wall_s']:.2f} | {1e3 * shear['wall_s'] / shear['steps']:.1f} | "
              f"{shear['peak_force']:.6g} |")]
    return L


def write_section(path: Path, rows, shear, loadavg) -> None:
    """Write (or replace) the interface section at the end of ``docs/performance.md``."""
    big = max(rows, key=lambda r: r["nelems"])
    fr, bo = big["free"], big["bonded"]
    extra = {
        "interface terms": bo.get("interface_s", 0.0),
        "assembly and solve": bo["solve_s"] - fr["solve_s"],
    }
    added = big["bonded_s"] - big["free_s"]
    small_row = min(rows, key=lambda r: r["nelems"])
    rest = added - sum(extra.values())
    # what the free iteration spends outside the element kernel and the solve
    shared = max(big["free_s"] - fr["element_s"] - fr["solve_s"], 0.0)
    room = big["free_s"] - extra["assembly and solve"] - rest

    def per_point(r):  # µs of interface terms per point
        return 1e6 * r["bonded"].get("interface_s", 0.0) / r["npoints"]

    met = "met" if big["ratio"] <= 2.0 else f"not met (by a factor {big['ratio'] / 2:.2f})"
    q = big.get("ratio_quartiles", [big["ratio"]] * 2)
    L = [SECTION, "",
         ("`python benchmarks/bench_interface.py` (raw numbers in "
         "`benchmarks/results/interface.json`): two cantilevered layers bonded along their "
         "whole length (two Gauss points per element) against the same two layers free, one "
         "Newton iteration each, timed alternately in one process (medians of "
         f"{REPEATS_ITERATION}; the parts: medians of {REPEATS}). The quartiles of the "
         "ratios of each bonded iteration to the free one timed just before it show how much "
         "a single run can say on this shared machine. Load average at the start "
         f"and the end: {loadavg[0]} and {loadavg[1]} "
         "(on 2 cores anything above ~0.1 means shared cores: upper bounds)."), ""]
    L += tables(rows, shear)
    L += ["",
          f"Target: an interface along two {big['nelems']:g}-element layers at most doubles "
          f"the iteration of the free layers: **{met}** in this run, ratio "
          f"{big['ratio']:.2f} (quartiles of the paired ratios {q[0]:.2f} to {q[1]:.2f}). "
          f"Of the {1e3 * added:.0f} ms it adds, " + ", ".join(
              f"{k} {1e3 * v:.0f} ms" for k, v in extra.items()) + ".",
          "",
          "What bounds it:",
          "",
          ("* *The solve.* Bonding couples each node with the facing nodes of the other "
          f"layer: the half-bandwidth grows from {fr['half_bandwidth']} to "
          f"{bo['half_bandwidth']}, the least possible for two interleaved chains (each "
          "node has five coupled neighbours); the elimination does about four times the "
          "arithmetic per unknown (over each column's envelope: the zero corners of the "
          "band are skipped), and the pair blocks (kept as factors, about 3500 "
          "multiply-adds each for two points) are formed as they are summed, with the "
          "beam blocks of both layers summed within them. "
          "`Assembler.solve` sums each element into a ring of band columns just before "
          "the elimination reaches it and keeps only U, so no band storage is written "
          "and read back, and above "
          f"{Assembler.TWO_ENDED_MIN} unknowns it eliminates from both ends at once, one "
          "thread each (`linalg.band_sweep.band_sweep_solve`): "
          f"{1e3 * bo['solve_s']:.1f} ms bonded against {1e3 * fr['solve_s']:.1f} ms free "
          f"(ratio {bo['solve_s'] / fr['solve_s']:.2f})."),
          ("* *Interface terms.* A point positioned by the element's interior kinematics "
          "depends on the element's strains, which are condensed: its force reaches the "
          "nodes through the condensation matrices, which makes each facing element pair "
          "a dense 24 x 24 block, plus, per element, the geometric tangent of the point "
          "forces and of the end-force shift projected on the nodal unknowns (about as "
          "much work as the beam element itself). All of it runs in compiled passes "
          "(`skfem_reissner.interface.kernels`) into arrays kept between iterations. "
          "Their cost per point does not grow with the model: "
          f"{per_point(small_row):.2f} µs at {small_row['nelems']} elements per layer, "
          f"{per_point(big):.2f} µs at {big['nelems']}."),
          (f"* For a ratio of 2 the added time ({1e3 * added:.0f} ms) must stay below the "
           f"free iteration ({1e3 * big['free_s']:.0f} ms). The solve adds "
           f"{1e3 * extra['assembly and solve']:.0f} ms and the rest of the iteration "
           f"{1e3 * rest:.0f} ms, which leaves {1e3 * room:.0f} ms for the interface terms "
           f"of {big['npoints']} points, against {1e3 * extra['interface terms']:.0f} ms "
           f"({1e6 * extra['interface terms'] / big['npoints']:.1f} µs per point, "
           "two threads): "
           + (f"{1e3 * (extra['interface terms'] - room):.1f} ms too many."
              if extra["interface terms"] > room else "within that budget.")
           + " The parts are timed one at a time and the iteration as a whole, so on a "
           "busy machine the two disagree by a few ms."),
          (f"* *What the ratio is a ratio of.* Of the free iteration "
           f"({1e3 * big['free_s']:.0f} ms), the element kernel and the solve take "
           f"{1e3 * (fr['element_s'] + fr['solve_s']):.0f} ms; the other "
           f"{1e3 * shared:.0f} ms (the right-hand side, the recovery of the element "
           "unknowns and the update of the state, compiled passes) are the same in both "
           "cases. Without that part the same added time would give a ratio of "
           f"{(big['bonded_s'] - shared) / (big['free_s'] - shared):.2f}: the faster the "
           "free iteration, the harder the target."),
          ""]
    text = path.read_text() if path.exists() else "# Performance\n"
    rest = ""
    if SECTION in text:
        i = text.index(SECTION)
        j = text.find("\n## ", i + len(SECTION))  # the sections after it stay
        rest = "" if j < 0 else "\n" + text[j + 1:]
        text = text[:i]
    path.write_text(text.rstrip("\n") + "\n\n" + "\n".join(L).rstrip("\n") + "\n" + rest)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 1e4-element layers")
    ap.add_argument("--no-shear", action="store_true", help="skip the shear test")
    ap.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    ap.add_argument("--no-write", action="store_true",
                    help="print only (no JSON, no docs/performance.md section)")
    args = ap.parse_args(argv)
    load0 = [round(v, 2) for v in os.getloadavg()]
    sizes = [1000] if args.quick else [1000, 10000]
    rows = [measure_layers(n) for n in sizes]
    shear = None if args.no_shear else measure_shear()
    load1 = [round(v, 2) for v in os.getloadavg()]
    print("\n".join(tables(rows, shear)))
    if args.no_write:
        return
    out = {"fast_kernels": bool(_jit.available), "layers": rows, "shear": shear,
           "loadavg": [load0, load1]}
    path = Path(args.output)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"\nwritten {path}")
    if not args.quick and Path(args.output) == DEFAULT_OUTPUT:
        write_section(ROOT / "docs" / "performance.md", rows, shear, (load0, load1))
        print("written docs/performance.md (interface section)")


if __name__ == "__main__":
    main()
