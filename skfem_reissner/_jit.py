"""numba settings shared by the compiled kernels: the jit options, the lazily
compiled helpers of one signature (:func:`typed`) and the compile notice."""

from __future__ import annotations

try:
    import numba
    from numba import njit
except ImportError as err:  # pragma: no cover - depends on the environment
    raise ImportError(
        "skfem_reissner needs numba, a core dependency (its kernels are compiled): "
        "pip install numba") from err

__all__ = ["available", "typed"]

#: Kept for callers of earlier versions: numba is a core dependency, so the
#: compiled kernels are always there.
available = True


class _CompileNotice(numba.core.event.Listener):
    """At the first compilation of a kernel of the package (numba's
    ``numba:compile`` event, which a cache hit does not raise): the notice of
    :func:`skfem_reissner.progress.announce_compilation`, unless that said it
    already, and the helper process of :mod:`skfem_reissner._precompile`; and
    at the first of each module, its helpers of :func:`typed`."""

    def on_start(self, event) -> None:
        disp = event.data.get("dispatcher")
        func = getattr(disp, "py_func", None)
        if not getattr(func, "__module__", "").startswith(__name__.rpartition(".")[0]):
            return
        if any(disp is d for pending in _typed_pending.values() for d, _ in pending):
            # a helper typed from a caller outside the package (which raises
            # no event first): it compiles for that caller's types, as numba
            # would; compiling the helpers now would recurse into it
            return
        from . import _precompile
        from .progress import _compiling

        _compiling()
        _precompile.start(func.__module__)  # once: the run's later kernels on a second core
        if func.__module__ not in _typed_started:
            _compile_typed(func.__module__)

    def on_end(self, event) -> None:
        pass


numba.core.event.register("numba:compile", _CompileNotice())


_JIT = {"cache": True, "fastmath": False, "nogil": True}
# per module of the package: (dispatcher, signature) to compile before the
# first kernel of that module (or of a module that uses it) compiles; those of
# the block helpers before the first kernel of any module
_SHARED = "skfem_reissner.linalg.blocks"
_typed_pending: dict[str, list] = {}
_typed_started: set[str] = set()


def _compile_typed(module: str) -> None:
    """Compile the pending helpers of :func:`typed` of ``module`` and of the
    block helpers (which every kernel module uses), in the order of definition:
    a helper's callees are fixed to their signatures before it compiles."""
    for name in dict.fromkeys((_SHARED, module)):
        _typed_started.add(name)  # first: these compilations raise the event too
        pending = _typed_pending.get(name, [])
        while pending:
            disp, sig = pending.pop(0)
            disp.compile(sig)
            disp.disable_compile()


def typed(signature: tuple, **options):
    """``njit`` for one ``signature`` only, compiled when the first kernel of
    the function's module compiles (later calls convert their arguments to
    it). The function's ``__module__`` names the module."""
    def decorate(func):
        disp = njit(**options)(func)
        _typed_pending.setdefault(func.__module__, []).append((disp, signature))
        if func.__module__ in _typed_started:
            _compile_typed(func.__module__)
        return disp
    return decorate
