"""Cost of distributed loads: time per Newton iteration against end loads.

Run from the repository root::

    python benchmarks/bench_distributed.py            # cantilevers and the two-layer case
    python benchmarks/bench_distributed.py --quick    # smaller meshes, fewer repeats

Cases
-----
cantilever
    Straight cantilever (L = 1, EI = 1) under a dead force: once as the
    distributed force ``q`` over the whole length, once as the end force
    ``q L`` at the tip (same total load), one load step each. Both models
    are timed alternately in this process, and the ratio distributed / end is
    reported per size.
two-layer
    Newmark's two-layer beam with interlayer slip (``K = 1e4``, a distributed
    force on the top layer; ``benchmarks/bench_precision.py::_newmark``):
    wall time of ``solve``, iterations, and time per iteration.

Per size the cantilevers report two times per Newton iteration: one
iteration (linearisation, linear solve, recovery of the element unknowns)
on the converged state, median of 5 x the repeats, alternating (the
measure of the target: distributed within 1.3x of end loads; also the ratio
of the fastest runs, less sensitive to other processes), and the wall time of the
whole ``solve`` divided by its iterations (set-up included, which weighs
more with the distributed load's 4 iterations than with the end load's 5).

Nothing is written: the figures are printed (and, with ``--json``, dumped).
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_precision import _newmark

import skfem_reissner as sr
from skfem_reissner.solvers import iteration as iteration_module
from skfem_reissner.solvers import system


def cantilever(n: int, distributed: bool) -> sr.Model:
    """Cantilever of n elements under q (distributed) or q L at the tip."""
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1.0, 0, 0], n),
                   sr.Section(1e4, 1e4, 1e4, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    q = np.array([0.0, 0.0, -2.0])
    if distributed:
        model.distributed_force(beam, q)
    else:
        model.force(beam, "end", q * 1.0)
    return model


def _per_iteration(model: sr.Model) -> tuple[float, int]:
    """Wall time of the whole ``solve`` per Newton iteration (set-up included)."""
    t0 = time.perf_counter()
    r = sr.solve(model, steps=1)
    dt = time.perf_counter() - t0
    its = int(sum(r.iterations))
    return dt / its, its


def _one_iteration(model: sr.Model):
    """One Newton iteration (linearisation, solve, recovery) on the converged
    state, as the Newton loop makes it; returns the function to time."""
    comp = system.DiscreteSystem(model)
    state = sr.solve(model, steps=1).states[-1]
    if "fast" in inspect.signature(iteration_module._linearize).parameters:  # before the one kernel
        def linearize():
            return iteration_module._linearize(comp, state, 1.0, comp.use_fast_kernel("auto"))
    else:
        def linearize():
            return iteration_module._linearize(comp, state, 1.0)

    def iteration():
        lin = linearize()
        dx = comp.targets(1.0, state)
        iteration_module._increment(comp, lin, dx)
        iteration_module._recover(comp, state, lin, dx)

    iteration()
    return iteration


def bench_cantilever(sizes, repeats):
    rows = []
    for n in sizes:
        models = {"end": cantilever(n, False), "distributed": cantilever(n, True)}
        for m in models.values():  # warm up (compilation, caches)
            sr.solve(m, steps=1)
        steps = {k: _one_iteration(m) for k, m in models.items()}
        times = {k: [] for k in models}
        walls = {k: [] for k in models}
        its = {}
        for _ in range(repeats):  # interleaved, so that the machine's load hits both
            for k, m in models.items():
                t, its[k] = _per_iteration(m)
                walls[k].append(t)
            for _ in range(5):  # single iterations, alternating
                for k in models:
                    t0 = time.perf_counter()
                    steps[k]()
                    times[k].append(time.perf_counter() - t0)
        med = {k: float(np.median(v)) for k, v in times.items()}
        best = {k: float(np.min(v)) for k, v in times.items()}
        wall = {k: float(np.median(v)) for k, v in walls.items()}
        rows.append({"n": n, "iterations": its, "per_iteration_s": med,
                     "ratio": med["distributed"] / med["end"],
                     "ratio_of_fastest": best["distributed"] / best["end"],
                     "solve_wall_per_iteration_s": wall,
                     "wall_ratio": wall["distributed"] / wall["end"]})
        print(f"cantilever n={n:6d}: one iteration: end {1e3 * med['end']:8.3f} ms, "
              f"distributed {1e3 * med['distributed']:8.3f} ms, ratio "
              f"{med['distributed'] / med['end']:.3f} (fastest: "
              f"{best['distributed'] / best['end']:.3f}); solve() wall per iteration: end "
              f"{1e3 * wall['end']:8.3f} ms ({its['end']} its), distributed "
              f"{1e3 * wall['distributed']:8.3f} ms ({its['distributed']} its), ratio "
              f"{wall['distributed'] / wall['end']:.3f}", flush=True)
    return rows


def bench_two_layer(n, repeats):
    _newmark(64)  # warm up
    ts, its = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        _, r = _newmark(n)
        ts.append(time.perf_counter() - t0)
        its = int(sum(r.iterations))
    t = float(np.median(ts))
    print(f"two-layer n={n}: {t:.3f} s ({its} iterations, {1e3 * t / its:.1f} ms/it)",
          flush=True)
    return {"n": n, "seconds": t, "iterations": its}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    print("skfem_reissner from", sr.__file__)
    if args.quick:
        out = {"cantilever": bench_cantilever([100, 1000], 5),
               "two_layer": bench_two_layer(1024, 3)}
    else:
        out = {"cantilever": bench_cantilever([10, 100, 1000, 10000], 9),
               "two_layer": bench_two_layer(8192, 5)}
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
