"""Work against precision: uniform meshes against refinement to a tolerance.

Run from the repository root::

    python benchmarks/bench_refine.py            # bend, Winkler, shear test (about 15 min)
    python benchmarks/bench_refine.py --quick    # fewer meshes and tolerances (a few min)
    python benchmarks/bench_refine.py --cases bend winkler
    python benchmarks/bench_refine.py --cases shear --merge   # keep the others' rows

Cases
-----
bend
    The 45 degree bend (``bench_precision``'s model), tip error relative to
    the tip's distance from the origin, against the self-converged tip of
    ``docs/precision.md`` (Richardson of 16384 and 32768 elements).
winkler
    A point load on a beam on a Winkler foundation (``lambda L = 20``, as in
    ``bench_precision`` but with the load ``P = 1e-2``, so that the
    deflection stands well above Newton's absolute position tolerance);
    error of the deflection under the load, relative, against a
    self-converged reference (Richardson of two uniform meshes, 4096 and
    8192 elements, computed here).
shear
    The shear test's located peak force (``ShearTest(max_arc_length=0.5)``),
    relative, against a self-converged reference (Richardson of two uniform
    meshes, 800 and 1600 elements per beam, computed here; ``--quick``: 400
    and 800). One refinement run to ``tol = 1e-5`` from 50 elements per
    beam; each of its rounds is a row.

Uniform rows: doubled meshes, the solve alone timed (no estimate). Refined
rows: ``sr.solve(model, tol=...)`` (``ShearTest(tol=...)``) from a coarse
mesh; the time is every round's solve and estimate. Elements: the whole
model (both beams of the shear test). The criterion of the shear test:
a peak-force error of 1e-5 with at most half the elements of the coarsest
uniform mesh that reaches it, in less time.

Output: the markdown table is printed and written to
``benchmarks/results/refine.md`` (raw numbers: ``refine.json``).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_precision import _bend45_model, _winkler_model

import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest, run_shear_test

#: the 45 degree bend's converged tip (docs/precision.md, self ref.)
BEND_REF = np.array([47.15043857, 15.68480053, 53.47485879])
WINKLER_P = 1e-2
SHEAR_ARC = 0.5


def _winkler_w(result) -> float:
    model = result.model
    node = model.point_loads[0].node
    return float(-result.displacements(model.beams[0])[1, node])


def _bend_tip(result) -> np.ndarray:
    return result.positions(result.model.beams[0])[:, -1]


CASES = {
    "bend": {
        "title": "45 degree bend, tip",
        "model": lambda n: _bend45_model(n)[0],
        "solve": {"steps": 4},
        "error": lambda r, ref: float(np.linalg.norm(_bend_tip(r) - ref) / np.linalg.norm(ref)),
        "uniform": [4, 8, 16, 32, 64, 128, 256], "quick_uniform": [4, 16, 64],
        "tols": [1e-3, 1e-4, 1e-5], "quick_tols": [1e-4], "start": 4,
    },
    "winkler": {
        "title": "Winkler foundation, deflection under the point load",
        "model": lambda n: _winkler_model(n, WINKLER_P)[0],
        "solve": {},
        "error": lambda r, ref: abs(_winkler_w(r) / ref - 1.0),
        "uniform": [16, 32, 64, 128, 256, 512, 1024], "quick_uniform": [16, 64, 256],
        "tols": [1e-6, 1e-7, 1e-8], "quick_tols": [1e-7], "start": 16,
    },
}


def _timed_solve(model, **kw):
    t0 = time.perf_counter()
    r = sr.solve(model, **kw)
    return r, time.perf_counter() - t0


def beam_case(key: str, quick: bool) -> dict:
    c = CASES[key]
    if key == "bend":
        ref = BEND_REF
    else:  # Richardson of two fine uniform meshes
        q = [_winkler_w(sr.solve(c["model"](n), **c["solve"])) for n in (4096, 8192)]
        ref = q[1] + (q[1] - q[0]) / 3.0
    rows = []
    for n in c["quick_uniform" if quick else "uniform"]:
        r, t = _timed_solve(c["model"](n), **c["solve"])
        rows.append({"kind": "uniform", "elements": n, "error": c["error"](r, ref),
                     "estimate": float("nan"), "rounds": 0, "time": t})
        print(f"{key} uniform {n}: error {rows[-1]['error']:.3g}, {t:.3f} s", flush=True)
    for tol in c["quick_tols" if quick else "tols"]:
        r, t = _timed_solve(c["model"](c["start"]), tol=tol, **c["solve"])
        rows.append({"kind": "refined", "tol": tol, "elements": r.model.nelems,
                     "error": c["error"](r, ref), "estimate": r.refinement.estimate,
                     "rounds": r.refinement.rounds, "time": t})
        print(f"{key} tol {tol:g}: {r.model.nelems} elements, error {rows[-1]['error']:.3g}, "
              f"estimate {r.refinement.estimate:.3g}, {r.refinement.rounds} rounds, {t:.3f} s",
              flush=True)
    return {"title": c["title"], "reference": np.atleast_1d(ref).tolist(), "rows": rows}


def _shear_peak(n: int, tol=None, max_rounds=10):
    t0 = time.perf_counter()
    out = run_shear_test(ShearTest(nelems=n, max_arc_length=SHEAR_ARC, tol=tol,
                                   max_rounds=max_rounds))
    return out, time.perf_counter() - t0


def shear_case(quick: bool, tol: float = 1e-5, start: int = 50, reuse=None) -> dict:
    """Uniform meshes, and one refinement run to ``tol`` whose every round is a row
    (its peak force against the reference; time: the rounds so far)."""
    ref_meshes = (400, 800) if quick else (800, 1600)
    uniform = [50, 100, 200] if quick else [50, 100, 200, 400]
    if reuse is not None:  # the uniform rows and the reference of an earlier run
        ref, ref_meshes = reuse["reference"][0], tuple(reuse["reference_meshes"])
        rows = [r for r in reuse["rows"] if r["kind"] == "uniform"]
    else:
        peaks = {}
        times = {}
        for n in sorted(set(uniform) | set(ref_meshes)):
            out, t = _shear_peak(n)
            peaks[n], times[n] = out.peak[0], t
            print(f"shear uniform {n}: peak {out.peak[0]!r}, {t:.1f} s", flush=True)
        a, b = ref_meshes
        ref = peaks[b] + (peaks[b] - peaks[a]) / 3.0
        rows = [{"kind": "uniform", "elements": 2 * n, "error": abs(peaks[n] / ref - 1.0),
                 "estimate": float("nan"), "rounds": 0, "time": times[n]}
                for n in sorted(peaks) if n != b]
    failed, final = "", None
    t0 = time.perf_counter()
    try:
        out, t_all = _shear_peak(start, tol, max_rounds=4 if quick else 8)
        record, final = out.refinement, (out, t_all)
    except sr.RefinementError as err:
        record, failed = err.refinement, f"{type(err).__name__}: {err}"
        print(f"shear tol {tol:g}: {failed}", flush=True)
    elapsed = 0.0
    for k, rnd in enumerate(record.history):
        elapsed += rnd.time
        rows.append({"kind": "refined round", "tol": tol, "elements": int(sum(rnd.elements)),
                     "elements_per_beam": list(rnd.elements),
                     "error": abs(rnd.reading / ref - 1.0), "estimate": rnd.estimate,
                     "reliable": rnd.reliable, "rounds": k, "time": elapsed})
        print(f"shear round {k}: {rnd.elements}, peak {rnd.reading!r}, error "
              f"{rows[-1]['error']:.3g}, estimate {rnd.estimate:.3g} "
              f"({'reliable' if rnd.reliable else 'not reliable'}), {elapsed:.1f} s",
              flush=True)
    if final is not None:
        out, t_all = final
        rows.append({"kind": "refined (final, whole path)", "tol": tol,
                     "elements": out.result.model.nelems, "error": abs(out.peak[0] / ref - 1),
                     "estimate": out.refinement.estimate, "rounds": out.refinement.rounds,
                     "time": t_all})
    return {"title": "shear-test peak force (located)", "reference": [ref],
            "reference_meshes": list(ref_meshes), "rows": rows, "failed": failed,
            "refine_time": time.perf_counter() - t0}


def criterion(case: dict, target: float = 1e-5) -> str:
    """The shear test's claim: the refined meshes reach ``target`` with at most half
    the elements of the coarsest uniform mesh that does, in less time."""
    uni = [r for r in case["rows"] if r["kind"] == "uniform" and r["error"] <= target]
    ref = [r for r in case["rows"] if r["kind"].startswith("refined") and r["error"] <= target]
    if not uni:
        return f"no uniform mesh of the sweep reaches {target:g}"
    if not ref:
        return f"no refined run reaches {target:g}"
    u = min(uni, key=lambda r: r["elements"])
    f = min(ref, key=lambda r: r["elements"])
    ok = f["elements"] <= 0.5 * u["elements"] and f["time"] < u["time"]
    return (f"error {target:g}: uniform {u['elements']} elements in {u['time']:.1f} s, refined "
            f"({f['kind']} {f['rounds']}) {f['elements']} elements in {f['time']:.1f} s: element "
            f"ratio {f['elements'] / u['elements']:.2f}, time ratio "
            f"{f['time'] / u['time']:.2f}: " + ("met" if ok else "NOT met"))


def markdown(report: dict) -> str:
    lines = ["| case | mesh | tol | elements | rounds | error (true) | estimate | time (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for case in report["cases"].values():
        for r in case["rows"]:
            tol = f"{r['tol']:g}" if "tol" in r else "-"
            est = "-" if not np.isfinite(r["estimate"]) else f"{r['estimate']:.2e}"
            err = "-" if not np.isfinite(r["error"]) else f"{r['error']:.2e}"
            kind = r["kind"] + (f" ({r['failed']})" if "failed" in r else "")
            lines.append(f"| {case['title']} | {kind} | {tol} | {r['elements']} | "
                         f"{r['rounds']} | {err} | {est} | {r['time']:.3f} |")
    lines.append("")
    lines.append("Errors: against each case's self-converged reference (see "
                 "`benchmarks/bench_refine.py`); elements of the whole model; uniform time: "
                 "the solve alone, refined time: every round's solve and estimate.")
    if "shear" in report["cases"]:
        shear = report["cases"]["shear"]
        lines += ["", "Shear test: refined rows are the rounds of one run to tol (time: the "
                  "rounds so far, each a path to 0.9 of the peak force past it, and its estimate); "
                  + criterion(shear) + "."]
        if shear["failed"]:
            lines += ["", f"The refinement run stopped: {shear['failed']}"]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--cases", nargs="+", default=["bend", "winkler", "shear"],
                    choices=["bend", "winkler", "shear"])
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--reuse-uniform", action="store_true",
                    help="the shear test's uniform rows and reference from refine.json")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other cases of benchmarks/results/refine.json")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    t0 = time.perf_counter()
    report = {"quick": args.quick, "cases": {}}
    out = ROOT / "benchmarks" / "results"
    reuse = None
    if args.reuse_uniform:
        reuse = json.loads((out / "refine.json").read_text())["cases"]["shear"]
    for key in args.cases:
        report["cases"][key] = shear_case(args.quick, reuse=reuse) if key == "shear" else (
            beam_case(key, args.quick))
    report["total_time"] = time.perf_counter() - t0
    if args.merge and (out / "refine.json").exists():  # the other cases of an earlier run
        old = json.loads((out / "refine.json").read_text())
        report["cases"] = {**{k: v for k, v in old["cases"].items()
                              if k not in report["cases"]}, **report["cases"]}
    text = markdown(report)
    print(text)
    if not args.no_write:
        out.mkdir(exist_ok=True)
        (out / "refine.md").write_text(text)
        (out / "refine.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
