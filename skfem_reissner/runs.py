"""Runs that lose nothing: streamed output, interruption, checkpoints and resume.

A *run* is a model, the solver that follows it and the outputs it writes
into one folder. :func:`execute` solves it with a :class:`RunWriter`
watching every step (a :class:`~skfem_reissner.StepObserver`):

* **Streamed output.** After every converged step the rows of every
  recorder (one CSV per recorder, see :mod:`skfem_reissner.post.recorders`) are
  appended and flushed, the step's ``.vtu`` files are written (if the step
  is selected) and the ``.pvd`` collections rewritten atomically. An
  interruption at any moment leaves CSV files and a ParaView series that
  hold every converged step up to it.
* **Checkpoints.** Every ``checkpoint_every`` steps, and when the run is
  stopped, the solver state is saved in ``<folder>/checkpoint/`` (the
  steps in an append-only log, the loop state with the histories of the
  interface laws in one file replaced atomically). ``execute(...,
  resume=True)`` continues from the last checkpoint and ends with the same
  result as a run that was never interrupted. A run that ends (converged
  or not) removes its checkpoint.
* **Interruption.** Under :func:`stop_on_signals` the first SIGINT
  (Ctrl-C) or SIGTERM stops the run after the current step (checkpoint
  written, outputs complete); a second one abandons the step at once.
* **Write errors** (a full disk, a folder that went away) raise
  :class:`OutputError` naming the file; what was written before stays
  readable (every ``.vtu`` and ``.pvd`` is written to a temporary file and
  renamed).
* **No stale files.** The files a run writes are listed in
  ``<folder>/.skfem-reissner-files``; a new run into the same folder first
  removes the files the previous one listed (and nothing else).

Exit codes used by the command line: :data:`EXIT_OK` 0, :data:`EXIT_FAILED`
1 (no convergence, a write error), :data:`EXIT_INPUT` 2 (bad input),
:data:`EXIT_SIGINT` 130 and :data:`EXIT_SIGTERM` 143.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import pickle
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .model import Model
from .solvers.newton import Checkpoint, StepObserver
from .solvers.result import Result

__all__ = [
    "EXIT_FAILED",
    "EXIT_INPUT",
    "EXIT_OK",
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "OutputError",
    "RunOutcome",
    "RunSpec",
    "RunWriter",
    "StopRequest",
    "check_folder",
    "execute",
    "load_checkpoint",
    "read_csv",
    "stop_on_signals",
]

log = logging.getLogger(__name__)

EXIT_OK, EXIT_FAILED, EXIT_INPUT = 0, 1, 2
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM

#: Name of the list of files a run wrote, inside its folder.
MANIFEST = ".skfem-reissner-files"
_CHECKPOINT_DIR = "checkpoint"
_FORMAT = 1


class OutputError(RuntimeError):
    """An output file or folder that cannot be written; the message names it."""

    def __init__(self, path: str | Path, reason: str) -> None:
        super().__init__(f"cannot write {path}: {reason}")
        self.path = Path(path)
        self.reason = reason


def _reason(err: BaseException) -> str:
    return err.strerror or str(err) if isinstance(err, OSError) else str(err)


def check_folder(folder: str | Path, create: bool = True) -> Path:
    """Make sure an output folder exists and is writable (before solving).

    Returns the folder; raises :class:`OutputError` naming the path that
    stands in the way (a regular file, a folder without write permission).
    With ``create=False`` nothing is created: a missing folder passes if
    its nearest existing parent is a writable folder.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     (Path(tmp) / "file").write_text("x")
    ...     check_folder(Path(tmp) / "new" / "out").is_dir()
    ...     try:
    ...         check_folder(Path(tmp) / "file" / "out")
    ...     except OutputError as err:
    ...         print("refused:", err.reason.replace(tmp, "TMP"))
    1
    True
    refused: TMP/file is a regular file
    """
    folder = Path(folder)
    for parent in (folder, *folder.parents):
        if parent.exists() and not parent.is_dir():
            raise OutputError(folder, f"{parent} is a regular file" if parent != folder
                              else "a regular file is in the way") from None
    if not create and not folder.exists():
        parent = next(p for p in folder.parents if p.exists())
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputError(folder, f"{parent} is not writable")
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(folder, _reason(err)) from None
    probe = folder / f".write-test-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise OutputError(folder, f"not writable ({_reason(err)})") from None
    return folder


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write a file through a temporary file in the same folder and a rename."""
    from .post.vtk import _atomic_write

    try:
        _atomic_write(Path(path), [data])
    except OSError as err:
        raise OutputError(path, _reason(err)) from None


