"""Where the shear test's peak-force error lives: meshes refined in parts of the bond.

Run from the repository root::

    python benchmarks/bench_shear_grading.py            # the table (about a minute)
    python benchmarks/bench_shear_grading.py --no-write # print only

The default shear test (``ShearTest(max_arc_length=0.5)``: 50 mm beams, 25 mm
overlap, bonded from x0 = 25 to L = 50) on meshes whose element sizes differ
by part: the bond's end zones (the first and last millimetres of the bond),
its interior, and the free parts of the beams outside it, the same on both
layers wherever they are bonded (their nodes facing each other). Each row is
the located peak force of a path stopped after the peak (as the refinement's
rounds are), relative to the Richardson value of the uniform meshes of 0.25
and 0.125 mm. Then one graded mesh (ends refined) refined uniformly twice:
its peak converges to the same value at second order.

Writes ``benchmarks/results/shear_grading.json`` and prints a markdown table
(quoted in ``docs/precision.md``).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner.apps import shear_test as st

ROOT = Path(__file__).resolve().parents[1]
P = st.ShearTest(max_arc_length=0.5)
L, X0 = P.length, P.length - P.overlap


def nodes(parts: list[tuple[float, float, float]], factor: int = 1) -> np.ndarray:
    """Node abscissae of consecutive parts ``(start, end, element size)``, the sizes
    divided by ``factor``."""
    xs = [parts[0][0]]
    for a, b, h in parts:
        n = round((b - a) / (h / factor))
        xs.extend(np.linspace(a, b, n + 1)[1:])
    return np.array(xs)


def peak(lower_x: np.ndarray, upper_x: np.ndarray) -> float:
    """The located peak force of the shear test on these meshes (a path to just
    past the peak)."""
    def mesh(x, z):
        return sr.polyline_mesh(np.stack([x, np.zeros_like(x), np.full_like(x, z)], axis=1))

    model, lower, upper = st.build_shear_test(P, meshes=(mesh(lower_x, 0.0),
                                                         mesh(upper_x, P.thickness)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # the nodes must face each other
        result = st._path(P, model, None, st._PastThePeak())
    out = st.shear_test_result(P, result, lower, upper)
    if not out.peak_located:
        raise RuntimeError("the peak was not located")
    return out.peak[0]


def meshes(bond: list[tuple[float, float, float]], outside: float = 0.5,
           factor: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Both layers: ``bond`` parts on [x0, L] on each, ``outside`` elsewhere."""
    return (nodes([(0.0, X0, outside), *bond], factor),
            nodes([*bond, (L, X0 + L, outside)], factor))


CASES = [
    ("uniform 0.5 mm", [(X0, L, 0.5)], 0.5),
    ("end zones (2 mm) 0.125 mm, the rest 0.5 mm", [(X0, X0 + 2, 0.125), (X0 + 2, L - 2, 0.5),
                                                     (L - 2, L, 0.125)], 0.5),
    ("end zones (2 mm) 0.25 mm", [(X0, X0 + 2, 0.25), (X0 + 2, L - 2, 0.5),
                                   (L - 2, L, 0.25)], 0.5),
    ("end zones (4 mm) 0.25 mm", [(X0, X0 + 4, 0.25), (X0 + 4, L - 4, 0.5),
                                   (L - 4, L, 0.25)], 0.5),
    ("bond interior 0.25 mm, end zones (2 mm) 0.5 mm", [(X0, X0 + 2, 0.5),
                                                        (X0 + 2, L - 2, 0.25),
                                                        (L - 2, L, 0.5)], 0.5),
    ("whole bond 0.25 mm, free parts 0.5 mm", [(X0, L, 0.25)], 0.5),
    ("whole bond 0.5 mm, free parts 0.25 mm", [(X0, L, 0.5)], 0.25),
]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    fine = [peak(*meshes([(X0, L, 0.5)], 0.5, f)) for f in (2, 4)]
    reference = fine[1] + (fine[1] - fine[0]) / 3.0
    rows = []
    for name, bond, outside in CASES:
        lx, ux = meshes(bond, outside)
        rows.append({"mesh": name, "elements_per_beam": len(lx) - 1,
                     "relative_error": peak(lx, ux) / reference - 1.0})
    graded = CASES[1]
    sequence = []
    for f in (1, 2, 4):
        lx, ux = meshes(graded[1], graded[2], f)
        sequence.append({"factor": f, "elements_per_beam": len(lx) - 1,
                         "relative_error": peak(lx, ux) / reference - 1.0})
    # the shares of the three parts at 0.5 mm (second order: a part refined to
    # 0.125 mm keeps 1/16 of its share, to 0.25 mm 1/4), least squares over
    # the rows that refine one part at a time
    by = {r["mesh"]: r["relative_error"] for r in rows}
    a_rows = [[1, 1, 1], [1 / 16, 1, 1], [1, 1 / 4, 1], [1, 1, 1 / 4]]
    b_rows = [by[CASES[0][0]], by[CASES[1][0]], by[CASES[4][0]], by[CASES[6][0]]]
    shares = np.linalg.lstsq(np.array(a_rows), np.array(b_rows), rcond=None)[0]
    report = {"reference_peak_N": reference, "uniform_0.25_0.125_N": fine, "rows": rows,
              "graded_refined": sequence,
              "shares_at_0.5mm": dict(zip(("end_zones", "interior", "free_parts"),
                                          map(float, shares))),
              "seconds": time.perf_counter() - t0}
    lines = ["| mesh (both layers) | elements per beam | peak force error |", "|---|---|---|"]
    lines += [f"| {r['mesh']} | {r['elements_per_beam']} | {r['relative_error']:+.2e} |"
              for r in rows]
    lines += ["", ("| end zones 0.125 mm, the rest 0.5 mm, all sizes divided by | elements "
                   "per beam | peak force error |"), "|---|---|---|"]
    lines += [f"| {s['factor']} | {s['elements_per_beam']} | {s['relative_error']:+.2e} |"
              for s in sequence]
    print(f"reference {reference:.4f} N (Richardson of the uniform 0.25 and 0.125 mm meshes)")
    print("shares of the peak force error at 0.5 mm: end zones {end_zones:+.2e}, interior "
          "{interior:+.2e}, free parts {free_parts:+.2e}".format(**report["shares_at_0.5mm"]))
    print("\n".join(lines))
    if not args.no_write:
        path = ROOT / "benchmarks" / "results" / "shear_grading.json"
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")
    return report


if __name__ == "__main__":
    main()
