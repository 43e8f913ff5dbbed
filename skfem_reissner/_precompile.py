"""Compilation ahead on a second core, on a first run.

numba compiles one kernel after the other (under one lock per process), and a
first run spends most of its time there. When the first kernel of a run starts
to compile (numba's compile event, see :mod:`skfem_reissner._jit`),
:func:`start` launches one helper process (``python -m
skfem_reissner._precompile PLAN``) that compiles into numba's on-disk cache the
kernels this run needs *later* (:data:`PLANS`, chosen by the module of that
first kernel), for the argument types recorded in ``_signatures.pickle``,
while this process compiles the kernels it needs first (the interfaces'
kinematics, the element kernel). When this process comes to one of the
helper's kernels, numba loads it from the cache; should the helper still be
compiling it, this process waits for it (or for the helper's end) instead of
compiling it twice.

It runs only where it can help: two cores or more, numba's own cache
locator, a record that the installed numba reads, and not in the helper
itself. ``SKFEM_REISSNER_PRECOMPILE=0`` turns it off. When the helper fails,
this process compiles what it needs, as without it. The record is made by
``python -m skfem_reissner._precompile --record`` (``tests/test_precompile.py``
checks that it holds the argument types the kernels are called with).
"""

from __future__ import annotations

import atexit
import importlib
import os
import pickle
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ENV = "SKFEM_REISSNER_PRECOMPILE"
RECORD = Path(__file__).with_name("_signatures.pickle")

_PASSES = "skfem_reissner.solvers.passes"
_BAND = "skfem_reissner.linalg.band"
_SWEEP = "skfem_reissner.linalg.band_sweep"
_INTERFACE = "skfem_reissner.interface.kernels"

#: What the helper compiles, in order, by the module whose kernel compiles
#: first here: the interfaces' kinematics come first in a model with
#: interfaces (its pairing), then the element kernel; a model of beams alone
#: starts with the element kernel. Measured on the 8-element shear test, this
#: process reaches the helper's first kernel after 17 s (kinematics and the
#: element kernel), the helper needs about 19 s for its list.
PLANS = {
    "beams": [
        (_PASSES, "_scatter_rows"), (_PASSES, "_beam_residual"), (_PASSES, "_residual_norms"),
        (_PASSES, "_residual_test"), (_PASSES, "_accepted"), (_SWEEP, "_sweep_factor"),
        (_SWEEP, "_sweep_back"), (_PASSES, "_update_state"), (_BAND, "_add_at"),
        (_BAND, "_add_at_two"),
    ],
    "interfaces": [
        (_PASSES, "_scatter_rows"), (_INTERFACE, "_element_loop"),
        (_INTERFACE, "_interpolate_rows_loop"), (_INTERFACE, "_pair_loop"),
        (_BAND, "_add_at_two"), (_BAND, "_add_at"), (_SWEEP, "_sweep_factor"),
        (_SWEEP, "_sweep_back"), (_PASSES, "_update_state"), (_PASSES, "_residual_norms"),
        (_PASSES, "_beam_residual"),
    ],
}

#: The longest this process waits for the helper to finish one kernel.
WAIT_LIMIT = 300.0

_started = False


def plan_for(module: str) -> str:
    """The plan when the first kernel to compile is one of ``module``.

    Examples
    --------
    >>> plan_for("skfem_reissner.interface.kernels"), plan_for("skfem_reissner.beam.element")
    ('interfaces', 'beams')
    """
    return "interfaces" if module == _INTERFACE else "beams"


def enabled() -> bool:
    """Whether a helper may start: not turned off, two cores, numba's own cache,
    a Python executable to start it with.

    Examples
    --------
    >>> isinstance(enabled(), bool)
    True
    """
    if os.environ.get(ENV, "1").strip() in ("0", "false", "no", "off"):
        return False
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        cores = os.cpu_count() or 1
    if cores < 2:
        return False
    if os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") or os.environ.get("NUMBA_DISABLE_JIT",
                                                                       "0") not in ("", "0"):
        return False
    return bool(sys.executable) and not getattr(sys, "frozen", False)


def load_record(path: Path = RECORD) -> dict:
    """The recorded argument types per kernel, ``{(module, name): [args, ...]}``;
    empty when the file is missing or the installed numba cannot read it.

    Examples
    --------
    >>> record = load_record()
    >>> all(isinstance(key, tuple) and len(key) == 2 for key in record)
    True
    """
    try:
        with open(path, "rb") as file:
            record = pickle.load(file)
    except Exception:  # noqa: BLE001 - another numba's types, a missing file: no helper
        return {}
    return record if isinstance(record, dict) else {}


class Helper:
    """A helper process and what it reports done (``done MODULE:NAME`` lines)."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.done: set[tuple[str, str]] = set()
        self.abandoned = False  # a wait ran out: no more waiting for this helper
        self._changed = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.process.stdout:
            if line.startswith("done "):
                module, _, name = line[5:].strip().partition(":")
                with self._changed:
                    self.done.add((module, name))
                    self._changed.notify_all()
        self.process.wait()
        with self._changed:
            self._changed.notify_all()

    def alive(self) -> bool:
        """Whether the helper still runs (its output not read to the end)."""
        return self._reader.is_alive()

    def wait(self, key: tuple[str, str], limit: float = WAIT_LIMIT) -> bool:
        """Wait until the helper reports ``key`` done (True) or ends, or
        ``limit`` seconds have passed (False; later waits then return at once)."""
        end = time.monotonic() + limit
        with self._changed:
            while key not in self.done and self.alive() and not self.abandoned:
                left = end - time.monotonic()
                if left <= 0:
                    self.abandoned = True
                    return False
                self._changed.wait(min(left, 0.5))
            return key in self.done

    def stop(self) -> None:
        """End the helper (at exit: what it did not finish, this run did not need)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover - a stuck helper
                self.process.kill()


