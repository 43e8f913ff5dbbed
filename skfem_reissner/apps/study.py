"""Studies: the evaluation of one parameter set of a scene.

:func:`evaluate` loads a scene with some of its values changed, solves it
and sums the run up in one flat row of plain values (a *study row*), the
unit that :mod:`skfem_reissner.apps.sweep` runs many of (and calibrations
build on). It never raises for a bad parameter value or a run that fails:
such a run is a row with ``status = "failed"`` and the one-line reason.

The row
-------
1. the varied values, keyed by their dotted scene paths (in the order given);
2. ``status`` (``"converged"`` or ``"failed"``), ``message`` (empty when
   converged), ``load_steps`` (converged steps after the initial state),
   ``newton_iterations`` (their sum) and ``wall_time`` (seconds: loading,
   checking and solving the scene);
3. the summaries. With a force--displacement curve (the scene's
   ``[curve]`` or its default curve, see :mod:`skfem_reissner.scene`):

   * ``peak_force``: the largest force along the path; for a path followed
     by arc length its maximum located between the path points (the
     force is monitored, see :func:`skfem_reissner.solve_path`), so that it
     does not jump with the path's step sizes from run to run,
   * ``displacement_at_peak``: the displacement where it is first reached,
   * ``initial_stiffness``: the slope of the first path segment whose
     displacement changes,
   * ``work``: :math:`\\int F\\,du` along the path, the trapezoidal sum
     :math:`\\sum_i (F_i + F_{i+1}) (u_{i+1} - u_i) / 2` over the path's
     segments *in path order*; a segment on which the displacement goes
     back (a snap-back's returning branch) counts negatively, so after a
     snap-back the work is the area under the loading branch minus the
     area under the returning one (the energy the support put in).

   For every scene: ``largest_displacement`` (the largest length of a node
   displacement over all layers at the last step) and the last step's
   reactions of every support, ``reaction_<layer>@<node>_F1`` ... ``_F3``,
   ``_M1`` ... ``_M3`` (what the support exerts on the beam, global basis;
   ``<node>`` is the node index in its layer).

A run that fails after some converged steps still gets the summaries of the
steps it made (they describe the path up to the failure); a scene that
cannot be loaded gets none.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Evaluation", "curve_summaries", "evaluate", "override_text", "toml_value"]

#: The columns that every row has after the varied values, in this order.
STATUS_COLUMNS = ("status", "message", "load_steps", "newton_iterations", "wall_time")
#: The summaries of a force--displacement curve.
CURVE_COLUMNS = ("peak_force", "displacement_at_peak", "initial_stiffness", "work")


@dataclass
class Evaluation:
    """The outcome of :func:`evaluate`: a study row and the curve.

    Attributes
    ----------
    row : dict
        The varied values (dotted paths), then ``status``, ``message``,
        ``load_steps``, ``newton_iterations``, ``wall_time`` and the
        summaries (see :mod:`skfem_reissner.apps.study`). Plain Python values.
    curve : tuple of ndarray or None
        ``(displacement, force)`` along the path, or None (no curve, or the
        scene could not be loaded).
    """

    row: dict[str, Any]
    curve: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def converged(self) -> bool:
        """Whether the row's status is ``"converged"``."""
        return self.row.get("status") == "converged"


def toml_value(value: Any) -> str:
    """A Python value written as a TOML value (for an override).

    Numbers (also NumPy scalars), booleans, strings and (nested) lists.

    Examples
    --------
    >>> [toml_value(v) for v in (2e5, 3, True, "tanh", [1, 0.5], float("inf"))]
    ['200000.0', '3', 'true', '"tanh"', '[1, 0.5]', 'inf']
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) as a TOML value")


def override_text(params: Mapping[str, Any]) -> list[str]:
    """``"dotted.path=value"`` overrides of a parameter set.

    Examples
    --------
    >>> override_text({"interfaces.0.law.k": 2e5, "output.vtk": False})
    ['interfaces.0.law.k=200000.0', 'output.vtk=false']
    """
    return [f"{k}={toml_value(v)}" for k, v in params.items()]


def _plain(value: Any) -> Any:
    """A NumPy scalar or array as a plain Python value."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    from ..scene import SceneError

    if isinstance(err, SceneError):
        return text
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def curve_summaries(displacement: Any, force: Any) -> dict[str, float]:
    """``peak_force``, ``displacement_at_peak``, ``initial_stiffness``, ``work`` of a curve.

    ``work`` is the trapezoidal sum of ``force * d(displacement)`` along the
    points in their order (a returning branch counts negatively); NaN where
    a value is not defined (an empty curve, no segment that moves).

    Examples
    --------
    >>> s = curve_summaries([0, 1, 2, 1.5], [0, 2, 3, 1])
    >>> s["peak_force"], s["displacement_at_peak"], s["initial_stiffness"], s["work"]
    (3.0, 2.0, 2.0, 2.5)
    """
    u = np.asarray(displacement, dtype=float).ravel()
    f = np.asarray(force, dtype=float).ravel()
    nan = float("nan")
    if u.size == 0 or u.size != f.size:
        return dict.fromkeys(CURVE_COLUMNS, nan)
    peak = int(np.argmax(f))
    du = np.diff(u)
    moving = np.flatnonzero(du != 0)
    stiffness = nan
    if moving.size:
        i = int(moving[0])
        stiffness = float((f[i + 1] - f[i]) / du[i])
    work = float(np.sum(0.5 * (f[1:] + f[:-1]) * du)) if u.size > 1 else 0.0
    return {"peak_force": float(f[peak]), "displacement_at_peak": float(u[peak]),
            "initial_stiffness": stiffness, "work": work}