class StopRequest:
    """A flag raised by a signal (or by hand): stop the run after the current step.

    Attributes
    ----------
    signum : int or None
        The signal that raised it (None while not raised, 0 when raised by hand).
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self.on_first: Callable[[int], None] | None = None

    def __bool__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int = 0) -> None:
        """Raise the flag."""
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """130 after SIGINT, 143 after SIGTERM (1 when raised by hand)."""
        if self.signum in (signal.SIGINT, signal.SIGTERM):
            return 128 + int(self.signum)
        return EXIT_FAILED

    @property
    def name(self) -> str:
        if self.signum is None or self.signum == 0:
            return "a stop request"
        return signal.Signals(self.signum).name


@contextmanager
def stop_on_signals(request: StopRequest | None = None) -> Iterator[StopRequest]:
    """SIGINT and SIGTERM raise a :class:`StopRequest` instead of killing the run.

    The first signal raises the flag (the run stops after its current step);
    a second one raises :class:`KeyboardInterrupt` at once (the current step
    is abandoned; the outputs of the steps before it are complete). The
    previous handlers are put back on exit. Outside the main thread this
    does nothing but yield the flag.

    Examples
    --------
    >>> import os, signal
    >>> with stop_on_signals() as stop:
    ...     os.kill(os.getpid(), signal.SIGTERM)
    ...     bool(stop), stop.name, stop.exit_code
    (True, 'SIGTERM', 143)
    """
    request = request if request is not None else StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield request
        return

    def handler(signum, frame):
        if request:
            raise KeyboardInterrupt
        request.set(signum)
        if request.on_first is not None:
            request.on_first(signum)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield request
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@dataclass
class RunSpec:
    """What a run solves and writes.

    Attributes
    ----------
    name : str
        The run's name (messages, the prefix of the ``.vtu`` files).
    model : Model
    method : {"newton", "arc-length"}
    options : dict
        Keyword arguments of :func:`~skfem_reissner.solve` or
        :func:`~skfem_reissner.solve_path` (e.g. ``steps``, ``monitor``).
    folder : Path
    recorders : list
        :class:`~skfem_reissner.post.recorders.Recorder` objects, each streamed
        to ``<folder>/<name>.csv``.
    vtk : bool
        Write ``.vtu`` files and ``.pvd`` series into ``<folder>/vtk``.
    vtk_every : int
        Write every ``vtk_every``-th step (and the last).
    vtk_steps : "all", "last" or tuple of int
        Steps to write (overrides ``vtk_every`` unless ``"all"``).
    deformed : bool
        ``.vtu`` points at the deformed geometry (default: the reference
        geometry with a ``displacement`` array, for *Warp By Vector*).
    vtk_options : dict
        More keywords of :class:`~skfem_reissner.post.vtk.VtkSeries`.
    field_data : callable, optional
        ``field_data(result, step) -> dict`` of extra scalars for each
        ``.vtu`` (the step and load factor are always written).
    checkpoint_every : int
        Steps between checkpoints.
    identity : str
        A text that identifies the run's input (a resumed run must match).
    finish : callable, optional
        ``finish(result, folder) -> dict[str, Path]``: files written once at
        the end (also after an interruption), e.g. plots.
    error_estimate : bool
        At the end, estimate the discretisation error of the last step
        (:attr:`~skfem_reissner.Result.error_estimate`, one more solve on
        coarsened meshes) and write it to ``error_estimate.csv``
        (:func:`~skfem_reissner.post.recorders.error_estimate_rows`) and, as the
        cell data ``error_indicator``, to the last step's ``.vtu`` files.
    """

    name: str
    model: Model
    method: str
    options: dict
    folder: Path
    recorders: list = field(default_factory=list)
    vtk: bool = True
    vtk_every: int = 1
    vtk_steps: Any = "all"
    deformed: bool = False
    vtk_options: dict = field(default_factory=dict)
    field_data: Callable[[Result, int], dict] | None = None
    checkpoint_every: int = 10
    identity: str = ""
    finish: Callable[[Result, Path], dict] | None = None
    error_estimate: bool = True


@dataclass
class RunOutcome:
    """What :func:`execute` returns.

    Attributes
    ----------
    result : Result
    files : dict
        Name -> path of the outputs.
    folder : Path
    stopped : bool
        Stopped by a :class:`StopRequest` (a checkpoint is kept: resume it).
    exit_code : int
        0 converged, 1 not converged, 130 / 143 stopped by SIGINT / SIGTERM.
    resumed_from : int or None
        The step the run was resumed after.
    """

    result: Result
    files: dict
    folder: Path
    stopped: bool
    exit_code: int
    resumed_from: int | None = None


class RunWriter(StepObserver):
    """Streams a run's outputs step by step and keeps its checkpoints.

    Parameters
    ----------
    spec : RunSpec
    stop : StopRequest, optional
        When raised, :meth:`completed` stops the run.
    progress : object, optional
        With ``note(text)`` (and optionally ``writing(done, total)``).
    """

    def __init__(self, spec: RunSpec, stop: StopRequest | None = None,
                 progress: Any = None) -> None:
        self.spec = spec
        self.folder = Path(spec.folder)
        self.stop = stop if stop is not None else StopRequest()
        self.progress = progress
        self._tables: list[tuple[Any, Path, Any, Any]] = []
        self._series = None
        self._written_vtk: set[int] = set()
        self._manifest: set[str] = set()
        self._log = None
        self._last_checkpoint = -1
        self.files: dict[str, Path] = {}

    # -- files ---------------------------------------------------------------
    @property
    def checkpoint_dir(self) -> Path:
        return self.folder / _CHECKPOINT_DIR

    def _note_file(self, path: Path) -> None:
        rel = os.path.relpath(path, self.folder)
        if rel in self._manifest:
            return
        self._manifest.add(rel)
        target = self.folder / MANIFEST
        try:
            with open(target, "a", encoding="utf-8") as fh:
                fh.write(rel + "\n")
        except OSError as err:
            raise OutputError(target, _reason(err)) from None

    def _remove_stale(self) -> None:
        """Remove the files the previous run into this folder listed."""
        target = self.folder / MANIFEST
        if target.exists():
            root = self.folder.resolve()
            for line in target.read_text(encoding="utf-8").splitlines():
                p = (self.folder / line).resolve()
                if line and root in p.parents and p.is_file():
                    p.unlink()
            target.unlink()
        cdir = self.checkpoint_dir
        if cdir.is_dir():
            for p in cdir.iterdir():
                if p.is_file():
                    p.unlink()

    def _open_tables(self, result: Result | None, nsteps: int) -> None:
        for rec in self.spec.recorders:
            path = self.folder / f"{rec.name}.csv"
            try:
                fh = open(path, "w", newline="", encoding="utf-8")  # noqa: SIM115 (kept open)
                wr = csv.writer(fh)
                wr.writerow(rec.header())
                for step in range(nsteps):
                    wr.writerow(rec.row(result, step))
                fh.flush()
            except OSError as err:
                raise OutputError(path, _reason(err)) from None
            self._tables.append((rec, path, fh, wr))
            self._note_file(path)
            self.files[rec.name] = path

    def _vtk_selected(self, step: int) -> bool:
        sel = self.spec.vtk_steps
        if isinstance(sel, str):
            if sel == "last":
                return False
            return step % max(int(self.spec.vtk_every), 1) == 0
        return step in set(sel)

    def _write_vtk(self, result: Result, step: int) -> None:
        if self._series is None or step in self._written_vtk:
            return
        data = {} if self.spec.field_data is None else dict(self.spec.field_data(result, step))
        try:
            written = self._series.write_step(result, step, field_data=data)
        except OSError as err:
            raise OutputError(err.filename or self.folder / "vtk", _reason(err)) from None
        self._written_vtk.add(step)
        for p in (*written, *self._series.files):
            self._note_file(Path(p))

    def _append_log(self, result: Result, step: int) -> None:
        try:
            pickle.dump(result.step_record(step), self._log, protocol=pickle.HIGHEST_PROTOCOL)
            self._log.flush()
        except OSError as err:
            raise OutputError(self.checkpoint_dir / "steps.pkl", _reason(err)) from None

    # -- lifecycle -----------------------------------------------------------
    def begin(self, resume: Checkpoint | None = None) -> None:
        """Prepare the folder: a fresh run removes the previous run's files;
        a resumed one rewrites its outputs up to the checkpoint."""
        check_folder(self.folder)
        if resume is None:
            self._remove_stale()
        else:
            target = self.folder / MANIFEST
            if target.exists():
                self._manifest = set(target.read_text(encoding="utf-8").splitlines())
        self.checkpoint_dir.mkdir(exist_ok=True)
        nsteps = 0 if resume is None else resume.nsteps
        result = None
        if resume is not None:
            result = Result(self.spec.model)
            for rec in resume.records:
                result.append_record(rec)
        self._open_tables(result, nsteps)
        logpath = self.checkpoint_dir / "steps.pkl"
        try:
            self._log = open(logpath, "wb")  # noqa: SIM115 (kept open)
            if resume is not None:
                for rec in resume.records:
                    pickle.dump(rec, self._log, protocol=pickle.HIGHEST_PROTOCOL)
                self._log.flush()
        except OSError as err:
            raise OutputError(logpath, _reason(err)) from None
        if self.spec.vtk:
            from .post.vtk import VtkSeries

            vfolder = self.folder / "vtk"
            check_folder(vfolder)
            self._series = VtkSeries(self.spec.model, vfolder, prefix=self.spec.name,
                                     deformed=self.spec.deformed, **self.spec.vtk_options)
            self.files["vtk"] = vfolder
            if result is not None:
                for step in range(nsteps):
                    if self._vtk_selected(step):
                        self._write_vtk(result, step)

    def stored(self, result: Result, step: int) -> None:
        """Append the step's CSV rows, log it for resuming, write its VTK files."""
        for rec, path, fh, wr in self._tables:
            try:
                wr.writerow(rec.row(result, step))
                fh.flush()
            except OSError as err:
                raise OutputError(path, _reason(err)) from None
        self._append_log(result, step)
        if self._vtk_selected(step):
            self._write_vtk(result, step)

    def save_checkpoint(self, cp: Checkpoint) -> Path:
        """Write a checkpoint (without its step records: they are in the log)."""
        path = self.checkpoint_dir / "checkpoint.pkl"
        payload = {"format": _FORMAT, "identity": self.spec.identity,
                   "checkpoint": cp.without_records()}
        _atomic_write_bytes(path, pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))
        self._last_checkpoint = cp.nsteps
        return path

    def completed(self, result: Result, checkpoint) -> bool:
        """Checkpoint every ``checkpoint_every`` steps and when stopping."""
        n = len(result.states)
        if self.stop or (n - 1) % max(int(self.spec.checkpoint_every), 1) == 0:
            self.save_checkpoint(checkpoint())
        return bool(self.stop)

    def finish(self, result: Result, keep_checkpoint: bool) -> dict[str, Path]:
        """Write the last step's VTK files and the end-of-run files; close."""
        for _, path, fh, _ in self._tables:
            try:
                fh.close()
            except OSError as err:
                raise OutputError(path, _reason(err)) from None
        self._tables = []
        if self._log is not None:
            self._log.close()
            self._log = None
        if self.spec.error_estimate and len(result.states) > 1:
            self._write_error_estimate(result)
        if self._series is not None and len(result.states):
            self._write_vtk(result, len(result.states) - 1)
        if self.spec.finish is not None:
            for name, path in self.spec.finish(result, self.folder).items():
                self._note_file(Path(path))
                self.files[name] = Path(path)
        if not keep_checkpoint:
            for p in self.checkpoint_dir.glob("*"):
                p.unlink()
            try:
                self.checkpoint_dir.rmdir()
            except OSError:
                pass
        return self.files


    def _write_error_estimate(self, result: Result) -> None:
        """``error_estimate.csv`` of the last step (its VTK file then has the indicator)."""
        from .post.recorders import error_estimate_rows

        header, rows = error_estimate_rows(result)
        est = result.error_estimate
        if not est.available:
            log.warning("error estimate not available: %s", est.reason)
        elif not est.reliable:
            log.warning("%s", est)
        path = self.folder / "error_estimate.csv"
        buf = io.StringIO()
        wr = csv.writer(buf)
        wr.writerow(header)
        wr.writerows(rows)
        _atomic_write_bytes(path, buf.getvalue().encode())
        self._note_file(path)
        self.files["error_estimate"] = path


