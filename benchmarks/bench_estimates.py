"""Cost of the error estimate against the solve it estimates.

Run from the repository root::

    python benchmarks/bench_estimates.py            # bend, Mattiasson, Winkler, shear test
    python benchmarks/bench_estimates.py --quick    # smaller meshes, no shear test
    python benchmarks/bench_estimates.py --sweep    # and estimated / true over mesh sweeps

For each model: the solve (``sr.solve`` from the built model, set-up
included) and the estimate (``estimate_error(result)``: coarsening, the
coarse solve from the fine state; with the second coarsening for the observed
order when asked: the second ratio), each the median of several runs in this
process, and their ratio.
The target: the estimate at most 30 % of the solve on the 45 degree bend
(4 load steps) and the shear test (path, the estimate at the peak).
Output: a table on stdout and ``benchmarks/results/estimates.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner.solvers.estimates import estimate_error

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_precision as bp  # the verification cases' model builders

_median = bp._timed  # median wall time of repeated calls, and the last result


CASES = {
    "bend45": (bp._bend45_model, 4),
    "mattiasson3": (lambda n: bp._mattiasson_model(3, n), 1),
    "winkler": (bp._winkler_model, 1),
}


def run_case(key, n, repeats):
    build, steps = CASES[key]
    model, _ = build(n)
    t_solve, result = _median(lambda: sr.solve(model, steps=steps), repeats)
    t_est, est = _median(lambda: estimate_error(result), repeats)

    def with_order():
        e = estimate_error(result)
        e.reliable  # noqa: B018 - forms the next coarser estimate
        return e

    t_order, _ = _median(with_order, repeats)
    return {"case": key, "elements": n, "solve_s": t_solve, "estimate_s": t_est,
            "ratio": t_est / t_solve, "estimate_with_order_s": t_order,
            "ratio_with_order": t_order / t_solve,
            "newton_iterations": int(sum(result.iterations)),
            "coarse_iterations": est.iterations, "position_error_est": est.position,
            "observed_order": est.observed_order}


def run_shear(n):
    from skfem_reissner.apps.shear_test import ShearTest, build_shear_test, shear_test_result

    p = ShearTest(nelems=n, max_arc_length=bp.SHEAR_ARC)
    model, lower, upper = build_shear_test(p)
    t0 = time.perf_counter()
    r = sr.solve_path(model, initial_increment=p.initial_increment,
                      max_arc_length=bp.SHEAR_ARC, max_steps=p.max_steps, target_iterations=5)
    t_solve = time.perf_counter() - t0
    out = shear_test_result(p, r, lower, upper)
    t0 = time.perf_counter()
    err = out.peak_error
    t_est = time.perf_counter() - t0
    return {"case": "shear", "elements": n, "solve_s": t_solve, "estimate_s": t_est,
            "ratio": t_est / t_solve, "newton_iterations": int(sum(r.iterations)),
            "coarse_iterations": out.peak_estimate.iterations, "peak_error_est": err,
            "reliable": out.peak_error_reliable}


SWEEP = {"mattiasson3": bp._geom(4, 2048), "mattiasson10": bp._geom(4, 2048),
         "bend45": bp._geom(4, 2048), "winkler": bp._geom(16, 2048),
         "newmark": bp._geom(8, 512)}


def sweep_ratios(results):
    """Estimated over true error over the mesh sweeps, against the self-convergence
    references of ``benchmarks/results/precision.json`` (from ``bench_precision.py``)."""
    refs = json.loads((Path(results) / "precision.json").read_text())["cases"]
    rows = []
    for key, meshes in SWEEP.items():
        case = bp.CASES[key]
        ref = np.array(refs[key]["self_reference"]["value"])
        for n in meshes:
            q, r = case.run(n)
            true = case.error(q, ref)
            est, reliable = case.estimate(q, r)
            rows.append({"case": key, "elements": n, "error_true": true, "error_est": est,
                         "est_over_true": est / true, "reliable": bool(reliable),
                         "observed_order": r.error_estimate.observed_order})
            print(f"{key:12s} {n:5d}  true {true:.3e}  estimated {est:.3e}  ratio "
                  f"{est / true:.3f}  reliable {reliable}", flush=True)
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sweep", action="store_true",
                    help="also the estimated / true error over the mesh sweeps (a few minutes)")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"))
    args = ap.parse_args(argv)
    sr.solve(bp._rollup_model(2)[0])  # numba compile / cache load before timing
    meshes = [64, 256] if args.quick else [64, 256, 1024]
    rows = []
    for key in CASES:
        for n in meshes:
            rows.append(run_case(key, n, 5 if n <= 256 else 3))
            r = rows[-1]
            print(f"{key:12s} {n:5d}  solve {r['solve_s'] * 1e3:8.1f} ms  estimate "
                  f"{r['estimate_s'] * 1e3:7.1f} ms  ratio {r['ratio']:.2f}  with the order "
                  f"check {r['ratio_with_order']:.2f}  (Newton {r['newton_iterations']}, "
                  f"coarse {r['coarse_iterations']})", flush=True)
    if not args.quick:
        rows.append(run_shear(100))
        r = rows[-1]
        print(f"{'shear':12s} {100:5d}  solve {r['solve_s']:8.1f} s   estimate "
              f"{r['estimate_s']:7.2f} s   ratio {r['ratio']:.3f}", flush=True)
    report = {"rows": rows}
    if args.sweep:
        report["sweep"] = sweep_ratios(ROOT / "benchmarks" / "results")
    path = Path(args.results) / "estimates.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=1) + "\n")
    return report


if __name__ == "__main__":
    main()
