"""The shear test's time per element per Newton iteration, 100 to 6400 elements per beam.

Run from the repository root::

    python benchmarks/bench_shear_scaling.py                 # 100 ... 6400, 30 path steps
    python benchmarks/bench_shear_scaling.py --sizes 100 3200 --steps 20 --no-write

Each size runs ``run_shear_test(ShearTest(nelems=N, max_steps=steps))`` in
this process (the kernels warmed up first on a small run), ``--repeat``
times; the figure is the wall time of the path following (``result.timings
["total"]``) over the elements of both beams and the Newton iterations of
the run, the median of the repeats. The issue's target: flat within 1.3x
from 100 to 6400 elements per beam (the largest over the smallest figure).

Writes ``benchmarks/results/shear_scaling.json`` (``--no-write``: print only).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from pathlib import Path

from skfem_reissner.apps.shear_test import ShearTest, run_shear_test

ROOT = Path(__file__).resolve().parents[1]


def measure(nelems: int, steps: int) -> dict:
    """One run: wall time per element per Newton iteration."""
    out = run_shear_test(ShearTest(nelems=nelems, max_steps=steps))
    result = out.result
    iterations = int(sum(result.iterations))
    total = float(result.timings["total"])
    return {"nelems": nelems, "steps": len(result.load_factors) - 1,
            "iterations": iterations, "total_s": total,
            "us_per_element_iteration": 1e6 * total / (2 * nelems * iterations)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*",
                        default=[100, 200, 400, 800, 1600, 3200, 6400])
    parser.add_argument("--steps", type=int, default=30, help="path steps per run")
    parser.add_argument("--repeat", type=int, default=2, help="runs per size (median)")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    measure(16, 3)  # warm-up: compilation or loading of the kernels
    rows = []
    for n in args.sizes:
        runs = [measure(n, args.steps) for _ in range(args.repeat)]
        row = dict(runs[0], us_per_element_iteration=statistics.median(
            r["us_per_element_iteration"] for r in runs), load_average=os.getloadavg()[0])
        rows.append(row)
        print(f"{n:5d} elements per beam: {row['iterations']:4d} iterations, "
              f"{row['us_per_element_iteration']:6.2f} us per element per iteration "
              f"(load average {row['load_average']:.2f})", flush=True)
    values = [r["us_per_element_iteration"] for r in rows]
    report = {"steps": args.steps, "rows": rows,
              "largest_over_smallest": max(values) / min(values), "target": 1.3}
    print(f"largest / smallest: {report['largest_over_smallest']:.2f} (target at most 1.3)")
    if not args.no_write:
        path = ROOT / "benchmarks" / "results" / "shear_scaling.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")
    return report


if __name__ == "__main__":
    main()
