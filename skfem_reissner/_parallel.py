"""The compiled loops run in chunks on Python threads.

Every compiled kernel is serial and releases the GIL (``nogil=True``), so
chunks of a loop run in parallel on a pool of threads: :func:`run_chunks`
splits ``range(n)`` into contiguous chunks and calls the kernel once per
chunk, the first in the calling thread. The number of threads is numba's
(``NUMBA_NUM_THREADS``, or ``numba.set_num_threads``).

This replaces numba's parallel loops (``prange``): they ran the same chunks,
but each compiled with its own parallel lowering, which took a third of a
first run's compilation (the interface passes alone 9 s of the shear test's
first run). An exception in a chunk reaches the caller as itself.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

_lock = threading.Lock()
_pool: ThreadPoolExecutor | None = None
_pool_size = 0


def threads() -> int:
    """The number of threads the compiled loops use (numba's setting).

    Examples
    --------
    >>> threads() >= 1
    True
    """
    import numba  # here: without numba, _jit says what to install

    return int(numba.get_num_threads())


def _executor(workers: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    with _lock:
        if _pool is None or _pool_size < workers:
            if _pool is not None:
                _pool.shutdown(wait=False)
            _pool = ThreadPoolExecutor(max_workers=workers,
                                       thread_name_prefix="skfem_reissner")
            _pool_size = workers
        return _pool


def run_chunks(kernel: Callable[..., Any], n: int, nchunks: int, *args: Any) -> None:
    """Call ``kernel(*args, start, stop)`` on ``nchunks`` chunks of ``range(n)``.

    The chunks are contiguous and cover ``range(n)`` in order; the first runs
    in this thread and the others on the pool, all before this returns. The
    first exception raised by a chunk is raised here (after every chunk has
    finished).

    Examples
    --------
    >>> import numpy as np
    >>> out = np.zeros(10)
    >>> def fill(a, start, stop):
    ...     a[start:stop] = start
    >>> run_chunks(fill, 10, 3, out)
    >>> out.tolist()
    [0.0, 0.0, 0.0, 3.0, 3.0, 3.0, 6.0, 6.0, 6.0, 6.0]
    """
    nchunks = max(1, min(int(nchunks), int(n)))
    if nchunks == 1:
        kernel(*args, 0, n)
        return
    bounds = [(n * c) // nchunks for c in range(nchunks + 1)]
    pool = _executor(nchunks - 1)
    futures = [pool.submit(kernel, *args, bounds[c], bounds[c + 1])
               for c in range(1, nchunks)]
    _finish(futures, lambda: kernel(*args, bounds[0], bounds[1]))


def _finish(futures: list, own: Callable[[], Any]) -> Any:
    """Run ``own`` here, wait for ``futures`` (even when ``own`` raises: they
    write into the same arrays), raise the first error; ``own``'s result."""
    try:
        result = own()
    finally:
        errors = [f.exception() for f in futures]
    for err in errors:
        if err is not None:
            raise err
    return result


def run_tasks(*tasks: Callable[[], Any]) -> list[Any]:
    """Run independent calls at once (the first in this thread); their results.

    Examples
    --------
    >>> run_tasks(lambda: 1, lambda: 2)
    [1, 2]
    """
    if len(tasks) == 1 or threads() == 1:
        return [t() for t in tasks]
    pool = _executor(len(tasks) - 1)
    futures = [pool.submit(t) for t in tasks[1:]]
    first = _finish(futures, tasks[0])
    return [first, *(f.result() for f in futures)]