def _result_summaries(scene: Any, result: Any) -> dict[str, float]:
    """``largest_displacement`` and the reactions of every support at the last step."""
    out: dict[str, float] = {}
    n = len(result.states)
    if n == 0:
        return out
    largest = 0.0
    for beam in scene.model.beams:
        d = result.displacements(beam, n - 1)
        if d.size:
            largest = max(largest, float(np.max(np.linalg.norm(d, axis=0))))
    out["largest_displacement"] = largest
    seen = set()
    for sup in scene.model.supports:
        key = (id(sup.beam), int(sup.node))
        if key in seen:
            continue
        seen.add(key)
        r = result.reaction(sup.beam, int(sup.node), n - 1)
        stem = f"reaction_{sup.beam.name}@{int(sup.node)}"
        for j, name in enumerate(("F1", "F2", "F3", "M1", "M2", "M3")):
            out[f"{stem}_{name}"] = float(r[j])
    return out


def _curve_of(scene: Any, result: Any) -> tuple[np.ndarray, np.ndarray] | None:
    rec = scene.curve
    if rec is None or not result.states:
        return None
    cols = rec.columns()
    rows = np.array([rec.values(result, s) for s in range(len(result.states))], dtype=float)
    return rows[:, cols.index("displacement")].copy(), rows[:, cols.index("force")].copy()


def _load(scene: Any, overrides: list[str]) -> Any:
    from ..scene import load_scene, scene_from_dict

    if isinstance(scene, (str, Path)):
        return load_scene(scene, overrides)
    return scene_from_dict(scene, Path.cwd(), "scene", overrides)


def _curve_overrides(curve: str | None) -> list[str]:
    """Overrides that choose the curve: ``"off"``, ``"<layer>@<at>"`` or ``"<layer>@<at>/<c>"``."""
    if curve is None:
        return []
    if not isinstance(curve, str):
        raise TypeError(f"curve must be None or a string, got {curve!r}")
    if curve == "off":
        return ["curve=false"]
    layer, at, rest = curve.partition("@")
    at, _, component = rest.partition("/")
    if not layer or not at:
        raise ValueError(f"curve: write 'off', '<layer>@<at>' or '<layer>@<at>/<component>', "
                         f"got {curve!r}")
    out = [f"curve.layer={toml_value(layer)}",
           f"curve.at={at if at.isdigit() else toml_value(at)}"]
    if component:
        out.append(f"curve.component={component}")
    return out


