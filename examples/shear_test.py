"""Adhesive shear test: two bonded beams pulled apart until the bond breaks.

Runs the package's main job with its default parameters, checks its own
answer (the curve rises, peaks, drops to zero; both beams return to their
initial shape) and writes the curve (CSV, PNG), the bond history and the
deformed layers (npz, VTK/ParaView) to ``out/shear_test``.
"""

import sys
from pathlib import Path

import numpy as np

from skfem_reissner.apps.shear_test import ShearTest, run_shear_test, write_shear_test

params = ShearTest()
out = run_shear_test(params)
result = out.result
peak_force, peak_displacement = out.peak

# the example checks itself
assert result.converged, result.message
assert peak_force > 0.0 and 0 < int(np.argmax(out.force)) < len(out.force) - 1
assert abs(out.force[-1]) < 1e-8 * peak_force  # the bond is broken
assert np.abs(result.displacements(out.lower)).max() < 1e-8 * params.length
grip = np.array([[out.imposed[-1]], [0.0], [0.0]])
assert np.abs(result.displacements(out.upper) - grip).max() < 1e-8 * params.length

if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out") / "shear_test"
    files = write_shear_test(out, folder)
    snap = len(result.limit_points)
    print(f"shear test: {len(result.load_factors) - 1} path steps, "
          f"{sum(result.iterations)} Newton iterations, {result.timings['total']:.1f} s")
    print(f"peak force {peak_force:.6g} at imposed displacement {peak_displacement:.6g}; "
          f"{snap} limit points (snap-back followed); final force {out.force[-1]:.3g}")
    print(f"estimated discretisation error of the peak force: {out.peak_error:.2g} "
          f"({abs(out.peak_error) / peak_force:.1e} of it"
          + ("" if out.peak_error_reliable else "; not reliable: mesh too coarse") + ")")
    for name, path in files.items():
        print(f"  {name:10s} {path}")
