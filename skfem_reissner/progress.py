"""Progress of a run: a live display on a terminal, log lines elsewhere.

:class:`Progress` is what the command line shows while
:func:`~skfem_reissner.solve` or :func:`~skfem_reissner.solve_path` follow a
load path; its :meth:`Progress.step` is the solvers' ``progress`` callback.

* On a terminal (or with ``force_terminal=True``) it is a live ``rich``
  display: the step, the load factor (with the fraction of the final load
  factor when ``total`` is given), the Newton iterations of the last step and
  of all steps, and the elapsed time. When the display ends, the cursor is at
  the start of a fresh line.
* Elsewhere (a pipe, a log file, continuous integration, Jupyter) and when
  ``rich`` cannot be imported, it writes plain lines such as ::

      solving: step 12  load factor 0.4321  iterations 4 (total 51)  elapsed 3.2 s

  flushed at once. Unless ``verbose=True``, these lines are throttled: the
  first step is always written, later ones at most once every
  :data:`THROTTLE` seconds, and the last step seen, if it was held back, is
  written when the display ends.

:meth:`Progress.note` writes a one-off line above the display (never on the
bar), :meth:`Progress.writing` follows the writing of output files.

The compiled kernels (the element's, :mod:`~skfem_reissner.beam.element`,
and the interfaces', :mod:`~skfem_reissner.interface.kernels`, with the
helpers they call) are compiled by numba on their
first use and kept in numba's on-disk cache. :func:`kernels_compiled` tells,
without importing or compiling them, whether that cache looks populated, and
:func:`announce_compilation` says that a compilation is about to happen when
it is not. Whoever runs the kernels, the first compilation of one (numba's
compile event, which a kernel loaded from the cache does not raise) prints
:data:`COMPILATION_NOTICE` on stderr, once per process, unless
:func:`announce_compilation` said it already.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import importlib.util
import io
import os
import pickle
import struct
import sys
import time
from types import SimpleNamespace
from typing import IO, TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from typing_extensions import Self

__all__ = ["COMPILATION_NOTICE", "THROTTLE", "Progress", "announce_compilation",
           "kernels_compiled"]

#: The line :func:`announce_compilation` prints, and stderr gets when the first
#: kernel compiles in a process that was not told (numba's compile event).
COMPILATION_NOTICE = "compiling the kernels (first run only, about half a minute) ..."

#: Least time (seconds) between two plain progress lines of the same kind
#: (steps, output files) unless ``verbose``.
THROTTLE = 1.0

# the clock of the plain lines (a module global so that tests can replace it)
_now = time.monotonic


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _load_rich() -> SimpleNamespace | None:
    """The parts of ``rich`` the live display uses, or None without rich."""
    try:
        from rich.console import Console
        from rich.progress import BarColumn, TextColumn, TimeElapsedColumn
        from rich.progress import Progress as RichProgress
        from rich.table import Column
    except ImportError:
        return None
    return SimpleNamespace(Console=Console, Progress=RichProgress, BarColumn=BarColumn,
                           TextColumn=TextColumn, TimeElapsedColumn=TimeElapsedColumn,
                           Column=Column)


class Progress:
    """Progress of a run on a stream (default ``sys.stderr``).

    Parameters
    ----------
    stream
        Where to write; ``sys.stderr`` (at the time of the call) by default.
    verbose
        In the plain mode, write a line for every step (and every call of
        :meth:`writing`) instead of at most one every :data:`THROTTLE`
        seconds.
    total
        The final load factor, if known: the fraction done is then shown.
    label
        What is running, shown in front of the step (e.g. ``"solving"``).
    force_terminal
        True for the live display, False for plain lines, None (default) to
        choose by ``stream.isatty()``. Without ``rich``, lines are plain.

    Notes
    -----
    Use it as a context manager: leaving the context ends the display (with a
    final newline on a terminal, and the held-back last step in the plain
    mode), also when an exception passes through. Without a context, call
    :meth:`close` at the end. The live display starts on entering the context
    (or on the first call of :meth:`step` or :meth:`writing`), so that the
    elapsed time runs while the first step, possibly with the compilation of
    the kernels, is computed. While it runs, what is printed on its stream
    (``sys.stdout`` or ``sys.stderr``), and on the other one of the two if
    both are terminals, lands above it.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> with Progress(out, verbose=True, total=1.0) as progress:
    ...     progress.step(1, 0.25, 3)
    ...     progress.note("halving the step")
    ...     progress.step(2, 0.5, 4)
    >>> print(out.getvalue())  # doctest: +ELLIPSIS
    solving: step 1  load factor 0.25 (25.0 %)  iterations 3 (total 3)  elapsed ... s
    halving the step
    solving: step 2  load factor 0.5 (50.0 %)  iterations 4 (total 7)  elapsed ... s
    <BLANKLINE>
    >>> progress.interactive, progress.steps, progress.iterations
    (False, 2, 7)
    >>> progress.elapsed >= 0.0
    True
    """

    def __init__(self, stream: IO[str] | None = None, *, verbose: bool = False,
                 total: float | None = None, label: str = "solving",
                 force_terminal: bool | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.verbose = bool(verbose)
        self.total = None if total is None else float(total)
        self.label = label
        terminal = _isatty(self.stream) if force_terminal is None else bool(force_terminal)
        self._rich = _load_rich() if terminal else None
        self._start = _now()
        self._display: Any = None  # the rich progress display while it is shown
        self._task: Any = None
        self._write_tasks: dict[str, Any] = {}
        self._steps = 0
        self._iterations = 0
        self._last_step: tuple[int, float, int] | None = None
        self._last_line: dict[str, float] = {}  # kind -> time of its last plain line
        self._held: dict[str, str] = {}  # kind -> last plain line held back

    # -- state ------------------------------------------------------------

    @property
    def interactive(self) -> bool:
        """Whether the live (``rich``) display is used rather than plain lines."""
        return self._rich is not None

    @property
    def elapsed(self) -> float:
        """Seconds since the display was created or, later, entered."""
        return _now() - self._start

    @property
    def steps(self) -> int:
        """Number of steps reported so far."""
        return self._steps

    @property
    def iterations(self) -> int:
        """Newton iterations of all steps reported so far."""
        return self._iterations

    # -- context ----------------------------------------------------------

    def __enter__(self) -> Self:
        self._start = _now()
        if self.interactive:
            self._show()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End the display: the held-back lines, a final newline on a terminal.

        Called on leaving the context; call it when the display is used
        without one.

        Examples
        --------
        >>> import io
        >>> out = io.StringIO()
        >>> progress = Progress(out)
        >>> progress.step(1, 0.5, 3)
        >>> progress.step(2, 1.0, 2)  # within a second of the first: held back
        >>> progress.close()
        >>> len(out.getvalue().splitlines())
        2
        """
        if self._display is not None:
            display, self._display = self._display, None
            self._task = None
            self._write_tasks = {}
            display.stop()
        else:
            self._release()
        self._flush()

    # -- reports ----------------------------------------------------------

    def step(self, step: int, load_factor: float, iterations: int) -> None:
        """Report a converged step (the solvers' ``progress`` callback).

        Parameters
        ----------
        step
            Number of the step.
        load_factor
            Load factor reached.
        iterations
            Newton iterations the step took.

        Examples
        --------
        >>> import io
        >>> out = io.StringIO()
        >>> progress = Progress(out, verbose=True)
        >>> progress.step(3, -0.125, 2)
        >>> out.getvalue()  # doctest: +ELLIPSIS
        'solving: step 3  load factor -0.125  iterations 2 (total 2)  elapsed ... s\\n'
        """
        self._steps += 1
        self._iterations += int(iterations)
        self._last_step = (int(step), float(load_factor), int(iterations))
        if self.interactive:
            self._show()
            fraction = self._fraction(load_factor)
            self._display.update(self._task, info=self._step_info(short=True),
                                 completed=None if fraction is None
                                 else min(max(fraction, 0.0), 1.0))
            return
        self._plain("step", self._step_line(), first=self._steps == 1)

    def note(self, text: str) -> None:
        """Write a one-off line above the display, never on the bar.

        Parameters
        ----------
        text
            The line (e.g. why the run stopped). It is printed as it is: no
            ``rich`` markup is interpreted.

        Examples
        --------
        >>> import io
        >>> out = io.StringIO()
        >>> Progress(out).note("stopped at step 30: the path turned back")
        >>> out.getvalue()
        'stopped at step 30: the path turned back\\n'
        """
        if self._display is not None:
            self._display.console.print(str(text), markup=False, highlight=False, emoji=False,
                                        soft_wrap=True)
            return
        self._release()
        self._write(str(text))

    def writing(self, done: int, total: int, what: str = "writing output") -> None:
        """Report that ``done`` of ``total`` output files (or items) are written.

        In the plain mode the first call, the last one (``done >= total``) and
        at most one line every :data:`THROTTLE` seconds in between are
        written (every call with ``verbose``). On a terminal, it adds a bar
        below the one of the solve, whose clock stops.

        Parameters
        ----------
        done
            Files (or items) written so far.
        total
            Files (or items) to write.
        what
            What is being written, in front of the count.

        Examples
        --------
        >>> import io
        >>> out = io.StringIO()
        >>> progress = Progress(out)
        >>> for k in range(4):
        ...     progress.writing(k, 3, "writing vtk")
        >>> print(out.getvalue())  # doctest: +ELLIPSIS
        writing vtk: 0/3  elapsed ... s
        writing vtk: 3/3  elapsed ... s
        <BLANKLINE>
        """
        done, total = int(done), int(total)
        if self.interactive:
            self._show()
            if self._task is not None:
                self._display.stop_task(self._task)  # the solve is over: freeze its time
            info = f"{done}/{total}"
            if what not in self._write_tasks:
                self._write_tasks[what] = self._display.add_task(
                    what, total=max(total, 1), completed=done, info=info)
            else:
                self._display.update(self._write_tasks[what], total=max(total, 1),
                                     completed=done, info=info)
            return
        kind = f"writing {what}"
        line = f"{what}: {done}/{total}  elapsed {self.elapsed:.1f} s"
        self._plain(kind, line, first=kind not in self._last_line or done >= total)

    # -- helpers ----------------------------------------------------------

    def _fraction(self, load_factor: float) -> float | None:
        if self.total is None or self.total == 0.0:
            return None
        return float(load_factor) / self.total

    def _step_info(self, short: bool = False) -> str:
        """The last step, in words (shorter for the live display)."""
        if self._last_step is None:
            return "waiting for the first step"
        step, load_factor, iterations = self._last_step
        fraction = self._fraction(load_factor)
        done = "" if fraction is None else f" ({100.0 * fraction:.1f} %)"
        if short:
            return (f"step {step}  load {load_factor:.6g}{done}  "
                    f"iter. {iterations} ({self._iterations} total)")
        return (f"step {step}  load factor {load_factor:.6g}{done}  "
                f"iterations {iterations} (total {self._iterations})")

    def _step_line(self) -> str:
        head = f"{self.label}: " if self.label else ""
        return f"{head}{self._step_info()}  elapsed {self.elapsed:.1f} s"

    def _show(self) -> None:
        """Start the live display, if it is not shown."""
        if self._display is not None:
            return
        r = self._rich
        real = _isatty(self.stream)  # a terminal, likely shared with stdout and stderr
        console = r.Console(file=self.stream, force_terminal=True, force_jupyter=False)
        display = r.Progress(
            r.TextColumn("{task.description}", markup=False,
                         table_column=r.Column(no_wrap=True)),
            r.BarColumn(bar_width=None, table_column=r.Column(ratio=1, min_width=4)),
            r.TextColumn("{task.fields[info]}", markup=False,
                         table_column=r.Column(no_wrap=True)),
            r.TimeElapsedColumn(table_column=r.Column(no_wrap=True, min_width=7)),
            console=console,
            transient=False,
            refresh_per_second=4,
            redirect_stderr=self.stream is sys.stderr or (real and _isatty(sys.stderr)),
            redirect_stdout=self.stream is sys.stdout or (real and _isatty(sys.stdout)),
        )
        self._task = display.add_task(self.label, total=None if self.total is None else 1.0,
                                      info=self._step_info(short=True))
        if self._last_step is not None:
            fraction = self._fraction(self._last_step[1])
            if fraction is not None:
                display.update(self._task, completed=min(max(fraction, 0.0), 1.0))
        self._write_tasks = {}
        display.start()
        self._display = display

    def _plain(self, kind: str, line: str, *, first: bool) -> None:
        """Write ``line`` now or hold it back (throttle)."""
        now = _now()
        last = self._last_line.get(kind)
        if self.verbose or first or last is None or now - last >= THROTTLE:
            self._held.pop(kind, None)
            self._last_line[kind] = now
            self._write(line)
        else:
            self._held[kind] = line

    def _release(self) -> None:
        """Write the plain lines held back."""
        held, self._held = self._held, {}
        for kind, line in held.items():
            self._last_line[kind] = _now()
            self._write(line)

    def _write(self, line: str) -> None:
        self.stream.write(line + "\n")
        self._flush()

    def _flush(self) -> None:
        try:
            self.stream.flush()
        except (AttributeError, ValueError, OSError):
            pass