def evaluate(scene: str | Path | Mapping[str, Any] | Callable[..., Mapping[str, Any]],
             params: Mapping[str, Any], *, keep_outputs: str | Path | None = None,
             curve: str | None = None) -> Evaluation:
    """Run a scene with some values changed; sum the run up in one row.

    Parameters
    ----------
    scene : str, Path, dict or callable
        A scene file; or scene data (a dict as parsed from TOML; mesh files
        relative to the current working directory); or a function
        ``f(**params) -> dict`` of summaries (the row is then the
        parameters, ``status``, ``message``, ``wall_time`` and the dict's
        items; a ``"curve"`` item ``(displacement, force)`` becomes the
        curve, with its summaries; an exception gives a failed row).
    params : mapping of str
        Dotted scene paths (``"interfaces.0.law.k"``) to values (numbers,
        booleans, strings, lists), applied as overrides before the scene is
        checked (:func:`skfem_reissner.scene.apply_overrides`).
    keep_outputs : str or Path, optional
        A folder: the run goes through :func:`skfem_reissner.runs.execute`
        into it (CSV and VTK files as the scene says). Without it the scene
        is solved in memory and nothing is written.
    curve : str, optional
        The curve to sum up: the scene's (default), ``"off"`` (none), or
        the support ``"<layer>@<at>"`` / ``"<layer>@<at>/<component>"``
        (the ``[curve]`` table's ``layer``, ``at`` and ``component``).

    Returns
    -------
    Evaluation
        ``row`` (see :mod:`skfem_reissner.apps.study`) and ``curve``.

    Examples
    --------
    >>> data = {"sections": {"s": {"kind": "stiffness", "EA": 1e4, "GA2": 1e9, "GA3": 1e9,
    ...                            "GJ": 1.0, "EI2": 1.0, "EI3": 3.0}},
    ...         "layers": [{"name": "rod", "section": "s",
    ...                     "line": {"start": [0, 0, 0], "end": [1, 0, 0], "nelems": 4}}],
    ...         "supports": [{"layer": "rod", "at": "start", "type": "clamp"},
    ...                      {"layer": "rod", "at": "end", "type": "prescribe",
    ...                       "displacement": ["free", 1e-3, "free"]}]}
    >>> ev = evaluate(data, {"sections.s.EI3": 2.0, "solver.steps": 2})
    >>> ev.row["status"], ev.row["load_steps"], round(ev.row["peak_force"], 3)
    ('converged', 2, 0.006)
    >>> round(ev.row["initial_stiffness"], 1)  # 3 EI / L^3 = 6 on four elements
    6.1
    >>> bad = evaluate(data, {"sections.s.EI3": -1.0})
    >>> bad.row["status"], bad.row["message"]
    ('failed', 'scene: sections.s.EI3: must be a positive finite number, got -1.0')
    """
    t0 = time.perf_counter()
    params = dict(params)
    row: dict[str, Any] = {k: _plain(v) for k, v in params.items()}
    if callable(scene) and not isinstance(scene, (str, Path, Mapping)):
        return _evaluate_callable(scene, params, row, t0)
    status: dict[str, Any] = {"status": "failed", "message": "", "load_steps": 0,
                              "newton_iterations": 0, "wall_time": 0.0}
    summaries: dict[str, Any] = {}
    points = None
    try:
        sc = _load(scene, override_text(params) + _curve_overrides(curve))
    except Exception as err:  # noqa: BLE001 - a bad value is a failed row
        status["message"] = _one_line(err)
        status["wall_time"] = time.perf_counter() - t0
        return Evaluation({**row, **status}, None)
    result = None
    try:
        if keep_outputs is not None:
            from ..runs import execute, scene_spec

            sc.folder = Path(keep_outputs).absolute()
            result = execute(scene_spec(sc)).result
        else:
            from ..solvers.newton import solve
            from ..solvers.path import solve_path

            options = dict(sc.solver_options)
            if sc.method == "arc-length" and sc.curve is not None:
                options["monitor"] = sc.curve.monitor  # peaks located between path points
            solver = solve if sc.method == "newton" else solve_path
            result = solver(sc.model, **options)
    except Exception as err:  # noqa: BLE001 - a solve that fails is a failed row
        status["message"] = _one_line(err)
    if result is not None:
        status["load_steps"] = max(len(result.states) - 1, 0)
        status["newton_iterations"] = int(sum(result.iterations))
        if result.converged:
            status["status"] = "converged"
        else:
            status["message"] = " ".join(str(result.message).split()) or "did not converge"
        try:
            points = _curve_of(sc, result)
            if points is not None:
                summaries.update(curve_summaries(*points))
                peak = sc.curve.located_peak(result)
                if peak is not None and peak[1] >= summaries["peak_force"]:
                    summaries["displacement_at_peak"], summaries["peak_force"] = peak
            summaries.update(_result_summaries(sc, result))
        except Exception as err:  # noqa: BLE001 - a recorder that cannot read the result
            status["status"] = "failed"
            status["message"] = _one_line(err)
    status["wall_time"] = time.perf_counter() - t0
    return Evaluation({**row, **status, **summaries}, points)


def evaluate_on_one_thread(*args: Any, **kwargs: Any) -> Evaluation:
    """:func:`evaluate` with the compiled kernels on one thread (what a worker
    of a study runs: one run per core).

    ``numba.set_num_threads`` holds for the calling thread only, and leaves
    the process's environment (and so numba's configuration in the process
    that started the cluster) alone.

    Examples
    --------
    >>> evaluate_on_one_thread(lambda x: {"y": 2 * x}, {"x": 3}).row["y"]
    6
    """
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is optional
        pass
    else:
        numba.set_num_threads(1)
    return evaluate(*args, **kwargs)


def _evaluate_callable(fn: Callable[..., Mapping[str, Any]], params: dict[str, Any],
                       row: dict[str, Any], t0: float) -> Evaluation:
    status: dict[str, Any] = {"status": "failed", "message": ""}
    values: dict[str, Any] = {}
    points = None
    try:
        out = dict(fn(**params))
        if "curve" in out:
            u, f = out.pop("curve")
            points = (np.asarray(u, dtype=float).copy(), np.asarray(f, dtype=float).copy())
            values.update(curve_summaries(*points))
        values.update({str(k): _plain(v) for k, v in out.items()})
        status["status"] = "converged"
    except Exception as err:  # noqa: BLE001 - what the function raises is a failed row
        status["message"] = _one_line(err)
        values = {}
        points = None
    status["wall_time"] = time.perf_counter() - t0
    return Evaluation({**row, **status, **values}, points)
