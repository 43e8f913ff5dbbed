"""Calibration of the example shear test's adhesive law to a synthetic measured curve.

Run: ``python benchmarks/bench_calibrate.py [--workers W] [--points M]
[--noise SIGMA] [--seed S] [--nelems N] [--json FILE]``.

The scene is the example shear test (``skfem_reissner/examples/shear_test.toml``,
48 elements per layer, followed by arc length; ``--nelems`` changes both
layers). The "measured" curve is that scene's own curve at ``k = 1.0e5``,
``d0 = 0.06`` (``--true K D0``; the scene has ``k = 1.25e5``, ``d0 = 0.05``), read the way a
displacement-controlled test machine records it: the force at ``--points``
equally spaced pulls over ``(0, 1]`` (default 50;
:func:`skfem_reissner.apps.calibrate.force_at`, the located peak put in), plus
``--noise`` times the peak force of seeded Gaussian noise (default 0).

The fit: ``interfaces.0.law.k`` in ``[5e4, 5e5]`` and ``interfaces.0.law.d0``
in ``[0.02, 0.12]`` (the bounds of ``docs/sweeps.md``), started from the
scene's own values, on a local cluster of ``--workers`` processes (default
2; ``0`` runs in this process).

Printed: the scene evaluations, whether the fit converged, the fitted
values and their relative errors, the 95 % intervals and whether they hold
the true values, the wall time and its ratio to one run of the scene
(measured in this process beforehand).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

K, D0 = "interfaces.0.law.k", "interfaces.0.law.d0"
TRUE = {K: 1.0e5, D0: 0.06}
BOUNDS = {K: (5.0e4, 5.0e5), D0: (0.02, 0.12)}


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--points", type=int, default=50)
    ap.add_argument("--noise", type=float, default=0.0, help="relative to the peak force")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--nelems", type=int, default=48)
    ap.add_argument("--max-evaluations", type=int, default=60)
    ap.add_argument("--true", type=float, nargs=2, default=(TRUE[K], TRUE[D0]),
                    metavar=("K", "D0"), help="the measured curve's values")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    true = {K: args.true[0], D0: args.true[1]}

    from skfem_reissner.apps.calibrate import calibrate, force_at
    from skfem_reissner.apps.study import evaluate
    from skfem_reissner.examples import example_path

    scene = Path("out/bench_calibrate/scene.toml").absolute()
    scene.parent.mkdir(parents=True, exist_ok=True)
    text = example_path("shear_test").read_text()
    scene.write_text(text.replace("nelems = 48", f"nelems = {args.nelems}")
                     .replace('folder = "out/shear_test_scene"',
                              f'folder = "{scene.parent / "run"}"'))
    t0 = time.perf_counter()
    truth = evaluate(scene, true)
    one_run = time.perf_counter() - t0
    if not truth.converged:
        sys.exit(f"the scene fails at the true values: {truth.row['message']}")
    u, f = truth.curve
    peak = (truth.row["displacement_at_peak"], truth.row["peak_force"])
    mu = np.linspace(0.0, 1.0, args.points + 1)[1:]
    mf = force_at(u, f, mu, peak=peak)
    if args.noise:
        rng = np.random.default_rng(args.seed)
        mf = mf + args.noise * peak[1] * rng.standard_normal(mf.size)
    print(f"scene: {args.nelems} elements per layer, one run {one_run:.2f} s "
          f"({truth.row['load_steps']} path steps); measured: {mu.size} points, "
          f"noise {args.noise:g} of the peak force {peak[1]:.6g}")
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    fit = calibrate(scene, (mu, mf), BOUNDS, workers=args.workers,
                    max_evaluations=args.max_evaluations, output=scene.parent / "fit")
    wall = time.perf_counter() - t0
    out = {"nelems": args.nelems, "points": int(mu.size), "noise": args.noise,
           "seed": args.seed, "workers": args.workers, "converged": fit.converged,
           "message": fit.message, "evaluations": fit.evaluations, "cost": fit.cost,
           "wall_time": wall, "one_run": one_run, "load_average": [load0, os.getloadavg()[0]],
           "parameters": {}}
    print(f"converged {fit.converged} after {fit.evaluations} evaluations ({fit.message})")
    for p, v in true.items():
        lo, hi = fit.ci95[p]
        err = fit.parameters[p] / v - 1.0
        out["parameters"][p] = {"true": v, "value": fit.parameters[p], "relative_error": err,
                                "ci95": [lo, hi], "holds_true": bool(lo <= v <= hi)}
        print(f"  {p}: {fit.parameters[p]:.8g} (true {v:g}, relative error {err:+.2e}), "
              f"95 %: {lo:.6g} .. {hi:.6g} {'holds' if lo <= v <= hi else 'misses'} the true value")
    print(f"wall time {wall:.1f} s = {wall / one_run:.1f} runs of the scene; "
          f"load average {load0:.2f} -> {os.getloadavg()[0]:.2f}")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
