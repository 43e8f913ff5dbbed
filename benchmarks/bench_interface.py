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
    5 runs in this process; ``contribute`` of the interface alone is timed
    the same way.
shear
    The adhesive shear test, ``ShearTest(nelems=200, max_arc_length=0.7)``
    (>= 300 path steps): total wall time and steps.

Results go to ``benchmarks/results/interface.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial
from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner import fast_kernels
from skfem_reissner.laws import Linear
from skfem_reissner.shear_test import ShearTest, run_shear_test
from skfem_reissner.solver import _Compiled, _increment, _linearize, _recover

ROOT = Path(__file__).resolve().parents[1]
BIG = 1e9
REPEATS = 5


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
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _iteration(comp, state, fast):
    lin = _linearize(comp, state, 1.0, fast)
    dx = comp.targets(1.0, state)
    _increment(comp, lin, dx)
    return _recover(comp, state, lin, dx)[0]


def _parts(comp, state, fast):
    """Median times of the parts of one iteration on ``state``."""
    from scipy.linalg import lapack

    out = {"element_s": _median_time(partial(comp.element_system, state, 1.0, "auto"))}
    lin = _linearize(comp, state, 1.0, fast)
    mats = [m for _, m in lin.groups]
    mats = mats if len(mats) > 1 else mats[0]
    asm = comp.assembler
    buf = np.empty(asm._nslots + 1)
    out["band_s"] = _median_time(partial(asm._band_into, mats, buf))
    ab = asm._band_into(mats, buf).copy(order="F")
    k = asm.half_bandwidth
    rhs = np.ones(asm.nfree)
    work = ab.copy(order="F")

    def lu():
        work[...] = ab
        lapack.dgbsv(k, k, work, rhs, overwrite_ab=True)

    out["lu_s"] = _median_time(lu) - _median_time(partial(work.__setitem__, Ellipsis, ab))
    out["half_bandwidth"] = k
    if comp.interfaces:
        itf = comp.interfaces[0]
        _, K, _, X = comp.element_system(state, 1.0, "auto")
        K, X = K.copy(), X.copy()
        out["interface_kinematics_s"] = _median_time(partial(itf._gaps, comp, state))
        out["interface_s"] = _median_time(partial(itf.contribute, comp, state, X, None, K))
    return out


def measure_layers(n):
    """Free and bonded layers, timed alternately in this process."""
    out = {"nelems": n}
    runs = {}
    for bonded in (False, True):
        comp = _Compiled(layers(n, bonded))
        fast = comp.use_fast_kernel("auto")
        state = _iteration(comp, comp.initial, fast)
        _iteration(comp, state, fast)  # warm-up (compilation)
        runs[bonded] = (comp, state, fast)
    times = {False: [], True: []}
    for _ in range(REPEATS):  # alternate, so that both see the same machine load
        for bonded, (comp, state, fast) in runs.items():
            t0 = time.perf_counter()
            _iteration(comp, state, fast)
            times[bonded].append(time.perf_counter() - t0)
    out["free_s"] = float(np.median(times[False]))
    out["bonded_s"] = float(np.median(times[True]))
    out["ratio"] = out["bonded_s"] / out["free_s"]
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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the 1e4-element layers")
    ap.add_argument("--no-shear", action="store_true", help="skip the shear test")
    ap.add_argument("--output", default=str(ROOT / "benchmarks" / "results" / "interface.json"))
    args = ap.parse_args(argv)
    sizes = [1000] if args.quick else [1000, 10000]
    rows = [measure_layers(n) for n in sizes]
    print("| elements per layer | points | free it (ms) | bonded it (ms) | ratio |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['nelems']} | {r['npoints']} | {1e3 * r['free_s']:.2f} | "
              f"{1e3 * r['bonded_s']:.2f} | {r['ratio']:.2f} |")
    print()
    print("| elements per layer | layers | half-bandwidth | element kernel | interface "
          "(of which kinematics) | band assembly | banded LU |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        for key in ("free", "bonded"):
            p = r[key]
            itf = (f"{1e3 * p['interface_s']:.2f} ({1e3 * p['interface_kinematics_s']:.2f})"
                   if "interface_s" in p else "-")
            print(f"| {r['nelems']} | {key} | {p['half_bandwidth']} | "
                  f"{1e3 * p['element_s']:.2f} | {itf} | {1e3 * p['band_s']:.2f} | "
                  f"{1e3 * p['lu_s']:.2f} |")
    shear = None
    if not args.no_shear:
        shear = measure_shear()
        print()
        print("| shear test | steps | iterations | wall (s) | ms / step | peak force |")
        print("|---|---|---|---|---|---|")
        print(f"| nelems=200, max_arc_length=0.7 | {shear['steps']} | {shear['iterations']} | "
              f"{shear['wall_s']:.2f} | {1e3 * shear['wall_s'] / shear['steps']:.1f} | "
              f"{shear['peak_force']:.6g} |")
    out = {"fast_kernels": bool(fast_kernels.available), "layers": rows, "shear": shear}
    path = Path(args.output)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"\nwritten {path}")


if __name__ == "__main__":
    main()
