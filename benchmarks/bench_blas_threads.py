"""BLAS threads and the shear test: a run as it is against one with BLAS at one thread.

Run from the repository root::

    python benchmarks/bench_blas_threads.py                 # 3200 elements per beam
    python benchmarks/bench_blas_threads.py --nelems 1600 --steps 30 --repeat 2

Each repeat runs ``run_shear_test(ShearTest(nelems=N, max_steps=S))`` twice
in this process, alternating the order: once as it is, once inside
``threadpoolctl.threadpool_limits(1, "blas")`` around the whole call. The
solvers limit BLAS to one thread themselves (``skfem_reissner/_threads.py``),
so both columns should agree; before that, OpenBLAS's threads spun next to
numba's once the arc-length vectors passed 1e4 entries (3200 elements per
beam), and the first column was 1.8x the second. Reports the time per element
per Newton iteration (medians; prints only).
"""

from __future__ import annotations

import argparse
import statistics
import time

from threadpoolctl import threadpool_limits

from skfem_reissner.apps.shear_test import ShearTest, run_shear_test


def _per_element_iteration(nelems: int, steps: int, limited: bool) -> float:
    t = time.perf_counter()
    if limited:
        with threadpool_limits(limits=1, user_api="blas"):
            out = run_shear_test(ShearTest(nelems=nelems, max_steps=steps))
    else:
        out = run_shear_test(ShearTest(nelems=nelems, max_steps=steps))
    elapsed = time.perf_counter() - t
    return elapsed / sum(out.result.iterations) / (2 * nelems) * 1e6


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nelems", type=int, default=3200, help="elements per beam")
    parser.add_argument("--steps", type=int, default=30, help="path steps per run")
    parser.add_argument("--repeat", type=int, default=2, help="pairs of runs")
    args = parser.parse_args(argv)
    run_shear_test(ShearTest(nelems=args.nelems, max_steps=3))  # compile and warm up
    times: dict[str, list[float]] = {"as is": [], "BLAS at 1 thread": []}
    for r in range(args.repeat):
        order = (False, True) if r % 2 == 0 else (True, False)
        for limited in order:
            key = "BLAS at 1 thread" if limited else "as is"
            times[key].append(_per_element_iteration(args.nelems, args.steps, limited))
            print(f"{key:17s} {times[key][-1]:.2f} us per element per iteration", flush=True)
    medians = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.nelems} elements per beam, medians: "
          + ", ".join(f"{k} {v:.2f} us" for k, v in medians.items())
          + f"; ratio {medians['as is'] / medians['BLAS at 1 thread']:.2f}")
    return medians


if __name__ == "__main__":
    main()
