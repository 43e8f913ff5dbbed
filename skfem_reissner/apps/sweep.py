"""Parameter studies of a scene on ``dask.distributed``.

:func:`sweep` evaluates a scene (:func:`skfem_reissner.apps.study.evaluate`)
for every parameter set of a study and gathers the rows into one table:

* the parameter sets are a full grid (``{path: [values]}``), an explicit
  list of dicts, or a Latin hypercube sample (:func:`latin_hypercube`);
* the runs go to a ``dask.distributed`` cluster: a ``LocalCluster`` that
  :func:`sweep` starts and closes (one process per core, one thread per
  process, one numba/BLAS thread per process), a client you give, or the
  scheduler of a running cluster (``scheduler="tcp://host:port"``);
* a run that fails is a row (``status = "failed"`` and its message); a
  worker process that dies is replaced by its nanny and its runs are
  rescheduled, each up to ``retries`` more times, then it is a failed row;
* with ``output``: ``results.csv`` grows by one flushed line as each run
  completes (an ``id`` column gives its place in the parameter list),
  ``results.parquet`` (where pyarrow is installed) and ``summary.png``
  (where matplotlib is) are written at the end; a rerun into the same
  folder skips the rows that ``results.csv`` already holds.

See ``docs/sweeps.md``. The command line (``skfem-reissner sweep``) is
:func:`add_sweep_arguments` and :func:`sweep_main`.
"""

from __future__ import annotations

import argparse
import csv
import io
import itertools
import json
import logging
import math
import os
import re
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._modules import make_callable
from .study import CURVE_COLUMNS, STATUS_COLUMNS, _plain, evaluate_on_one_thread

__all__ = [
    "add_sweep_arguments",
    "grid",
    "latin_hypercube",
    "local_cluster",
    "parameter_sets",
    "parse_vary",
    "read_results",
    "sweep",
    "sweep_main",
]

log = logging.getLogger(__name__)

#: Environment of the worker processes of the cluster that :func:`sweep` starts.
#: (numba's threads are limited per run, :func:`~skfem_reissner.apps.study.evaluate_on_one_thread`:
#: a NUMBA_NUM_THREADS set here would reach numba's configuration in this process too)
#: The environment of the worker processes: one thread each, and no compile
#: helper (skfem_reissner/_precompile.py: the workers, one per core, use every
#: core already).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "SKFEM_REISSNER_PRECOMPILE": "0"}
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
SUMMARY_PNG = "summary.png"


# -- parameter sets ----------------------------------------------------------

