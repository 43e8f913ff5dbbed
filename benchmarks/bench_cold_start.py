"""Cold start: the first run of the demo on a fresh install, against a warm run.

Run from the repository root::

    python benchmarks/bench_cold_start.py              # the shear-test demo, cold then warm
    python benchmarks/bench_cold_start.py --repeat 2   # two cold/warm pairs (median)
    python benchmarks/bench_cold_start.py --script examples/rollup.py
    python benchmarks/bench_cold_start.py --against ../old-checkout   # before/after, alternated

Each cold run starts a new Python process with numba's on-disk cache pointed
at an empty folder (``NUMBA_CACHE_DIR``), so it compiles every kernel the
script uses, as a fresh install does; the warm run repeats the same command
with the cache it left. Times are wall-clock from the start of the process
to its end (imports, compilation, the solve and the output files), the
median over ``--repeat`` pairs; the ratio cold / warm is taken pair by pair
so that a change of the machine's load between pairs cancels. The machine's
load average is recorded with each pair: on a shared machine compare ratios
of one session, not absolute times. The processor time of each run (user plus
system, of the process and its children) is recorded too: another process's
load stretches the wall time far more than it.

``--against DIR`` runs the same pairs on another checkout of the package (its
own script, ``PYTHONPATH=DIR``), alternating with this one, and reports this
checkout's cold time over the other's; ``--without-helper`` does the same
with this checkout without its compile helper (``SKFEM_REISSNER_PRECOMPILE=0``,
see ``skfem_reissner/_precompile.py``). The processor time counts the helper
process too.

Writes ``benchmarks/results/cold_start.json`` (``--no-write``: print only).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(script: Path, cache: Path, out: Path, source: Path = ROOT,
         extra: dict | None = None) -> tuple[float, float]:
    """Wall and processor time of one ``python script out`` with numba's cache
    in ``cache``, the package taken from ``source`` (``extra``: more environment)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(source), **(extra or {}))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script), str(out)], cwd=source, env=env,
                          capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{script} failed (exit {proc.returncode}):\n{proc.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return elapsed, cpu


def pair(script: str, source: Path = ROOT, extra: dict | None = None) -> dict:
    """One cold run and one warm run of ``script`` with a fresh, private cache."""
    with tempfile.TemporaryDirectory(dir=ROOT / "benchmarks") as tmp:
        cache, out = Path(tmp) / "numba-cache", Path(tmp) / "out"
        cache.mkdir()
        load = os.getloadavg()[0]
        cold, cold_cpu = _run(source / script, cache, out, source, extra)
        warm, warm_cpu = _run(source / script, cache, out, source, extra)
    return {"cold_s": cold, "warm_s": warm, "ratio": cold / warm, "cold_cpu_s": cold_cpu,
            "warm_cpu_s": warm_cpu, "load_average": load}


def _say(name: str, i: int, p: dict) -> None:
    print(f"{name} pair {i + 1}: cold {p['cold_s']:.1f} s (cpu {p['cold_cpu_s']:.1f} s), "
          f"warm {p['warm_s']:.1f} s (cpu {p['warm_cpu_s']:.1f} s), ratio {p['ratio']:.1f} "
          f"(load average {p['load_average']:.2f})", flush=True)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--script", default="examples/shear_test.py",
                        help="script to run (relative to the repository root)")
    parser.add_argument("--repeat", type=int, default=1, help="cold/warm pairs")
    parser.add_argument("--no-write", action="store_true", help="print only")
    parser.add_argument("--against", type=Path, default=None,
                        help="another checkout to time alternately (before/after)")
    parser.add_argument("--without-helper", action="store_true",
                        help="time this checkout alternately without the compile helper "
                        "(SKFEM_REISSNER_PRECOMPILE=0) instead of another checkout")
    args = parser.parse_args(argv)
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    pairs, others = [], []
    for i in range(args.repeat):
        pairs.append(pair(args.script))
        _say("this", i, pairs[-1])
        if args.against:
            others.append(pair(args.script, args.against.resolve()))
            _say("other", i, others[-1])
        elif args.without_helper:
            others.append(pair(args.script, extra={"SKFEM_REISSNER_PRECOMPILE": "0"}))
            _say("without helper", i, others[-1])
    med = statistics.median
    report = {
        "script": args.script,
        "pairs": pairs,
        "cold_s": med(p["cold_s"] for p in pairs),
        "warm_s": med(p["warm_s"] for p in pairs),
        "ratio": med(p["ratio"] for p in pairs),
        "cold_cpu_s": med(p["cold_cpu_s"] for p in pairs),
        "targets": {"cold_s": 30.0, "ratio": 6.0},
    }
    print(f"median: cold {report['cold_s']:.1f} s (cpu {report['cold_cpu_s']:.1f} s), warm "
          f"{report['warm_s']:.1f} s, ratio {report['ratio']:.1f} (targets: at most 30 s and 6x)")
    if others:
        report["against"] = {
            "source": str(args.against) if args.against else "this, without the helper",
            "pairs": others,
            "cold_over_other": med(p["cold_s"] / o["cold_s"] for p, o in zip(pairs, others)),
            "cold_cpu_over_other": med(p["cold_cpu_s"] / o["cold_cpu_s"]
                                       for p, o in zip(pairs, others)),
        }
        print(f"cold over the other's: wall {report['against']['cold_over_other']:.2f}"
              f", cpu {report['against']['cold_cpu_over_other']:.2f}")
    if not args.no_write:
        path = ROOT / "benchmarks" / "results" / "cold_start.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")
    return report


if __name__ == "__main__":
    main()
