"""Progress display: plain lines, live display, compilation notice."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from skfem_reissner import progress as pg
from skfem_reissner.progress import COMPILATION_NOTICE, Progress

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
ROOT = Path(pg.__file__).resolve().parent


def _plain_text(out: io.StringIO) -> str:
    """Output of a live display as it would read on screen, line by line."""
    text = ANSI.sub("", out.getvalue())
    return "\n".join(line.split("\r")[-1] for line in text.split("\n"))


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> _Clock:
    c = _Clock()
    monkeypatch.setattr(pg, "_now", c)
    return c


# ---------------------------------------------------------------------------
# plain lines
# ---------------------------------------------------------------------------


def test_plain_verbose_one_line_per_step(clock: _Clock) -> None:
    out = io.StringIO()
    steps = [(1, 0.125, 3), (2, 0.3125, 5), (3, -0.5, 2), (4, 2.0, 7)]
    with Progress(out, verbose=True, total=2.0, label="bending") as p:
        assert not p.interactive
        for k, (step, lf, its) in enumerate(steps):
            clock.t += 0.25 * (k + 1)
            p.step(step, lf, its)
    lines = out.getvalue().splitlines()
    assert len(lines) == len(steps)
    assert out.getvalue().endswith("\n")
    total = 0
    elapsed = 0.0
    for line, (k, (step, lf, its)) in zip(lines, enumerate(steps)):
        total += its
        elapsed += 0.25 * (k + 1)
        assert line == (f"bending: step {step}  load factor {lf:.6g} ({100 * lf / 2.0:.1f} %)  "
                        f"iterations {its} (total {total})  elapsed {elapsed:.1f} s")
    assert p.steps == 4 and p.iterations == 17


def test_plain_without_total_has_no_fraction() -> None:
    out = io.StringIO()
    p = Progress(out, label="")
    p.step(7, 0.4321, 4)
    assert out.getvalue().startswith("step 7  load factor 0.4321  iterations 4 (total 4)")
    assert "%" not in out.getvalue()


def test_plain_throttle(clock: _Clock) -> None:
    out = io.StringIO()
    with Progress(out) as p:
        for k in range(35):  # one step every 0.1 s during 3.4 s
            clock.t = 100.0 + k / 10
            p.step(k + 1, (k + 1) / 35, 2)
        # while running: the first step, then one a second
        written = [int(line.split()[2]) for line in out.getvalue().splitlines()]
        assert written == [1, 11, 21, 31]
    # the last step, held back, comes out at the end
    written = [int(line.split()[2]) for line in out.getvalue().splitlines()]
    assert written == [1, 11, 21, 31, 35]
    assert "load factor 1 " in out.getvalue().splitlines()[-1]


def test_plain_first_step_always_written(clock: _Clock) -> None:
    out = io.StringIO()
    p = Progress(out)
    clock.t += 0.01
    p.step(1, 0.1, 3)
    assert out.getvalue().count("\n") == 1
    p.step(2, 0.2, 3)  # too soon
    assert out.getvalue().count("\n") == 1
    p.close()
    assert out.getvalue().count("\n") == 2


def test_plain_notes_on_their_own_lines(clock: _Clock) -> None:
    out = io.StringIO()
    with Progress(out) as p:
        p.step(1, 0.1, 3)
        p.step(2, 0.2, 4)  # held back by the throttle ...
        p.note("halving the step")  # ... and written before the note, in order
        clock.t += 5.0
        p.step(3, 0.3, 5)
        p.note("stopped at step 3: no convergence")
    lines = out.getvalue().splitlines()
    assert len(lines) == 5
    assert lines[0].startswith("solving: step 1 ")
    assert lines[1].startswith("solving: step 2 ")
    assert lines[2] == "halving the step"
    assert lines[3].startswith("solving: step 3 ")
    assert lines[4] == "stopped at step 3: no convergence"


def test_not_a_terminal_means_plain() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert not Progress(io.StringIO()).interactive
    assert not Progress(Tty(), force_terminal=False).interactive
    assert Progress(Tty()).interactive
    assert Progress(io.StringIO(), force_terminal=True).interactive


def test_elapsed(clock: _Clock) -> None:
    p = Progress(io.StringIO())
    clock.t += 2.5
    assert p.elapsed == pytest.approx(2.5)
    with p:
        assert p.elapsed == 0.0  # entering restarts the clock
        clock.t += 1.0
        assert p.elapsed == pytest.approx(1.0)


def test_plain_writing(clock: _Clock) -> None:
    out = io.StringIO()
    p = Progress(out)
    for k in range(11):
        clock.t += 0.3
        p.writing(k, 10, "writing vtk")
    lines = out.getvalue().splitlines()
    done = [int(line.split()[2].split("/")[0]) for line in lines]
    # first, at most one a second, last
    assert done[0] == 0 and done[-1] == 10
    assert 3 <= len(lines) <= 5
    assert all(line.startswith("writing vtk: ") and line.split()[2].endswith("/10")
               for line in lines)

    out = io.StringIO()
    p = Progress(out, verbose=True)
    for k in range(4):
        p.writing(k, 3)
    assert [line.split("  ")[0] for line in out.getvalue().splitlines()] == [
        f"writing output: {k}/3" for k in range(4)]


def test_without_rich_lines_are_plain(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "rich.progress", None)
    out = io.StringIO()
    with Progress(out, force_terminal=True, verbose=True) as p:
        assert not p.interactive
        p.step(1, 0.5, 3)
    assert out.getvalue().startswith("solving: step 1  load factor 0.5  iterations 3")
    assert "\x1b" not in out.getvalue()


# ---------------------------------------------------------------------------
# live display
# ---------------------------------------------------------------------------


def test_forced_terminal_display() -> None:
    out = io.StringIO()
    with Progress(out, force_terminal=True, total=2.0) as p:
        assert p.interactive
        p.step(1, 0.5, 3)
        p.note("a [bold]note[/bold] taken literally")
        p.step(2, 1.0, 4)
        p.writing(1, 2)
        p.writing(2, 2)
    raw = ANSI.sub("", out.getvalue())
    assert raw.endswith("\n")
    screen = _plain_text(out).splitlines()
    assert "a [bold]note[/bold] taken literally" in screen
    last = [line for line in screen if line.startswith("solving")][-1]
    assert "step 2" in last and "load 1 (50.0 %)" in last and "iter. 4 (7 total)" in last
    assert any(line.startswith("writing output") and "2/2" in line for line in screen)
    # after the context: a fresh line, the display gone
    p.note("done")
    assert out.getvalue().endswith("done\n")
    assert ANSI.sub("", out.getvalue()).endswith("\ndone\n")


def test_terminal_display_as_callback_then_close() -> None:
    out = io.StringIO()
    p = Progress(out, force_terminal=True)
    for k in range(1, 4):
        p.step(k, 0.1 * k, 2)
    p.close()
    assert ANSI.sub("", out.getvalue()).endswith("\n")
    assert "step 3" in _plain_text(out)
    assert p.iterations == 6


@pytest.mark.parametrize("terminal", [True, False])
def test_exception_passes_through_cleanly(terminal: bool) -> None:
    out = io.StringIO()
    with pytest.raises(RuntimeError, match="diverged"), \
            Progress(out, force_terminal=terminal) as p:
        p.step(1, 0.1, 3)
        p.step(2, 0.2, 3)
        raise RuntimeError("diverged")
    text = ANSI.sub("", out.getvalue())
    assert text.endswith("\n")
    assert "step 2" in _plain_text(out)
    assert p._display is None


def test_display_on_stderr_restores_it() -> None:
    saved = sys.stderr
    with pytest.raises(KeyboardInterrupt), Progress(force_terminal=True) as p:
        assert p.stream is saved
        assert sys.stderr is not saved  # what is printed meanwhile goes above the bar
        p.step(1, 0.5, 2)
        raise KeyboardInterrupt
    assert sys.stderr is saved


# ---------------------------------------------------------------------------
# compilation notice
# ---------------------------------------------------------------------------

try:
    import numba
except ImportError:  # pragma: no cover - depends on the environment
    numba = None

needs_numba = pytest.mark.skipif(numba is None, reason="numba is not installed")


@pytest.fixture
def cache_env(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """An empty NUMBA_CACHE_DIR (also numba's own setting), nothing announced yet."""
    for name in ("NUMBA_DISABLE_JIT", "NUMBA_CACHE_LOCATOR_CLASSES"):
        monkeypatch.delenv(name, raising=False)
    root = tmp_path / "numba-cache"
    root.mkdir()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(root))
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(root))
    monkeypatch.setattr(pg, "_announced", False)
    return root