def launch(keys: list[tuple[str, str]]) -> Helper:
    """Start a helper compiling ``keys`` (``module:name`` arguments)."""
    env = dict(os.environ, **{ENV: "0"})
    # the cache folder numba settled on in this process (its configuration is
    # read at import: a NUMBA_CACHE_DIR set since then is not this run's)
    import numba

    env.pop("NUMBA_CACHE_DIR", None)
    if numba.config.CACHE_DIR:
        env["NUMBA_CACHE_DIR"] = os.path.abspath(numba.config.CACHE_DIR)
    # started in the folder that holds this package, so that ``-m`` imports this
    # copy of it (the one whose kernels this run loads), not another one
    home = str(Path(__file__).resolve().parent.parent)
    process = subprocess.Popen(
        [sys.executable, "-m", "skfem_reissner._precompile",
         *(f"{module}:{name}" for module, name in keys)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True, env=env, cwd=home)
    helper = Helper(process)
    atexit.register(helper.stop)
    return helper


def _claim(helper: Helper, key: tuple[str, str]) -> None:
    """Let this process wait for the helper before it compiles ``key`` itself:
    numba calls a dispatcher's ``_compile_for_args`` for argument types it has
    no compiled version of (the instance attribute shadows the method)."""
    disp = getattr(importlib.import_module(key[0]), key[1])
    compile_for_args = disp._compile_for_args

    def wait_then_compile(*args, **kwargs):
        helper.wait(key)
        return compile_for_args(*args, **kwargs)

    disp._compile_for_args = wait_then_compile


def start(first_module: str) -> Helper | None:
    """At the first compilation of a run: launch the helper for the plan of
    ``first_module``, once per process, where :func:`enabled`.

    Examples
    --------
    Never twice in one process (nor in the helper, whose environment turns it off):

    >>> import skfem_reissner._precompile as pc
    >>> pc._started, was = True, pc._started
    >>> pc.start("skfem_reissner.beam.element") is None
    True
    >>> pc._started = was
    """
    global _started
    if _started or not enabled():
        return None
    _started = True
    record = load_record()
    keys = [key for key in PLANS[plan_for(first_module)] if record.get(key)]
    if not keys:
        return None
    helper = launch(keys)
    for key in keys:
        _claim(helper, key)
    return helper


def _compile(keys: list[tuple[str, str]], record: dict) -> None:
    """The helper: compile each of ``keys`` for its recorded types, in order,
    and say so on stdout."""
    for module, name in keys:
        disp = getattr(importlib.import_module(module), name)
        for args in record.get((module, name), ()):
            try:
                disp.compile(tuple(args))
            except Exception as err:  # noqa: BLE001 - the run that needs it compiles it
                print(f"{module}:{name}: {type(err).__name__}: {err}", file=sys.stderr)
        print(f"done {module}:{name}", flush=True)


# the runs whose compilations make the record: every kernel of the plans
_RECORD_RUNS = """
import numpy as np
import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest, run_shear_test
from skfem_reissner.interface.laws import Linear

run_shear_test(ShearTest(nelems=8, max_steps=3))
section = sr.Section(1e4, 1e4, 1e4, 1.0, 1.0, 1.0)
for n in (4, 400, 4000):
    beam = sr.Beam(sr.arc_mesh(1.0, np.pi / 4, n), section)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 1.0])
    assert sr.solve(model).converged
beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 16), section)
model = sr.Model([beam])
model.fix(beam, "start", ["r^1", "theta^1"])
model.foundation(beam, Linear([1.0, 1e3, 1e3]))
model.distributed_force(beam, [0.0, 0.0, -1.0])
assert sr.solve(model).converged
"""


def record(path: Path = RECORD) -> dict:
    """Run :data:`_RECORD_RUNS` on an empty cache and write the argument types
    of every compilation of a kernel of :data:`PLANS` to ``path``."""
    keys = {key for plan in PLANS.values() for key in plan}
    listener = (
        "from numba.core import event\n"
        "import pickle, sys\n"
        "seen = {}\n"
        "class Listen(event.Listener):\n"
        "    def on_start(self, ev):\n"
        "        f = ev.data['dispatcher'].py_func\n"
        "        key = (f.__module__, f.__qualname__)\n"
        "        if key in KEYS and ev.data['args'] not in seen.setdefault(key, []):\n"
        "            seen[key].append(ev.data['args'])\n"
        "    def on_end(self, ev):\n"
        "        pass\n"
        "event.register('numba:compile', Listen())\n")
    code = (f"KEYS = {sorted(keys)!r}\n" + listener + _RECORD_RUNS
            + f"\npickle.dump(seen, open({str(path)!r}, 'wb'))\n")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, **{ENV: "0"})
        subprocess.run([sys.executable, "-c", code], check=True, env=env)
    return load_record(path)


def _main(argv: list[str]) -> int:
    if argv == ["--record"]:
        got = record()
        print(f"recorded {sum(map(len, got.values()))} signatures of {len(got)} kernels "
              f"into {RECORD}")
        return 0
    keys = [tuple(a.split(":", 1)) for a in argv]
    _compile(keys, load_record())
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
