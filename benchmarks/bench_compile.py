"""Where a first run's compilation goes: numba's compile time per kernel.

Run from the repository root, with an empty numba cache (else nothing
compiles)::

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/bench_compile.py
    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/bench_compile.py examples/shear_test.py out/x

Without a script it runs a small shear test (``ShearTest(nelems=8,
max_steps=5)``: every kernel the demo compiles). It listens to numba's
``numba:compile`` events (raised for a compilation, not for a cache hit) and
prints, per compiled function, the time of its own compilation (without the
callees compiled inside it), the time with them, and how many versions
(type signatures) were compiled, the largest first.
"""

from __future__ import annotations

import runpy
import sys
import time
from collections import defaultdict

from numba.core import event


def main(argv: list[str]) -> None:
    own: dict[str, float] = defaultdict(float)
    total: dict[str, float] = defaultdict(float)
    versions: dict[str, int] = defaultdict(int)
    stack: list[list[float]] = []

    class Listener(event.Listener):
        def on_start(self, ev) -> None:
            stack.append([time.perf_counter(), 0.0])

        def on_end(self, ev) -> None:
            func = ev.data["dispatcher"].py_func
            t0, inner = stack.pop()
            t = time.perf_counter() - t0
            if stack:
                stack[-1][1] += t
            name = f"{func.__module__.rsplit('.', 1)[-1]}.{func.__qualname__}"
            own[name] += t - inner
            total[name] += t
            versions[name] += 1

    event.register("numba:compile", Listener())
    t0 = time.perf_counter()
    if argv:
        sys.argv = list(argv)
        runpy.run_path(argv[0], run_name="__main__")
    else:
        from skfem_reissner.apps.shear_test import ShearTest, run_shear_test

        run_shear_test(ShearTest(nelems=8, max_steps=5))
    print(f"run {time.perf_counter() - t0:.1f} s, of which compiling "
          f"{sum(own.values()):.1f} s")
    print("  own (s)  with callees (s)  versions  function")
    for name in sorted(own, key=own.get, reverse=True)[:30]:
        print(f"  {own[name]:7.2f}  {total[name]:16.2f}  {versions[name]:8d}  {name}")


if __name__ == "__main__":
    main(sys.argv[1:])