def _write_index(module, name: str, *, stamp: bytes | None = None,
                 version: str | None = None) -> Path:
    """Write, with numba's own cache classes, the index of a kernel."""
    from numba.core.caching import FunctionCache

    cache = FunctionCache(getattr(module, name).py_func)
    index = cache._cache_file
    if stamp is not None:
        index._source_stamp = stamp
    if version is not None:
        index._version = version
    index.save(("fake signature",), b"no code")
    return Path(index._index_path)


def _kernel_modules():
    from skfem_reissner.beam import element as element_kernels
    from skfem_reissner.interface import kernels as interface_kernels

    return element_kernels, interface_kernels


@needs_numba
def test_empty_cache_dir_is_not_compiled(cache_env: Path) -> None:
    assert not pg.kernels_compiled()
    assert not pg.kernels_compiled(interfaces=True)
    assert list(cache_env.iterdir()) == []  # looking creates nothing


@needs_numba
def test_fake_index_files_count_as_compiled(cache_env: Path) -> None:
    fast, interface = _kernel_modules()
    path = _write_index(fast, "_element")
    assert path.suffix == ".nbi" and path.is_relative_to(cache_env)
    # the name and place numba chose are those looked for
    assert str(path.parent) == pg._cache_dir(fast.__file__)
    assert path.name in pg._index_names(fast.__file__, Path(fast.__file__).read_bytes())
    assert pg.kernels_compiled()
    assert not pg.kernels_compiled(interfaces=True)
    _write_index(interface, "_pair_rows")
    assert pg.kernels_compiled(interfaces=True)