def load_checkpoint(spec: RunSpec) -> Checkpoint:
    """The last checkpoint of a run's folder with its step records.

    Raises
    ------
    FileNotFoundError
        If the folder holds no checkpoint.
    ValueError
        If the checkpoint is of another input (``spec.identity``) or
        incomplete.
    """
    cdir = Path(spec.folder) / _CHECKPOINT_DIR
    path = cdir / "checkpoint.pkl"
    if not path.is_file():
        raise FileNotFoundError(
            f"no checkpoint to resume in {cdir} (a run that ended removes its checkpoint; "
            f"run without --resume)")
    with open(path, "rb") as fh:
        payload = pickle.load(fh)
    if payload.get("format") != _FORMAT:
        raise ValueError(f"{path}: checkpoint of another format ({payload.get('format')})")
    if payload["identity"] != spec.identity:
        raise ValueError(
            f"{path}: the checkpoint is of another input (the scene or its overrides "
            f"changed since it was written); run without --resume")
    cp: Checkpoint = payload["checkpoint"]
    records = []
    with open(cdir / "steps.pkl", "rb") as fh:
        while len(records) < cp.nsteps:
            try:
                records.append(pickle.load(fh))
            except EOFError:
                break
    if len(records) < cp.nsteps:
        raise ValueError(f"{cdir / 'steps.pkl'}: holds {len(records)} steps, the checkpoint "
                         f"needs {cp.nsteps}")
    cp.records = records
    return cp


