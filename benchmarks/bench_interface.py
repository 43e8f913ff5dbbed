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


def measure_layers(n):
    out = {"nelems": n}
    for bonded in (False, True):
        model = layers(n, bonded)
        comp = _Compiled(model)
        fast = comp.use_fast_kernel("auto")
        state = _iteration(comp, comp.initial, fast)
        _iteration(comp, state, fast)  # warm-up (compilation)
        key = "bonded" if bonded else "free"
        out[f"{key}_s"] = _median_time(partial(_iteration, comp, state, fast))
        if bonded:
            itf = comp.interfaces[0]
            out["npoints"] = itf.npoints
            if fast:
                X = comp.element_system(state, 1.0, "auto")[3]
                J = None
            else:
                g, J = comp.equations(state, 1.0)
                X = sr.beam_kernels.condense(g, J)[2]
            out["contribute_s"] = _median_time(partial(itf.contribute, comp, state, X, J))
    out["ratio"] = out["bonded_s"] / out["free_s"]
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
    print("| elements per layer | points | free it (ms) | bonded it (ms) | ratio | "
          "contribute (ms) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['nelems']} | {r['npoints']} | {1e3 * r['free_s']:.2f} | "
              f"{1e3 * r['bonded_s']:.2f} | {r['ratio']:.2f} | {1e3 * r['contribute_s']:.2f} |")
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