def grid(vary: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every combination of the values (the last path varies fastest).

    Examples
    --------
    >>> grid({"a": [1, 2], "b": ["x", "y"]})
    [{'a': 1, 'b': 'x'}, {'a': 1, 'b': 'y'}, {'a': 2, 'b': 'x'}, {'a': 2, 'b': 'y'}]
    """
    keys = list(vary)
    values = []
    for k in keys:
        v = vary[k]
        if isinstance(v, (str, bytes)) or not isinstance(v, (Sequence, np.ndarray)):
            raise TypeError(f"vary: {k}: give a list of values, got {v!r}")
        values.append([_plain(x) for x in v])
    return [dict(zip(keys, combo)) for combo in itertools.product(*values)]


def latin_hypercube(ranges: Mapping[str, Sequence[Any]], n: int,
                    seed: int | None = None) -> list[dict[str, float]]:
    """``n`` parameter sets of a Latin hypercube sample.

    Each range ``(lo, hi)`` (uniform) or ``(lo, hi, "log")`` (uniform in the
    logarithm, ``0 < lo``) is cut into ``n`` strata of equal width (in the
    logarithm for ``"log"``); every stratum of every parameter holds exactly
    one of the ``n`` sets, at a random place within it. The same ``seed``
    gives the same sets.

    Parameters
    ----------
    ranges : mapping of str to tuple
        Dotted scene path to ``(lo, hi)`` or ``(lo, hi, "log")`` (or ``"lin"``).
    n : int
        Number of sets, at least 1.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`.

    Returns
    -------
    list of dict

    Examples
    --------
    >>> sets = latin_hypercube({"a": (0.0, 1.0), "b": (1e3, 1e5, "log")}, 4, seed=1)
    >>> len(sets), sorted(int(s["a"] * 4) for s in sets)
    (4, [0, 1, 2, 3])
    >>> sorted(int(math.log10(s["b"] / 1e3) * 2) for s in sets)
    [0, 1, 2, 3]
    >>> sets == latin_hypercube({"a": (0.0, 1.0), "b": (1e3, 1e5, "log")}, 4, seed=1)
    True
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"latin_hypercube: n must be an integer >= 1, got {n!r}")
    n = int(n)
    rng = np.random.default_rng(seed)
    columns: dict[str, np.ndarray] = {}
    for key, spec in ranges.items():
        lo, hi, scale = _range(key, spec)
        u = (rng.permutation(n) + rng.random(n)) / n
        if scale == "log":
            columns[key] = np.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        else:
            columns[key] = lo + u * (hi - lo)
    return [{k: float(v[i]) for k, v in columns.items()} for i in range(n)]


def _range(key: str, spec: Any) -> tuple[float, float, str]:
    if isinstance(spec, (str, bytes)) or not isinstance(spec, Sequence) \
            or len(spec) not in (2, 3):
        raise ValueError(f"{key}: a range is (lo, hi) or (lo, hi, 'log'), got {spec!r}")
    scale = spec[2] if len(spec) == 3 else "lin"
    if scale not in ("lin", "log"):
        raise ValueError(f"{key}: the scale of a range is 'lin' or 'log', got {scale!r}")
    try:
        lo, hi = float(spec[0]), float(spec[1])
    except (TypeError, ValueError):
        raise ValueError(f"{key}: a range needs two numbers, got {spec!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
        raise ValueError(f"{key}: a range needs finite lo < hi, got {spec!r}")
    if scale == "log" and lo <= 0:
        raise ValueError(f"{key}: a log range needs 0 < lo, got {spec!r}")
    return lo, hi, scale


def parameter_sets(vary: Any) -> list[dict[str, Any]]:
    """The parameter sets of a study: a grid mapping or a list of dicts.

    Examples
    --------
    >>> parameter_sets({"a": [1, 2]})
    [{'a': 1}, {'a': 2}]
    >>> parameter_sets([{"a": 1, "b": 2.5}])
    [{'a': 1, 'b': 2.5}]
    """
    if isinstance(vary, Mapping):
        return grid(vary)
    if isinstance(vary, (str, bytes)) or not isinstance(vary, Sequence):
        raise TypeError("vary: give {path: [values]} (a grid) or a list of parameter dicts, "
                         f"got {type(vary).__name__}")
    sets = []
    for i, p in enumerate(vary):
        if not isinstance(p, Mapping):
            raise TypeError(f"vary[{i}]: a parameter set is a dict, got {p!r}")
        sets.append({str(k): _plain(v) for k, v in p.items()})
    return sets


# -- the results file --------------------------------------------------------

def _cell(value: Any) -> str:
    """A value as a CSV cell (read back by :func:`_parse_cell`)."""
    value = _plain(value)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return str(value)


_INT = re.compile(r"^[+-]?\d+$")


def _parse_cell(text: str) -> Any:
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    if _INT.match(text):
        return int(text)
    try:
        return float(text)
    except ValueError:
        pass
    if text[:1] in "[{":
        try:
            return json.loads(text)
        except ValueError:
            pass
    return text


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.csv`` (numbers, booleans and lists parsed; empty is None).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     p = Path(tmp) / "results.csv"
    ...     _ = p.write_text('id,a,status,peak_force\\n1,2.5,converged,\\n0,"[1, 2]",failed,3\\n')
    ...     read_results(p)
    [{'id': 1, 'a': 2.5, 'status': 'converged', 'peak_force': None}, \
{'id': 0, 'a': [1, 2], 'status': 'failed', 'peak_force': 3}]
    """
    with open(path, newline="", encoding="utf-8") as fh:
        return [{k: _parse_cell(v or "") for k, v in r.items()} for r in csv.DictReader(fh)]


class _ResultsFile:
    """``results.csv``: one flushed line per completed row; the header grows when needed."""

    def __init__(self, path: Path, columns: list[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows: list[dict[str, str]] = []

    def start(self, kept: list[dict[str, str]]) -> None:
        """Begin the file with the rows of an earlier run that are kept."""
        for r in kept:
            for k in r:
                if k not in self.columns:
                    self.columns.append(k)
        self.rows = [dict(r) for r in kept]
        self._rewrite()

    def _rewrite(self, order: list[dict[str, str]] | None = None) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, self.columns, restval="")
            w.writeheader()
            w.writerows(order if order is not None else self.rows)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)

    def add(self, row: dict[str, Any]) -> None:
        cells = {k: _cell(v) for k, v in row.items()}
        self.rows.append(cells)
        if any(k not in self.columns for k in cells):
            self.columns += [k for k in cells if k not in self.columns]
            self._rewrite()
            return
        buf = io.StringIO()
        csv.DictWriter(buf, self.columns, restval="").writerow(cells)
        with open(self.path, "a", newline="", encoding="utf-8") as fh:
            fh.write(buf.getvalue())
            fh.flush()
            os.fsync(fh.fileno())

    def finish(self) -> None:
        """Rewrite the file in the order of the ids."""
        self._rewrite(sorted(self.rows, key=lambda r: int(r["id"])))


def _kept_rows(path: Path, sets: list[dict[str, Any]]) -> dict[int, dict[str, str]]:
    """The rows of an earlier ``results.csv`` that match this study (id and values)."""
    if not path.is_file():
        return {}
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except (OSError, csv.Error, UnicodeDecodeError) as err:
        log.warning("%s cannot be read (%s): starting the study afresh", path, err)
        return {}
    kept: dict[int, dict[str, str]] = {}
    dropped = 0
    for r in rows:
        text = r.get("id") or ""
        ok = _INT.match(text) is not None and 0 <= int(text) < len(sets)
        if ok:
            i = int(text)
            ok = i not in kept and r.get("status") in ("converged", "failed") and all(
                r.get(k) == _cell(v) for k, v in sets[i].items())
        if ok:
            kept[int(text)] = {k: v or "" for k, v in r.items() if k is not None}
        else:
            dropped += 1
    if dropped:
        log.warning("%s: %d row(s) do not belong to this study and are dropped", path, dropped)
    return kept


# -- the table and the plot --------------------------------------------------

def _columns(rows: list[dict[str, Any]], keys: list[str]) -> list[str]:
    cols = ["id", *keys, *STATUS_COLUMNS]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def _table(rows: list[dict[str, Any]], columns: list[str]) -> Any:
    full = [{c: r.get(c) for c in columns} for r in rows]
    try:
        import pandas as pd
    except ImportError:
        return full
    return pd.DataFrame(full, columns=columns)


def _write_parquet(rows: list[dict[str, Any]], columns: list[str], path: Path) -> Path | None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        log.info("no %s (pyarrow is not installed)", path.name)
        return None
    try:
        data = {c: [r.get(c) for r in rows] for c in columns}
        pq.write_table(pa.table(data), path)
    except (pa.ArrowException, TypeError, ValueError, OSError) as err:
        log.warning("no %s: %s", path.name, err)
        return None
    return path


def _summary_columns(rows: list[dict[str, Any]], keys: list[str]) -> list[str]:
    skip = {"id", *keys, *STATUS_COLUMNS}
    cols: list[str] = [c for c in CURVE_COLUMNS if any(c in r for r in rows)]
    if any("largest_displacement" in r for r in rows):
        cols.append("largest_displacement")
    for r in rows:
        for k, v in r.items():
            if k in skip or k in cols or k.startswith("reaction_"):
                continue
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                cols.append(k)
    return cols[:8]


def _write_summary_png(rows: list[dict[str, Any]], keys: list[str], path: Path) -> Path | None:
    """The summaries of the converged rows against each numeric varied parameter."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        log.info("no %s (matplotlib is not installed)", path.name)
        return None
    ok = [r for r in rows if r.get("status") == "converged"]

    def number(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    params = [k for k in keys if ok and all(number(r.get(k)) for r in ok)]
    summaries = _summary_columns(ok, keys)
    if not params or not summaries:
        log.info("no %s (no numeric parameter or summary to plot)", path.name)
        return None
    fig = Figure(figsize=(3.2 * len(params) + 0.8, 2.4 * len(summaries) + 0.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(summaries), len(params), squeeze=False)
    for j, p in enumerate(params):
        x = np.array([r[p] for r in ok], dtype=float)
        logx = bool(np.all(x > 0) and x.max() > 100 * x.min())
        for i, s in enumerate(summaries):
            ax = axes[i][j]
            y = np.array([r[s] if number(r.get(s)) else np.nan for r in ok], dtype=float)
            ax.plot(x, y, "o", ms=4)
            if logx:
                ax.set_xscale("log")
            if i == len(summaries) - 1:
                ax.set_xlabel(p)
            if j == 0:
                ax.set_ylabel(s)
            ax.grid(True, alpha=0.3)
    failed = len(rows) - len(ok)
    fig.suptitle(f"{len(ok)} converged" + (f", {failed} failed (not shown)" if failed else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


# -- the cluster -------------------------------------------------------------

def _cores() -> int:
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not Linux
        return max(os.cpu_count() or 1, 1)


def local_cluster(workers: int | None = None, **options: Any) -> Any:
    """A ``LocalCluster`` for studies: one single-threaded process per core.

    The worker processes get :data:`WORKER_ENV` (one numba, OpenMP, MKL
    and OpenBLAS thread each, and no compile helper) through dask's
    ``distributed.nanny.pre-spawn-environ``, so that it is set before the
    process imports anything (a worker process imports the main module of
    the program that started it, and numba reads its thread count when it
    is imported). As dask documents for that setting, the variables are
    also set in this process while the cluster is started and restarts
    workers. The workers' statistical profiler is off
    (``distributed.worker.profile.enabled``: it takes 15-20 % of a run's
    time). ``options`` go to ``LocalCluster``.

    Examples
    --------
    >>> with local_cluster(1) as cluster:
    ...     len(cluster.workers)
    1
    """
    import dask
    from distributed import LocalCluster

    n = workers if workers is not None else _cores()
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"sweep: workers must be an integer >= 1, got {workers!r}")
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
    kw = {"threads_per_worker": 1, "processes": True, "dashboard_address": "127.0.0.1:0",
          "scheduler_kwargs": {"dashboard": False}, **options}
    # the workers' statistical profiler samples the running run's stack every 10 ms:
    # 15-20 % of a run's time, for a dashboard that studies do not need
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ,
                          "distributed.worker.profile.enabled": False}):
        return LocalCluster(n_workers=n, **kw)


def _task(scene: Any, params: dict[str, Any], keep: str | None,
          curve: str | None) -> dict[str, Any]:
    """What a worker runs: one evaluation, only its row travels back."""
    return evaluate_on_one_thread(scene, params, keep_outputs=keep, curve=curve).row


def _failed_row(params: dict[str, Any], message: str) -> dict[str, Any]:
    return {**params, "status": "failed", "message": " ".join(message.split()),
            "load_steps": 0, "newton_iterations": 0, "wall_time": 0.0}


def _scene_argument(scene: Any) -> Any:
    if isinstance(scene, (str, Path)):
        return str(Path(scene).absolute())
    return scene


def sweep(scene: Any, vary: Any, *, client: Any = None, workers: int | None = None,
          scheduler: str | None = None, output: str | Path | None = None,
          keep_outputs: bool = False, retries: int = 2, curve: str | None = None) -> Any:
    """Evaluate a scene for every parameter set of a study, on dask.distributed.

    Parameters
    ----------
    scene : str, Path, dict or callable
        As :func:`skfem_reissner.apps.study.evaluate` takes it. A file is passed
        to the workers by its absolute path (a cluster on other machines
        needs it, and its mesh files, at the same path); a dict or a
        callable is shipped to them.
    vary : mapping or list
        ``{path: [values]}`` (the full grid, :func:`grid`), or a list of
        parameter dicts (e.g. from :func:`latin_hypercube`).
    client : distributed.Client, optional
        Runs on this client's cluster (not closed).
    workers : int, optional
        Processes of the local cluster started when neither ``client`` nor
        ``scheduler`` is given (default: the number of cores).
    scheduler : str, optional
        Address of a running scheduler (``"tcp://host:port"``).
    output : str or Path, optional
        Folder for ``results.csv`` (and ``results.parquet``,
        ``summary.png``, ``runs/<id>/``); nothing is written without it.
        Rows already in its ``results.csv`` (same id and values) are not run
        again.
    keep_outputs : bool
        Keep each run's own files (CSV, VTK) in ``output/runs/<id>/``.
    retries : int
        How many more times a run is tried after its worker died (or the
        task raised); then it is a failed row.
    curve : str, optional
        Passed to :func:`~skfem_reissner.apps.study.evaluate`.

    Returns
    -------
    pandas.DataFrame or list of dict
        One row per parameter set, in their order: ``id``, the parameters,
        ``status``, ``message``, ``load_steps``, ``newton_iterations``,
        ``wall_time`` and the summaries. A list of dicts when pandas is not
        installed.

    Examples
    --------
    >>> def square(x):
    ...     return {"y": x * x}
    >>> rows = sweep(square, {"x": [1, 2, 3]}, workers=1)
    >>> rows = rows.to_dict("records") if hasattr(rows, "to_dict") else rows
    >>> [(r["id"], r["x"], r["status"], r["y"]) for r in rows]
    [(0, 1, 'converged', 1), (1, 2, 'converged', 4), (2, 3, 'converged', 9)]
    """
    sets = parameter_sets(vary)
    keys: list[str] = []
    for p in sets:
        keys += [k for k in p if k not in keys]
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"sweep: retries must be an integer >= 0, got {retries!r}")
    if keep_outputs and output is None:
        raise ValueError("sweep: keep_outputs needs an output folder")
    folder = Path(output).absolute() if output is not None else None
    done: dict[int, dict[str, Any]] = {}
    results = None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        kept = _kept_rows(folder / RESULTS_CSV, sets)
        done = {i: {k: _parse_cell(v) for k, v in r.items()} for i, r in kept.items()}
        results = _ResultsFile(folder / RESULTS_CSV, _columns([], keys))
        results.start([kept[i] for i in sorted(kept)])
        if kept:
            log.info("%s: %d of %d rows done already", folder / RESULTS_CSV, len(kept),
                     len(sets))
    todo = [i for i in range(len(sets)) if i not in done]
    if todo:
        rows = _run(_scene_argument(scene), sets, todo, client=client, workers=workers,
                    scheduler=scheduler, folder=folder if keep_outputs else None,
                    retries=retries, curve=curve, results=results)
        done.update(rows)
    ordered = [{"id": i, **done[i]} for i in range(len(sets))]
    columns = _columns(ordered, keys)
    if folder is not None:
        results.finish()
        _write_parquet(ordered, columns, folder / RESULTS_PARQUET)
        _write_summary_png(ordered, keys, folder / SUMMARY_PNG)
    return _table(ordered, columns)


def _run(scene: Any, sets: list[dict[str, Any]], todo: list[int], *, client: Any,
         workers: int | None, scheduler: str | None, folder: Path | None, retries: int,
         curve: str | None, results: _ResultsFile | None) -> dict[int, dict[str, Any]]:
    from distributed import Client, as_completed

    cluster = None
    own = client is None
    if client is None:
        if scheduler is not None:
            client = Client(scheduler)
        else:
            saved = {k: os.environ.get(k) for k in WORKER_ENV}
            cluster = local_cluster(workers)
            client = Client(cluster)
    rows: dict[int, dict[str, Any]] = {}
    try:
        attempts: dict[Any, tuple[int, int]] = {}

        def submit(i: int, attempt: int) -> Any:
            keep = str(folder / "runs" / str(i)) if folder is not None else None
            fut = client.submit(_task, scene, sets[i], keep, curve, pure=False,
                                retries=retries)
            attempts[fut.key] = (i, attempt)
            return fut

        pending = as_completed([submit(i, 0) for i in todo])
        for fut in pending:
            i, attempt = attempts.pop(fut.key)
            if fut.status == "finished":
                try:
                    row = fut.result()
                except Exception as err:  # noqa: BLE001 - a result that cannot arrive
                    row = _failed_row(sets[i], f"task failed: {type(err).__name__}: {err}")
            else:
                try:
                    err = fut.exception()
                except Exception as exc:  # noqa: BLE001 - e.g. a cancelled future
                    err = exc
                if attempt < retries:
                    log.warning("run %d: %s: %s; trying again", i, type(err).__name__, err)
                    pending.add(submit(i, attempt + 1))
                    fut.release()
                    continue
                row = _failed_row(sets[i], f"task failed after {attempt + 1} attempt(s): "
                                           f"{type(err).__name__}: {err}")
            fut.release()
            rows[i] = row
            if results is not None:
                results.add({"id": i, **row})
            log.info("run %d: %s (%d of %d)", i, row.get("status"), len(rows), len(todo))
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
                for k, v in saved.items():  # what the workers' environment set here
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
    return rows


# -- the command line --------------------------------------------------------

class _ArgumentError(ValueError):
    """A bad command-line argument (exit code 2, one line)."""


def _split_values(text: str) -> list[str]:
    """Split at the commas that are not inside brackets or quotes."""
    out, depth, quote, start = [], 0, "", 0
    for j, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(text[start:j])
            start = j + 1
    out.append(text[start:])
    return [s.strip() for s in out]


def _number(text: str, item: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _ArgumentError(f"--vary {item}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise _ArgumentError(f"--vary {item}: {text!r} is not a finite number")
    return v


_RANGE = re.compile(r"^(?P<lo>[^:,\[\]]+):(?P<hi>[^:,\[\]]+)"
                    r"(?::(?P<scale>[A-Za-z]+))?(?::(?P<count>[^:]*))?$")


def parse_vary(items: Sequence[str], lhs: bool = False) -> dict[str, Any]:
    """``--vary`` items as a grid ``{path: [values]}`` or (``lhs``) ranges ``{path: (lo, hi, scale)}``.

    ``PATH=v1,v2,...`` (each value read as TOML, else kept as text),
    ``PATH=lo:hi:log:count`` or ``PATH=lo:hi:lin:count`` (``count`` values
    spaced evenly, in the logarithm for ``log``); with ``lhs``:
    ``PATH=lo:hi`` or ``PATH=lo:hi:log`` (a range, as a tuple), or one value
    ``PATH=v`` (kept in every set, as a list of one value).

    Raises
    ------
    ValueError
        A one-line message naming the item.

    Examples
    --------
    >>> parse_vary(["interfaces.0.law.k=1e5,2e5", "law=tanh", "x=1:100:log:3"])
    {'interfaces.0.law.k': [100000.0, 200000.0], 'law': ['tanh'], 'x': [1.0, 10.0, 100.0]}
    >>> parse_vary(["x=0:2", "n=24"], lhs=True)
    {'x': (0.0, 2.0, 'lin'), 'n': [24]}
    """
    from ..scene import _override_value

    out: dict[str, Any] = {}
    for item in items:
        path, eq, text = item.partition("=")
        path = path.strip()
        if not eq or not path or not text.strip() or any(not p for p in path.split(".")):
            raise _ArgumentError(f"--vary {item}: write PATH=v1,v2,... or PATH=lo:hi:log:count "
                                 "(or PATH=lo:hi with --lhs)")
        if path in out:
            raise _ArgumentError(f"--vary {item}: {path} is varied twice")
        text = text.strip()
        m = _RANGE.match(text)
        if lhs and m is None and len(_split_values(text)) == 1:
            out[path] = [_override_value(text)]  # a value kept in every set
            continue
        if lhs:
            if m is None or m["count"] is not None:
                raise _ArgumentError(f"--vary {item}: with --lhs give a range PATH=lo:hi or "
                                     "PATH=lo:hi:log (or one value, kept in every run)")
            scale = m["scale"] or "lin"
            if scale not in ("lin", "log"):
                raise _ArgumentError(f"--vary {item}: the scale is lin or log, got {scale!r}")
            lo, hi = _number(m["lo"], item), _number(m["hi"], item)
            try:
                out[path] = _range(path, (lo, hi, scale))
            except ValueError as err:
                raise _ArgumentError(f"--vary {item}: {err}") from None
            continue
        if m is not None:
            if m["scale"] not in ("lin", "log") or m["count"] is None:
                raise _ArgumentError(f"--vary {item}: a range is lo:hi:log:count or "
                                     "lo:hi:lin:count")
            lo, hi = _number(m["lo"], item), _number(m["hi"], item)
            if not _INT.match(m["count"].strip()) or int(m["count"]) < 1:
                raise _ArgumentError(f"--vary {item}: count must be an integer >= 1, got "
                                     f"{m['count']!r}")
            count = int(m["count"])
            if m["scale"] == "log":
                if lo <= 0 or hi <= 0:
                    raise _ArgumentError(f"--vary {item}: a log range needs lo > 0 and hi > 0")
                values = np.geomspace(lo, hi, count)
            else:
                values = np.linspace(lo, hi, count)
            out[path] = [float(v) for v in values]
            continue
        values = [_override_value(v) for v in _split_values(text)]
        if any(v == "" for v in values):
            raise _ArgumentError(f"--vary {item}: an empty value")
        out[path] = values
    return out


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``skfem-reissner sweep`` (for :func:`sweep_main`).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_sweep_arguments(p)
    >>> a = p.parse_args(["s.toml", "--vary", "x=1,2", "--workers", "2"])
    >>> a.scene, a.vary, a.workers, a.output, a.lhs, a.keep_outputs
    ('s.toml', ['x=1,2'], 2, None, None, False)
    """
    parser.add_argument("scene", help="the scene file (TOML)")
    parser.add_argument("--vary", action="append", default=[], metavar="PATH=VALUES",
                        help="a varied scene value: PATH=v1,v2,... (TOML values) or "
                             "PATH=lo:hi:log:count / lo:hi:lin:count; with --lhs a range "
                             "PATH=lo:hi or lo:hi:log (repeat for more values)")
    parser.add_argument("--lhs", type=int, default=None, metavar="N",
                        help="a Latin hypercube of N runs over the --vary ranges "
                             "(instead of the grid)")
    parser.add_argument("--seed", type=int, default=None, metavar="S",
                        help="seed of the Latin hypercube")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="processes of the local cluster (default: the number of cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a running dask cluster, e.g. tcp://host:8786")
    parser.add_argument("-o", "--output", default=None, metavar="DIR",
                        help="output folder (default: out/sweep_<scene stem>); a rerun "
                             "skips the rows already in DIR/results.csv")
    parser.add_argument("--keep-outputs", action="store_true",
                        help="keep each run's files in DIR/runs/<id>/")


def sweep_main(args: argparse.Namespace) -> int:
    """Run ``skfem-reissner sweep``: 0 the study completed (failed rows included),
    1 it could not run, 2 bad arguments (a one-line message on stderr).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_sweep_arguments(p)
    >>> import contextlib
    >>> with contextlib.redirect_stderr(sys.stdout):
    ...     sweep_main(p.parse_args(["s.toml", "--vary", "x"]))
    skfem-reissner sweep: --vary x: write PATH=v1,v2,... or PATH=lo:hi:log:count (or PATH=lo:hi with --lhs)
    2
    """
    from ..scene import SceneError, load_scene

    def fail(text: str, code: int) -> int:
        print(f"skfem-reissner sweep: {' '.join(str(text).split())}", file=sys.stderr)
        return code

    try:
        if not args.vary:
            raise _ArgumentError("give at least one --vary PATH=VALUES")
        if args.lhs is not None and args.lhs < 1:
            raise _ArgumentError(f"--lhs must be >= 1, got {args.lhs}")
        if args.seed is not None and args.lhs is None:
            raise _ArgumentError("--seed is for --lhs")
        if args.workers is not None and args.workers < 1:
            raise _ArgumentError(f"--workers must be >= 1, got {args.workers}")
        vary = parse_vary(args.vary, lhs=args.lhs is not None)
        if args.lhs is not None:
            fixed = {k: v[0] for k, v in vary.items() if isinstance(v, list)}
            ranges = {k: v for k, v in vary.items() if k not in fixed}
            if not ranges:
                raise _ArgumentError("--lhs needs at least one range --vary PATH=lo:hi")
            sets = [{**p, **fixed} for p in latin_hypercube(ranges, args.lhs, args.seed)]
        else:
            sets = grid(vary)
        scene = Path(args.scene)
        load_scene(scene)  # a scene that cannot be read stops here, before any cluster
    except (ValueError, TypeError, SceneError) as err:
        return fail(str(err), 2)
    output = Path(args.output) if args.output else Path("out") / f"sweep_{scene.stem}"
    t0 = time.perf_counter()
    try:
        import distributed  # noqa: F401
    except ImportError:
        return fail("needs dask.distributed: pip install 'dask[distributed]'", 1)
    # the cluster's own notes (workers starting, stopping) are not the study's
    levels = {name: lg.level for name, lg in logging.Logger.manager.loggerDict.items()
              if isinstance(lg, logging.Logger) and name.split(".")[0] == "distributed"}
    for name in levels:
        logging.getLogger(name).setLevel(logging.WARNING)
    try:
        table = sweep(scene, sets, workers=args.workers, scheduler=args.scheduler,
                      output=output, keep_outputs=args.keep_outputs)
    except (OSError, TimeoutError, ValueError, RuntimeError) as err:
        return fail(f"could not run the study: {type(err).__name__}: {err}", 1)
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)
    rows = table.to_dict("records") if hasattr(table, "to_dict") else table
    ok = sum(r.get("status") == "converged" for r in rows)
    print(f"sweep {scene.name}: {len(rows)} rows, {ok} converged, {len(rows) - ok} failed, "
          f"{time.perf_counter() - t0:.1f} s; results in {output / RESULTS_CSV}")
    return 0


make_callable(__name__)  # sr.sweep(scene, vary) calls sweep()