def execute(spec: RunSpec, *, resume: bool | Checkpoint = False,
            stop: StopRequest | None = None, progress: Any = None) -> RunOutcome:
    """Solve a run, streaming its outputs; optionally resume its last checkpoint.

    Parameters
    ----------
    spec : RunSpec
    resume : bool or Checkpoint
        Continue from ``<folder>/checkpoint`` (the same input is required),
        or from a checkpoint loaded by :func:`load_checkpoint`.
    stop : StopRequest, optional
        A flag (e.g. from :func:`stop_on_signals`): when raised the run stops
        after the current step, keeps a checkpoint and returns.
    progress : object, optional
        A progress display: ``step(step, load_factor, iterations)`` is
        passed to the solver; ``note(text)`` is used for messages.

    Returns
    -------
    RunOutcome

    Raises
    ------
    OutputError
        If the folder or a file cannot be written (before solving, or
        during the run: the outputs up to the failing step stay readable).

    Examples
    --------
    >>> import tempfile, skfem_reissner as sr
    >>> from skfem_reissner.post.recorders import StepsRecorder
    >>> beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], 4), sr.Section(1, 1, 1, 1, 1, 1))
    >>> model = sr.Model([beam]); model.clamp(beam, "start")
    >>> model.force(beam, "end", [0, 0.5, 0])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     spec = RunSpec("cantilever", model, "newton", {"steps": 3}, tmp,
    ...                    recorders=[StepsRecorder(model)], vtk=False)
    ...     out = execute(spec)
    ...     rows = out.files["steps"].read_text().splitlines()
    >>> out.exit_code, len(rows)
    (0, 5)
    """
    from .solvers.newton import solve
    from .solvers.path import solve_path

    stop = stop if stop is not None else StopRequest()
    spec.folder = Path(spec.folder)
    check_folder(spec.folder)
    if isinstance(resume, Checkpoint):
        cp = resume
    else:
        cp = load_checkpoint(spec) if resume else None
    writer = RunWriter(spec, stop, progress)
    writer.begin(cp)
    opts = dict(spec.options)
    if progress is not None and hasattr(progress, "step"):
        opts["progress"] = progress.step
    solver = solve if spec.method == "newton" else solve_path
    keep = True
    result = None
    try:
        result = solver(spec.model, observer=writer, resume=cp, **opts)
        keep = bool(result.stopped)
    finally:
        if result is not None:
            files = writer.finish(result, keep_checkpoint=keep)
        else:  # abandoned or failed mid-step: close what is open, keep the checkpoint
            for _, _, fh, _ in writer._tables:
                fh.close()
            if writer._log is not None:
                writer._log.close()
    if result.stopped:
        code = stop.exit_code
    else:
        code = EXIT_OK if result.converged else EXIT_FAILED
    return RunOutcome(result, files, spec.folder, bool(result.stopped), code,
                      None if cp is None else cp.nsteps - 1)


