"""Speed against error: work-precision sweeps of the verification cases.

``python benchmarks/bench_precision.py [--quick]`` writes
``benchmarks/results/precision.json``, ``docs/precision.md`` and
``docs/precision.png``. For each case and mesh: error against the reference,
load steps, Newton iterations and the solve time (median of 3 runs in one
process). References: VERIFICATION notes (converged ODE values, closed forms).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner import rotations as rot
from skfem_reissner.laws import Linear

ROOT = Path(__file__).resolve().parent.parent


def _timed(run, repeat=3):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def bend45(n):
    beam = sr.Beam(sr.arc_mesh(100.0, np.pi / 4, n),
                   sr.Section(1e7, 5e6, 5e6, 5e6 / 6, 1e7 / 12, 1e7 / 12))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    r = sr.solve(model, steps=4)
    err = np.abs(r.positions(beam)[:, -1] - [47.1504, 15.6848, 53.4749]).max() / 100.0
    return err, r


def mattiasson(alpha, ref):
    def case(n):
        beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], n), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.force(beam, "end", [0.0, -float(alpha), 0.0])
        r = sr.solve(model)
        x = r.positions(beam)[:, -1]
        th = -rot.to_rotation_vector(r.quaternions(beam)[:, -1])[2]
        return np.abs(np.array([-x[1], 1 - x[0], th]) - ref).max(), r
    return case


def winkler(n):
    lam = 1 / np.sqrt(2.0)
    L = 20 / lam
    beam = sr.Beam(sr.line_mesh([-L / 2, 0, 0], [L / 2, 0, 0], n),
                   sr.Section(1e6, 1e6, 1e6, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.foundation(beam, Linear(1.0))
    model.fix(beam, n // 2, ["theta^1"])
    model.force(beam, n // 2, [0.0, -1e-4, 0.0])
    r = sr.solve(model)
    w = -r.displacements(beam)[1, n // 2]
    return abs(w / (1e-4 * lam / 2) - 1), r


def newmark(n, K=1e4):
    EA, EI, big = 1e4, 1.0, 1e9
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, big, big, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [1, 0, h / 2], n), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [1, 0, -h / 2], n), sec)
    model = sr.Model([top, bot])
    model.fix(bot, "start", ["r^1", "r^2", "r^3", "theta^1"])
    model.fix(bot, "end", ["r^2", "r^3"])
    model.fix(top, "start", ["r^2", "theta^1"])
    model.interface(top, bot, Linear([K, big, big]), offset_a=[0, 0, -h / 2],
                    offset_b=[0, 0, h / 2])
    model.distributed_force(top, [0, 0, -1e-6])
    r = sr.solve(model)
    EI0, EAs = 2 * EI, EA / 2
    EIinf = EI0 + EAs * h**2
    a = np.sqrt(K * EIinf / (EAs * EI0))
    exact = 5e-6 / (384 * EIinf) + (EIinf - EI0) / EIinf * 1e-6 / (EI0 * a**4) * (
        a**2 / 8 - 1 + 1 / np.cosh(a / 2))
    return abs(-r.displacements(bot)[2, n // 2] / exact - 1), r


CASES = {
    "bend45 P=600": (bend45, [8, 16, 32, 64, 128, 256, 512, 1024]),
    "Mattiasson a=3": (mattiasson(3, (0.60325, 0.25442, 0.98602)), [4, 8, 16, 32, 64, 128]),
    "Mattiasson a=10": (mattiasson(10, (0.81061, 0.55500, 1.43029)), [4, 8, 16, 32, 64, 128]),
    "Winkler": (winkler, [32, 64, 128, 256, 512, 1024, 2048]),
    "two-layer K=1e4": (newmark, [16, 32, 64, 128, 256]),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the three smallest meshes only")
    args = ap.parse_args()
    rows = []
    for name, (case, meshes) in CASES.items():
        for n in meshes[:3] if args.quick else meshes:
            t, (err, r) = _timed(lambda c=case, m=n: c(m))
            rows.append({"case": name, "elements": n, "error": float(err),
                         "steps": len(r.load_factors) - 1, "iterations": int(sum(r.iterations)),
                         "time_s": t})
            print(f"{name:18s} {n:6d}  error {err:.2e}  steps {rows[-1]['steps']}  "
                  f"iterations {rows[-1]['iterations']}  {t * 1e3:8.1f} ms")
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "precision.json").write_text(json.dumps(rows, indent=1))
    lines = ["# Speed against error", "",
             "Work-precision sweeps from `python benchmarks/bench_precision.py` (median of 3",
             "solves in one process, this machine; numbers in",
             "`benchmarks/results/precision.json`). Error: relative to the reference of the",
             "VERIFICATION notes (bend: tip, relative to R; Mattiasson: largest of w/L, u/L,",
             "theta; Winkler: deflection under the load; two-layer: midspan deflection).", "",
             "![error against time](precision.png)", "",
             "| case | elements | error | load steps | Newton iterations | time (ms) |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['elements']} | {r['error']:.2e} | {r['steps']} | "
              f"{r['iterations']} | {r['time_s'] * 1e3:.1f} |" for r in rows]
    (ROOT / "docs" / "precision.md").write_text("\n".join(lines) + "\n")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in CASES:
        sel = [r for r in rows if r["case"] == name]
        ax.loglog([r["time_s"] for r in sel], [max(r["error"], 1e-16) for r in sel], "o-",
                  label=name)
    ax.set_xlabel("solve time (s)")
    ax.set_ylabel("error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(ROOT / "docs" / "precision.png", dpi=110)


if __name__ == "__main__":
    main()
