"""Per-iteration overhead of the Newton loop: a small model against ExactFrame, large models
against another checkout.

Run from the repository root::

    python benchmarks/bench_small.py                        # both parts
    python benchmarks/bench_small.py --small-only --rounds 40
    python benchmarks/bench_small.py --large-only --baseline /path/to/other/checkout

*Small*: the 4-element 45 degree bend (``bend45`` of ``peers.py`` and
``bench_precision.py``: ``sr.solve(model, steps=4)``; ExactFrame with its own
load steps, ``peers.run("exactframe", "bend45", 4)``), the two solves
alternating in this process, ``--rounds`` times; medians of the whole solve
(model building excluded for both), of ours' time in the Newton loops
(``newton._newton``), and of each per Newton iteration. Targets of issue 16:
whole solve at most 0.2 x ExactFrame's, time per Newton iteration at most
1.5 x ExactFrame's.

*Large*: the ``rollup`` case of ``bench_beam.py`` at 1e3, 1e4 and 1e5 elements,
µs per element per Newton iteration (time in the Newton loops over the
iterations, and the whole ``sr.solve`` over the iterations), each size in
fresh processes of this checkout and of ``--baseline`` (another checkout's
``PYTHONPATH``, e.g. the main branch), alternating, ``--large-rounds`` times;
medians and the ratio this / baseline. Target: at most 1.5 µs per element
at 1e4 and 1e5 elements.

Wall times on a shared machine: the ratios (same process, or alternating
processes in the same session) are the figures to read.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from skfem_reissner.solvers import newton

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

SIZES = (1000, 10_000, 100_000)


def _newton_timer():
    """``newton._newton`` wrapped to add up the time in Newton loops (undo with ``.undo()``)."""

    inner = newton._newton

    class Timer:
        total = 0.0

        def __call__(self, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                Timer.total += time.perf_counter() - t0

        @staticmethod
        def undo():
            newton._newton = inner

    timer = Timer()
    newton._newton = timer
    return timer


def ours_once(case: str, n: int) -> dict:
    """One solve of a ``bench_beam`` case: wall, Newton-loop time and iterations."""
    import bench_beam

    import skfem_reissner as sr

    beam, model, steps = bench_beam.CASES[case](n)
    timer = _newton_timer()
    try:
        t0 = time.perf_counter()
        result = sr.solve(model, steps=steps)
        wall = time.perf_counter() - t0
    finally:
        timer.undo()
    if not result.converged:
        raise RuntimeError(f"{case} at {n} elements: {result.message}")
    return {"wall_s": wall, "newton_s": timer.total, "iterations": int(sum(result.iterations)),
            "tip": result.positions(beam)[:, -1].tolist()}


def small(rounds: int) -> dict:
    import peers

    have = peers.available().get("exactframe") is not None
    ours, theirs = [], []
    ours_once("bend45", 4)  # compile / load the cache
    if have:
        peers.run("exactframe", "bend45", 4)
    for _ in range(rounds):
        ours.append(ours_once("bend45", 4))
        if have:
            theirs.append(peers.run("exactframe", "bend45", 4))
    med = {k: float(np.median([r[k] for r in ours])) for k in ("wall_s", "newton_s")}
    its = ours[-1]["iterations"]
    out = {"rounds": rounds, "ours": {**med, "iterations": its,
                                      "wall_per_iteration_s": med["wall_s"] / its,
                                      "newton_per_iteration_s": med["newton_s"] / its,
                                      "tip": ours[-1]["tip"]}}
    if have:
        t = float(np.median([r["time_s"] for r in theirs]))
        it = int(theirs[-1]["newton_iterations"])
        out["exactframe"] = {"solve_s": t, "iterations": it, "per_iteration_s": t / it,
                             "tip": np.asarray(theirs[-1]["tip"]).tolist()}
        out["ratios"] = {
            "solve": med["wall_s"] / t,
            "per_iteration_wall": (med["wall_s"] / its) / (t / it),
            "per_iteration_newton": (med["newton_s"] / its) / (t / it),
        }
    return out


def child(n: int, repeats: int) -> None:
    """One size in this process (``--child``): prints a JSON line."""
    ours_once("rollup", 2)  # compile / load the cache: the serial element loop
    ours_once("rollup", 300)  # and the parallel one (256 elements and more)
    runs = [ours_once("rollup", n) for _ in range(repeats)]
    its = runs[-1]["iterations"]
    print(json.dumps({"n": n, "iterations": its,
                      "newton_s": float(np.median([r["newton_s"] for r in runs])),
                      "wall_s": float(np.median([r["wall_s"] for r in runs]))}))


def _run_child(pythonpath: str, n: int, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=pythonpath)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(n),
           "--repeats", str(repeats)]
    out = subprocess.run(cmd, env=env, cwd=pythonpath, capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def large(baseline: str | None, rounds: int, sizes) -> list[dict]:
    rows = []
    trees = [("this", str(ROOT))] + ([("baseline", baseline)] if baseline else [])
    for n in sizes:
        runs: dict[str, list[dict]] = {name: [] for name, _ in trees}
        repeats = 3 if n <= 10_000 else 1
        for _ in range(rounds):
            for name, path in trees:
                runs[name].append(_run_child(path, n, repeats))
        row = {"n": n}
        for name, _ in trees:
            rs = runs[name]
            its = rs[-1]["iterations"]
            row[name] = {
                "iterations": its,
                "newton_us_per_element": 1e6 * float(np.median([r["newton_s"] for r in rs]))
                / its / n,
                "wall_us_per_element": 1e6 * float(np.median([r["wall_s"] for r in rs])) / its / n,
            }
        if baseline:
            row["ratio_newton"] = (row["this"]["newton_us_per_element"]
                                   / row["baseline"]["newton_us_per_element"])
            row["ratio_wall"] = (row["this"]["wall_us_per_element"]
                                 / row["baseline"]["wall_us_per_element"])
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=30, help="rounds of the small case")
    ap.add_argument("--large-rounds", type=int, default=3, help="alternations per size")
    ap.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    ap.add_argument("--baseline", help="PYTHONPATH of the checkout to compare with")
    ap.add_argument("--small-only", action="store_true")
    ap.add_argument("--large-only", action="store_true")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--repeats", type=int, default=3, help=argparse.SUPPRESS)
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.repeats)
        return
    report: dict = {"loadavg_start": os.getloadavg()}
    if not args.large_only:
        s = small(args.rounds)
        report["small"] = s
        o = s["ours"]
        print(f"bend45, 4 elements: ours {1e3 * o['wall_s']:.3f} ms ({o['iterations']} "
              f"iterations; Newton loops {1e3 * o['newton_s']:.3f} ms), "
              f"{1e6 * o['wall_per_iteration_s']:.1f} us / it (wall), "
              f"{1e6 * o['newton_per_iteration_s']:.1f} us / it (Newton loops)")
        if "exactframe" in s:
            e, r = s["exactframe"], s["ratios"]
            print(f"ExactFrame: {1e3 * e['solve_s']:.3f} ms ({e['iterations']} iterations), "
                  f"{1e6 * e['per_iteration_s']:.1f} us / it")
            print(f"ratios: solve {r['solve']:.3f} (target <= 0.2), per iteration "
                  f"{r['per_iteration_wall']:.2f} (wall) / {r['per_iteration_newton']:.2f} "
                  f"(Newton loops) (target <= 1.5)")
    if not args.small_only:
        report["large"] = large(args.baseline, args.large_rounds, args.sizes)
    report["loadavg_end"] = os.getloadavg()
    if args.json:
        args.json.write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
