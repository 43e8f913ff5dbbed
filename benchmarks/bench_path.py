"""Path following of the shear test: located peak against the converged path,
and the coarse meshes that cannot finish.

Run: ``python benchmarks/bench_path.py [--quick]``. Prints, for the default
``ShearTest()`` (100 elements per beam):

* the peak with the default controls (located between path points) and
  the largest sampled path point,
* the same of a path 20 times finer (``initial_increment=0.0005``,
  ``max_arc_length=1``: the converged-path reference; its largest sampled
  point is below its located peak by the sampling error),
* their relative differences;

and for ``nelems=8`` and ``10`` (``--quick``: 8 only) whether the run
finished, its steps, time and message.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from skfem_reissner.apps.shear_test import ShearTest, run_shear_test


def _run(**kw):
    t0 = time.perf_counter()
    out = run_shear_test(ShearTest(**kw))
    return out, time.perf_counter() - t0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quick = "--quick" in argv
    default, t_default = _run()
    r = default.result
    print(f"default controls: {len(r.load_factors) - 1} steps, {t_default:.1f} s, "
          f"converged={r.converged}")
    print(f"  located peak {default.peak[0]:.9f} (located={default.peak_located}), "
          f"largest path point {default.force.max():.9f}")
    for loc in r.located_limits:
        print(f"  limit {loc.kind}: load factor {loc.load_factor:.12f} after step "
              f"{loc.after_step} ({loc.trials} re-solves, {loc.message})")
    if not quick:
        fine, t_fine = _run(initial_increment=0.0005, max_arc_length=1.0, max_steps=100000)
        rf = fine.result
        ref = fine.peak[0]
        print(f"fine path: {len(rf.load_factors) - 1} steps, {t_fine:.1f} s, "
              f"converged={rf.converged}")
        print(f"  located peak {ref:.9f}, largest path point {fine.force.max():.9f} "
              f"({fine.force.max() / ref - 1:.2e})")
        print(f"default located peak against the fine path: {default.peak[0] / ref - 1:.2e}; "
              f"default largest path point: {default.force.max() / ref - 1:.2e}")
    for n in (8,) if quick else (8, 10):
        out, t = _run(nelems=n)
        rr = out.result
        print(f"nelems={n}: converged={rr.converged}, {len(rr.load_factors) - 1} steps, "
              f"{t:.1f} s, {len(rr.limit_points)} limit points")
        print(f"  {rr.message}")
    return 0 if np.isfinite(default.peak[0]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
