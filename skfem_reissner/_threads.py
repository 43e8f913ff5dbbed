"""BLAS threads while the solvers run.

The large linear algebra of a solve is the package's own compiled code (band
assembly, band LU, the sweep solver), threaded by numba. What the solvers
ask of BLAS are vector operations (dot products and norms of the arc-length
step, small dense products). OpenBLAS splits a dot product of more than
about 1e4 entries over its threads, which then keep spinning for a while
and take the cores from numba's threads: on two cores the shear test with
3200 elements per beam (over 1e4 translations) took 16.6 µs per element per
Newton iteration with OpenBLAS's default threads and 9.2 µs with one thread
(alternating in one process), the same as at 1600 elements (10.8 and
10.9 µs), where the vectors stay below the threshold. So the solvers run with
BLAS limited to one thread and give the caller's setting back when they
return (:func:`single_threaded_blas`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

__all__ = ["single_threaded_blas", "with_single_threaded_blas"]

_controller = None
F = TypeVar("F", bound=Callable[..., Any])


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Limit BLAS to one thread inside the block (the previous limits come back after).

    The libraries are looked up once, on first use (all BLAS libraries that
    numpy and scipy load are loaded by then); then each library's thread
    count is read, set to one where it is not, and set back after the block
    (a few microseconds: it runs around every solve).

    Examples
    --------
    >>> from threadpoolctl import threadpool_info
    >>> with single_threaded_blas():
    ...     inside = {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    >>> inside <= {1}
    True
    """
    global _controller
    if _controller is None:
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController().select(user_api="blas").lib_controllers
    changed = [(lib, n) for lib in _controller if (n := lib.num_threads) != 1]
    for lib, _ in changed:
        lib.set_num_threads(1)
    try:
        yield
    finally:
        for lib, n in changed:
            lib.set_num_threads(n)


def with_single_threaded_blas(func: F) -> F:
    """Decorator: run ``func`` inside :func:`single_threaded_blas`."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with single_threaded_blas():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]