@needs_numba
def test_stale_index_files_do_not_count(cache_env: Path) -> None:
    fast, _ = _kernel_modules()
    _write_index(fast, "_element", stamp=b"\x01" * 32)  # another source
    _write_index(fast, "_element_loop", version="0.0.0")  # another numba
    assert len(list(cache_env.rglob("*.nbi"))) == 2
    assert not pg.kernels_compiled()


@needs_numba
def test_cache_dir_follows_numba(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from numba.core.caching import UserWideCacheLocator

    fast, _ = _kernel_modules()
    py_file = fast.__file__
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert pg._cache_dir(py_file) == os.path.join(os.path.dirname(py_file), "__pycache__")
    # __pycache__ not writable: numba's user-wide folder
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    intree = os.path.join(os.path.dirname(py_file), "__pycache__")
    may = pg._may_create
    monkeypatch.setattr(pg, "_may_create", lambda path: path != intree and may(path))
    expected = UserWideCacheLocator(fast._element.py_func, py_file).get_cache_path()
    assert pg._cache_dir(py_file) == expected
    # a NUMBA_CACHE_DIR that cannot be created is passed over
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker / "cache"))
    assert pg._cache_dir(py_file) == expected


@needs_numba
def test_unsure_means_compiled(cache_env: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert not pg.kernels_compiled()
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    assert pg.kernels_compiled()
    monkeypatch.delenv("NUMBA_DISABLE_JIT")
    monkeypatch.setattr(pg, "_cache_dir", lambda py_file: None)
    assert pg.kernels_compiled()
    monkeypatch.setattr(pg, "_numba_present", lambda: False)
    assert pg.kernels_compiled()


@needs_numba
def test_announce_compilation_once(cache_env: Path) -> None:
    out = io.StringIO()
    assert pg.announce_compilation(out)
    assert out.getvalue() == COMPILATION_NOTICE + "\n"
    assert not pg.announce_compilation(out)  # once
    assert out.getvalue() == COMPILATION_NOTICE + "\n"


@needs_numba
def test_announce_compilation_on_a_progress(cache_env: Path, clock: _Clock) -> None:
    out = io.StringIO()
    with Progress(out) as p:
        p.step(1, 0.1, 2)
        p.step(2, 0.2, 2)  # held back
        assert pg.announce_compilation(p)
    assert out.getvalue().splitlines()[2] == COMPILATION_NOTICE
    assert len(out.getvalue().splitlines()) == 3


@needs_numba
def test_announce_nothing_when_compiled(cache_env: Path,
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    fast, _ = _kernel_modules()
    _write_index(fast, "_element")
    out = io.StringIO()
    assert not pg.announce_compilation(out)
    monkeypatch.setattr(pg, "_numba_present", lambda: False)
    monkeypatch.setattr(pg, "kernels_compiled", lambda **kw: False)
    assert not pg.announce_compilation(out)
    assert out.getvalue() == ""


@needs_numba
def test_real_tree_after_compiling(monkeypatch: pytest.MonkeyPatch) -> None:
    fast, _ = _kernel_modules()
    if os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"):
        pytest.skip("jit disabled")
    # numba's setting is the one of the import; look where it caches
    monkeypatch.setenv("NUMBA_CACHE_DIR", numba.config.CACHE_DIR)
    if not numba.config.CACHE_DIR:
        monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert fast._dot((1.0, 2.0, 3.0), (4.0, 5.0, 6.0)) == 32.0  # compiled or loaded, cached
    assert Path(fast._dot._cache._cache_path, fast._dot._cache._cache_file._index_name).exists()
    assert pg.kernels_compiled()


def test_detection_imports_nothing(tmp_path: Path) -> None:
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('progress', {str(ROOT / 'progress.py')!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "m.kernels_compiled(); m.kernels_compiled(interfaces=True)\n"
        "print(sorted(n for n in sys.modules if 'numba' in n or 'kernels' in n or 'rich' in n))\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, cwd=ROOT.parent, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"
