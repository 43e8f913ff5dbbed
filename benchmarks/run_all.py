"""Regenerate every benchmark result and report with one command.

Run from the repository root::

    python benchmarks/run_all.py            # everything (about 30 minutes)
    python benchmarks/run_all.py --quick    # smoke run (a few minutes), results/quick/ only
    python benchmarks/run_all.py --only precision scaling

Calls, in turn, the ``main()`` of

* ``bench_precision.py``: work-precision sweeps of the verification cases and the
  peers (``benchmarks/results/precision.{json,csv}``, ``docs/precision.md``,
  ``docs/precision*.png``),
* ``bench_scaling.py``: time per Newton iteration and peak memory from 1e2 to 1e6
  elements (``benchmarks/results/scaling.json``, ``docs/scaling.md``),
* ``bench_beam.py``: the parts of a Newton iteration, both kernels
  (``benchmarks/results/beam.json``, ``docs/performance.md``),
* ``bench_interface.py``: cost of bonded interfaces and the shear test
  (``benchmarks/results/interface.json``).

``bench_beam.py`` rewrites ``docs/performance.md`` from its own template and
keeps the section "Interfaces and the shear test" at its end, which
``bench_interface.py`` writes.

``--quick`` runs every script in its quick mode and writes nothing over the
committed results: precision and scaling go to ``benchmarks/results/quick/``
(their markdown and plots too), ``bench_beam.py`` only prints and
``bench_interface.py`` writes ``benchmarks/results/quick/interface.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

STEPS = ("precision", "scaling", "beam", "interface")
def run(step: str, quick: bool) -> None:
    quick_dir = HERE / "results" / "quick"
    if step == "precision":
        import bench_precision

        argv = ["--quick", "--results", str(quick_dir), "--docs", str(quick_dir)] if quick else []
        bench_precision.main(argv)
    elif step == "scaling":
        import bench_scaling

        argv = ["--quick", "--results", str(quick_dir), "--docs", str(quick_dir)] if quick else []
        bench_scaling.main(argv)
    elif step == "beam":
        import bench_beam

        bench_beam.main(["--quick", "--no-write"] if quick else [])
    elif step == "interface":
        import bench_interface

        argv = ["--quick", "--output", str(quick_dir / "interface.json")] if quick else []
        bench_interface.main(argv)
    else:  # pragma: no cover - argparse restricts the choices
        raise ValueError(step)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="quick mode of every script")
    ap.add_argument("--only", nargs="*", choices=STEPS, default=None,
                    help="run these scripts only")
    args = ap.parse_args(argv)
    failed, times = [], {}
    for step in args.only or STEPS:
        print(f"\n=== {step} ===", flush=True)
        t0 = time.perf_counter()
        try:
            run(step, args.quick)
        except Exception:  # noqa: BLE001 - report and go on with the next script
            traceback.print_exc()
            failed.append(step)
        times[step] = time.perf_counter() - t0
    print("\n=== summary ===")
    for step, t in times.items():
        print(f"{step:10s} {t:8.1f} s  {'FAILED' if step in failed else 'ok'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
