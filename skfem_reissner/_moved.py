"""Old module names that stay importable after a module has moved.

:func:`install` puts a finder on :data:`sys.meta_path` that answers an import
of an old name (``skfem_reissner.shear_test``) with the module that holds its
contents now (``skfem_reissner.apps.shear_test``): the same module object, so
that its functions, its private names and a monkeypatch of it are shared by
both names. The new module is imported only when the old name is.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import types


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finder and loader of the old names of one package."""

    def __init__(self, package: str, moved: dict[str, str]) -> None:
        self.package = package
        self.moved = {f"{package}.{old}": f"{package}.{new}" for old, new in moved.items()}
        self._specs: dict[str, importlib.machinery.ModuleSpec] = {}

    def find_spec(self, fullname: str, path=None, target=None):
        if fullname not in self.moved:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec) -> types.ModuleType:
        # the module of the new name; the import system then sets its __spec__
        # to the old name's, which exec_module puts back
        module = importlib.import_module(self.moved[spec.name])
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        # already executed under its new name: it keeps its own spec (whose
        # parent is its __package__, which relative imports check)
        module.__spec__ = self._specs.pop(module.__spec__.name, module.__spec__)


def install(package: str, moved: dict[str, str]) -> None:
    """Let ``package.<old>`` import ``package.<new>`` for each item of ``moved``.

    Examples
    --------
    >>> import skfem_reissner.shear_test as old
    >>> import skfem_reissner.apps.shear_test as new
    >>> old is new
    True
    """
    if not any(isinstance(f, _Alias) and f.package == package for f in sys.meta_path):
        sys.meta_path.append(_Alias(package, moved))