def read_csv(path: str | Path) -> tuple[list[str], list[list[float]]]:
    """Header and rows (as floats) of a CSV written by a run.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     p = Path(tmp) / "t.csv"; _ = p.write_text("step,x\\n0,1.5\\n1,2\\n")
    ...     read_csv(p)
    (['step', 'x'], [[0.0, 1.5], [1.0, 2.0]])
    """
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def scene_spec(scene: Any) -> RunSpec:
    """The run of a checked scene (:func:`skfem_reissner.scene.load_scene`).

    Recorders: ``steps.csv``, the scene's ``[[recorders]]`` and its curve
    (``curve.csv`` and, at the end, ``curve.png`` where matplotlib is
    installed). VTK files in ``<folder>/vtk`` named after the scene file.
    A scene with ``[solver] tol`` is refined first
    (:func:`skfem_reissner.scene.refined_scene`): the run streams the solve
    on the refined meshes.
    """
    from .scene import refined_scene

    scene = refined_scene(scene)
    recorders = list(scene.recorders)
    curve = scene.curve
    if curve is not None:
        recorders.append(curve)
    refinement = getattr(scene, "refinement", None)

    def finish(result: Result, folder: Path) -> dict[str, Path]:
        if refinement is not None:
            result.refinement = refinement
        if curve is None:
            return {}
        return _curve_png(curve, result, folder / f"{curve.name}.png",
                          f"{scene.path.stem}: {curve.name}")
    options = dict(scene.solver_options)
    if curve is not None and scene.method == "arc-length":
        options["monitor"] = curve.monitor  # the curve's peaks located between path points
    return RunSpec(
        name=scene.path.stem, model=scene.model, method=scene.method,
        options=options, folder=Path(scene.folder), recorders=recorders,
        vtk=scene.vtk, vtk_every=scene.vtk_every, vtk_steps=scene.vtk_steps,
        deformed=scene.deformed, checkpoint_every=scene.checkpoint_every,
        identity=scene.text, finish=finish)


def _curve_png(curve: Any, result: Result, path: Path, title: str) -> dict[str, Path]:
    """The curve of a recorder as a PNG (nothing without matplotlib)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        log.warning("no %s (matplotlib is an optional extra)", path.name)
        return {}
    from .post.recorders import plot_curve

    rows = [curve.values(result, s) for s in range(len(result.states))]
    cols = curve.columns()
    disp = [r[cols.index("displacement")] for r in rows]
    force = [r[cols.index("force")] for r in rows]
    try:
        return {"plot": plot_curve(disp, force, path, title)}
    except OSError as err:
        raise OutputError(path, _reason(err)) from None