# ---------------------------------------------------------------------------
# the compilation notice
# ---------------------------------------------------------------------------

# the modules whose index files tell: the element kernel's (every compiled run)
# and the interfaces' passes
_KERNELS = (("beam", "element.py"), ("interface", "kernels.py"))
_announced = False


class _PlainUnpickler(pickle.Unpickler):
    """Reads plain data only (the version string heading a numba index)."""

    def find_class(self, module: str, name: str) -> Any:
        raise pickle.UnpicklingError("not plain data")


def _numba_present() -> bool:
    try:
        return importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):
        return False


def _numba_version() -> str | None:
    module = sys.modules.get("numba")
    version = getattr(module, "__version__", None)
    if isinstance(version, str):
        return version
    try:
        return importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        return None


def _may_create(path: str) -> bool:
    """Whether the directory ``path`` exists writable or could be created."""
    probe = os.path.abspath(path)
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            return False
        probe = parent
    return os.path.isdir(probe) and os.access(probe, os.W_OK | os.X_OK)


def _cache_subpath(py_file: str) -> str:
    """numba's folder of a module's cache under a cache root."""
    folder = os.path.dirname(os.path.abspath(py_file))
    return "_".join([os.path.split(folder)[-1], hashlib.sha1(folder.encode()).hexdigest()])


