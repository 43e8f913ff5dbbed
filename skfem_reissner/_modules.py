"""Modules that can be called as their main function (``sr.sweep(...)``).

``skfem_reissner.apps.sweep`` and ``skfem_reissner.apps.calibrate`` are modules (their
helpers live there) and, through the package, the names users call: the
module object itself forwards a call to its function of the same name.
"""

from __future__ import annotations

import sys
import types
from typing import Any


class _CallableModule(types.ModuleType):
    """A module whose call is the call of its function of the same name."""

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return getattr(self, self.__name__.rsplit(".", 1)[-1])(*args, **kwargs)


def make_callable(module_name: str) -> None:
    """Let ``sys.modules[module_name](...)`` call its function of the same name.

    Examples
    --------
    >>> import types, sys
    >>> m = types.ModuleType("demo_mod")
    >>> m.demo_mod = lambda x: 2 * x
    >>> sys.modules["demo_mod"] = m
    >>> make_callable("demo_mod")
    >>> m(21)
    42
    >>> del sys.modules["demo_mod"]
    """
    sys.modules[module_name].__class__ = _CallableModule
