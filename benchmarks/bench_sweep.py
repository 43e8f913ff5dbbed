"""A parameter study on a local dask cluster against the same runs one after another.

Run: ``python benchmarks/bench_sweep.py [--quick] [--runs N] [--workers W]
[--nelems N] [--repeat R] [--json FILE]``.

The study: the example shear test (``skfem_reissner/examples/shear_test.toml``,
coarsened to ``--nelems`` elements per layer, default 24, and without
``.vtu`` output) for ``--runs`` values of the adhesive stiffness
``interfaces.0.law.k`` (default 32, 8 with ``--quick``), spaced
logarithmically over 0.8e5 ... 1.4e5 (the example has 1.25e5). Each run
follows the whole path (105-135 arc-length steps, 2-3 s on one core); on
this coarse mesh stiffer bonds make the path stop early or late, which
would make the runs' lengths uneven.

* **serial**: :func:`skfem_reissner.apps.study.evaluate` of every set in turn in
  this process, with one numba thread (as each worker has);
* **cluster**: :func:`skfem_reissner.apps.sweep.sweep` on a ``LocalCluster`` of
  ``--workers`` processes (default 2) started beforehand, each worker warmed
  up by one small run (imports, numba's cached kernels); the cluster's
  start is timed apart.

Printed: both wall times (median of ``--repeat``), the speed-up serial /
cluster, the median run time on each side (they differ when the cores are
shared with other work), and the scheduling overhead per run,
``(workers * wall_cluster - sum of the run times) / runs``: worker time that
no run used (scheduling, shipping rows, the idle tail at the end), also
relative to the median run time. The load average before and after tells
whether the machine was shared; when it was, the runs on the cluster are
slower than the serial ones (other programs take the cores the workers need)
and the speed-up is also given as it would be with the serial run times
(speed-up times the ratio of the median run times).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def _warm() -> float:
    """One small run (imports and numba's cached kernels); returns the pid."""
    from skfem_reissner.apps.study import evaluate
    from skfem_reissner.examples import example_path

    evaluate(example_path("shear_test"), {"layers.0.line.nelems": 24,
                                          "layers.1.line.nelems": 24, "output.vtk": False,
                                          "solver.max_steps": 5})
    return os.getpid()


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="8 runs instead of 32")
    ap.add_argument("--runs", type=int, default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--nelems", type=int, default=24)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = ap.parse_args(argv)
    runs = args.runs or (8 if args.quick else 32)

    import numba
    from distributed import Client

    from skfem_reissner.apps.study import evaluate
    from skfem_reissner.apps.sweep import local_cluster, sweep
    from skfem_reissner.examples import example_path

    scene = example_path("shear_test")
    fixed = {"layers.0.line.nelems": args.nelems, "layers.1.line.nelems": args.nelems,
             "output.vtk": False}
    sets = [{"interfaces.0.law.k": float(k), **fixed}
            for k in np.geomspace(0.8e5, 1.4e5, runs)]
    load_before = os.getloadavg()
    numba.set_num_threads(1)
    _warm()

    serial_walls, serial_runs, serial_rows = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        serial_rows = [evaluate(scene, p).row for p in sets]
        serial_walls.append(time.perf_counter() - t0)
        serial_runs += [r["wall_time"] for r in serial_rows]

    t0 = time.perf_counter()
    cluster = local_cluster(args.workers)
    client = Client(cluster)
    client.wait_for_workers(args.workers)
    start = time.perf_counter() - t0
    client.run(_warm)
    cluster_walls, cluster_runs, overheads, rows = [], [], [], []
    try:
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            table = sweep(scene, sets, client=client)
            wall = time.perf_counter() - t0
            rows = table.to_dict("records") if hasattr(table, "to_dict") else table
            times = [r["wall_time"] for r in rows]
            cluster_walls.append(wall)
            cluster_runs += times
            overheads.append((args.workers * wall - sum(times)) / runs)
    finally:
        client.close()
        cluster.close()
    load_after = os.getloadavg()

    same = all(a["status"] == b["status"] and a.get("peak_force") == b.get("peak_force")
               for a, b in zip(serial_rows, rows))
    ws, wc = statistics.median(serial_walls), statistics.median(cluster_walls)
    run_s, run_c = statistics.median(serial_runs), statistics.median(cluster_runs)
    over = statistics.median(overheads)
    out = {
        "runs": runs, "workers": args.workers, "nelems": args.nelems, "repeat": args.repeat,
        "converged": sum(r["status"] == "converged" for r in rows),
        "same_rows": same, "serial_wall": ws, "cluster_wall": wc, "speedup": ws / wc,
        "cluster_start": start, "median_run_serial": run_s, "median_run_cluster": run_c,
        "overhead_per_run": over, "overhead_relative": over / run_c,
        "run_slowdown": run_c / run_s, "speedup_same_run_times": ws / wc * run_c / run_s,
        "load_before": load_before, "load_after": load_after, "cores": os.cpu_count(),
    }
    print(f"shear test, {args.nelems} elements per layer, {runs} values of "
          f"interfaces.0.law.k, {args.workers} workers, {os.cpu_count()} cores; "
          f"{out['converged']} converged; rows equal to the serial ones: {same}")
    print(f"serial  : {ws:8.1f} s  (median run {run_s:.2f} s)")
    print(f"cluster : {wc:8.1f} s  (median run {run_c:.2f} s; cluster start {start:.1f} s)")
    print(f"speed-up: {ws / wc:8.2f} x  ({ws / wc * run_c / run_s:.2f} x had the runs on the "
          f"cluster been as fast as the serial ones; they took {run_c / run_s:.2f} x as long)")
    print(f"overhead: {over * 1e3:8.1f} ms per run = {100 * over / run_c:.1f} % of a run")
    print(f"load average before {load_before[0]:.1f}, after {load_after[0]:.1f}")
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