def _user_cache_dir() -> str | None:
    """numba's user-wide cache folder (``AppDirs("numba").user_cache_dir``)."""
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA")
        return None if not base else os.path.join(os.path.normpath(base), "numba", "Cache")
    if sys.platform == "darwin":
        return os.path.join(os.path.expanduser("~/Library/Caches"), "numba")
    return os.path.join(os.getenv("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "numba")


def _cache_dir(py_file: str) -> str | None:
    """The folder where numba caches the functions of ``py_file``.

    In numba's order: ``NUMBA_CACHE_DIR`` (a subfolder named after the
    module's folder), the ``__pycache__`` next to the module, the user-wide
    cache folder; the first one that is (or can be made) writable.
    """
    root = os.environ.get("NUMBA_CACHE_DIR", "")
    candidates = [os.path.join(root, _cache_subpath(py_file))] if root else []
    candidates.append(os.path.join(os.path.dirname(py_file), "__pycache__"))
    user = _user_cache_dir()
    if user is not None:
        candidates.append(os.path.join(user, _cache_subpath(py_file)))
    for path in candidates:
        if _may_create(path):
            return path
    return None


def _jit_decorated(node: ast.AST) -> bool:
    """Whether a function definition is decorated by ``njit(...)``/``jit(...)``."""
    for deco in getattr(node, "decorator_list", ()):
        call = deco.func if isinstance(deco, ast.Call) else deco
        name = call.attr if isinstance(call, ast.Attribute) else getattr(call, "id", None)
        if name in ("njit", "jit"):
            if isinstance(deco, ast.Call) and any(
                    k.arg == "cache" and isinstance(k.value, ast.Constant) and not k.value.value
                    for k in deco.keywords):
                continue
            return True
    return False


def _index_names(py_file: str, source: bytes) -> list[str]:
    """The names of the index files numba writes for the kernels of a module.

    ``<module>.<function>-<first line>.py<major><minor><abiflags>.nbi``, the
    first line being that of the first decorator.
    """
    try:
        tree = ast.parse(source, filename=py_file)
    except (SyntaxError, ValueError):
        return []
    module = os.path.splitext(os.path.basename(py_file))[0]
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    return [f"{module}.{node.name}-{node.decorator_list[0].lineno}.{tag}.nbi"
            for node in tree.body
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and _jit_decorated(node)]


def _fresh(index: str, version: str | None, stamps: tuple[bytes, ...]) -> bool:
    """Whether a numba index file belongs to this numba and this source."""
    try:
        with open(index, "rb") as f:
            data = f.read()
    except OSError:
        return False
    buffer = io.BytesIO(data)
    try:
        written_by = _PlainUnpickler(buffer).load()
    except Exception:  # noqa: BLE001 - whatever cannot be read is no fresh index
        return False
    if not isinstance(written_by, str) or (version is not None and written_by != version):
        return False
    rest = data[buffer.tell():]
    return any(stamp in rest for stamp in stamps)


def _module_compiled(py_file: str, version: str | None) -> bool | None:
    """True (cached), False (not cached, or stale) or None (cannot tell)."""
    try:
        with open(py_file, "rb") as f:
            source = f.read()
        st = os.stat(py_file)
    except OSError:
        return None
    names = _index_names(py_file, source)
    folder = _cache_dir(py_file)
    if not names or folder is None:
        return None
    # the source stamp: the hash of the source (recent numba) or, in older ones, the
    # modification time (pickled as a float) and the size
    stamps = (hashlib.sha256(source).digest(), b"G" + struct.pack(">d", st.st_mtime))
    return any(_fresh(os.path.join(folder, name), version, stamps) for name in names)


def kernels_compiled(*, interfaces: bool = False) -> bool:
    """Whether numba's on-disk cache of the compiled kernels looks populated.

    Neither imports nor compiles the kernels: it looks, where numba would
    cache them (``NUMBA_CACHE_DIR``, else the ``__pycache__`` next to the
    modules, else numba's user-wide cache folder when that one is not
    writable), for an index file (``*.nbi``) of a kernel of
    :mod:`~skfem_reissner.beam.element` (used by every compiled run) written
    by the installed numba for the present source of the module. With
    ``interfaces=True``, the same is asked of
    :mod:`~skfem_reissner.interface.kernels`.

    It errs on the side of True ("nothing to announce") when it cannot tell:
    without numba, with ``NUMBA_DISABLE_JIT``, with other cache locators
    (``NUMBA_CACHE_LOCATOR_CLASSES``, a ``.numba_config.yaml``), in a frozen
    application or when no cache folder is usable.

    Parameters
    ----------
    interfaces
        Also require the kernels of the interfaces.

    Returns
    -------
    bool
        False when a run would compile the kernels.

    Examples
    --------
    >>> isinstance(kernels_compiled(), bool)
    True
    """
    if not _numba_present():
        return True
    if os.environ.get("NUMBA_DISABLE_JIT", "0").strip() not in ("", "0"):
        return True
    if os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") or os.path.isfile(".numba_config.yaml"):
        return True
    if getattr(sys, "frozen", False):
        return True
    here = os.path.dirname(os.path.abspath(__file__))
    version = _numba_version()
    for name in _KERNELS if interfaces else _KERNELS[:1]:
        if _module_compiled(os.path.join(here, *name), version) is False:
            return False
    return True


def _compiling() -> None:
    """The first kernel is compiling now (numba's compile event, see
    :mod:`~skfem_reissner._jit`): the notice on stderr unless
    :func:`announce_compilation` gave it already."""
    global _announced
    if not _announced:
        _announced = True
        sys.stderr.write(COMPILATION_NOTICE + "\n")
        sys.stderr.flush()


def announce_compilation(progress_or_stream: Progress | IO[str] | None = None, *,
                         interfaces: bool = False) -> bool:
    """Say, once, that the kernels are about to be compiled.

    Prints :data:`COMPILATION_NOTICE` (with :meth:`Progress.note` on a
    :class:`Progress`, else as a line on the stream, ``sys.stderr`` by
    default) if numba is importable and :func:`kernels_compiled` is false,
    and only the first time in a process.

    Parameters
    ----------
    progress_or_stream
        A :class:`Progress` or a text stream.
    interfaces
        The model has interfaces (see :func:`kernels_compiled`).

    Returns
    -------
    bool
        Whether the notice was printed.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> printed = announce_compilation(out)
    >>> out.getvalue() == (COMPILATION_NOTICE + "\\n" if printed else "")
    True
    """
    global _announced
    if _announced or not _numba_present() or kernels_compiled(interfaces=interfaces):
        return False
    _announced = True
    if isinstance(progress_or_stream, Progress):
        progress_or_stream.note(COMPILATION_NOTICE)
    else:
        stream = sys.stderr if progress_or_stream is None else progress_or_stream
        stream.write(COMPILATION_NOTICE + "\n")
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):
            pass
    return True
