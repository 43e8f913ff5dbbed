"""Cold start: the first run of the demo on a fresh install, against a warm run.

Run from the repository root::

    python benchmarks/bench_cold_start.py              # the shear-test demo, cold then warm
    python benchmarks/bench_cold_start.py --repeat 2   # two cold/warm pairs (median)
    python benchmarks/bench_cold_start.py --script examples/rollup.py

Each cold run starts a new Python process with numba's on-disk cache pointed
at an empty folder (``NUMBA_CACHE_DIR``), so it compiles every kernel the
script uses, as a fresh install does; the warm run repeats the same command
with the cache it left. Times are wall-clock from the start of the process
to its end (imports, compilation, the solve and the output files), the
median over ``--repeat`` pairs; the ratio cold / warm is taken pair by pair
so that a change of the machine's load between pairs cancels. The machine's
load average is recorded with each pair: on a shared machine compare ratios
of one session, not absolute times.

Writes ``benchmarks/results/cold_start.json`` (``--no-write``: print only).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(script: Path, cache: Path, out: Path) -> float:
    """Wall time of one ``python script out`` with numba's cache in ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script), str(out)], cwd=ROOT, env=env,
                          capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - t
    if proc.returncode != 0:
        raise SystemExit(f"{script} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    return elapsed


def pair(script: Path) -> dict:
    """One cold run and one warm run of ``script`` with a fresh, private cache."""
    with tempfile.TemporaryDirectory(dir=ROOT / "benchmarks") as tmp:
        cache, out = Path(tmp) / "numba-cache", Path(tmp) / "out"
        cache.mkdir()
        load = os.getloadavg()[0]
        cold = _run(script, cache, out)
        warm = _run(script, cache, out)
    return {"cold_s": cold, "warm_s": warm, "ratio": cold / warm, "load_average": load}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--script", default="examples/shear_test.py",
                        help="script to run (relative to the repository root)")
    parser.add_argument("--repeat", type=int, default=1, help="cold/warm pairs")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    script = ROOT / args.script
    pairs = []
    for i in range(args.repeat):
        p = pair(script)
        pairs.append(p)
        print(f"pair {i + 1}: cold {p['cold_s']:.1f} s, warm {p['warm_s']:.1f} s, "
              f"ratio {p['ratio']:.1f} (load average {p['load_average']:.2f})", flush=True)
    report = {
        "script": args.script,
        "pairs": pairs,
        "cold_s": statistics.median(p["cold_s"] for p in pairs),
        "warm_s": statistics.median(p["warm_s"] for p in pairs),
        "ratio": statistics.median(p["ratio"] for p in pairs),
        "targets": {"cold_s": 30.0, "ratio": 6.0},
    }
    print(f"median: cold {report['cold_s']:.1f} s, warm {report['warm_s']:.1f} s, "
          f"ratio {report['ratio']:.1f} (targets: at most 30 s and 6x)")
    if not args.no_write:
        path = ROOT / "benchmarks" / "results" / "cold_start.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")
    return report


if __name__ == "__main__":
    main()
