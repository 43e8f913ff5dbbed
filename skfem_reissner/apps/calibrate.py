"""Calibration of scene values to a measured force--displacement curve.

:func:`calibrate` fits some values of a scene (dotted scene paths such as
``interfaces.0.law.k``) so that the scene's force--displacement curve
(its ``[curve]``, see :mod:`skfem_reissner.scene`) matches a measured one,
by bounded non-linear least squares (:func:`scipy.optimize.least_squares`,
trust region reflective). Every run of the scene is one
:func:`skfem_reissner.apps.study.evaluate`; the finite-difference columns of the
Jacobian are evaluated in parallel on a ``dask.distributed`` cluster.

The comparison of the curves
----------------------------
Measured curves of shear and peel tests are recorded under displacement
control: the displacement only grows. Where the computed path snaps back
(the displacement decreases after the peak) a test machine does not follow
it: the force drops at the displacement where the path turned back, onto
the later branch of the path. :func:`force_at` reads the computed path that
way: it keeps the points whose displacement exceeds every earlier one (the
rising branch, through the peak, up to where the path turns back, then the
final, post-snap branch from where it passes that displacement again) and
joins the branches by a vertical drop; the computed force is interpolated
at the measured displacements by piecewise cubic Hermite polynomials
(monotone between the points, flat at a peak, so that the interpolation
error near the peak, where the curve bends most, stays small as the path
steps move with the scene's values). The peak located between the path
points (the study row's ``displacement_at_peak`` and ``peak_force``) is put
into the path, so that the computed peak does not depend on where the path
steps happen to fall.

Read that way, a computed curve that drops suddenly (a bond that breaks)
jumps at a measured point as the drop moves past it with the scene's
values, and a least-squares fit stops at such a jump. So where both curves
drop suddenly (the measured force falls by more than half its peak between
two points, the computed path snaps back), :func:`branch_forces` compares
them branch by branch: the measured points before the measured drop with
the computed path up to where it turns back (rising branch, peak, the short
descending branch), those after it with the computed path after the drop,
each branch held constant beyond its ends. The computed force at every
measured point then changes continuously with the values. Without a
sudden drop the two readings are the same.

The residuals are computed minus measured force at the measured points,
divided by the measured peak force (the largest magnitude). A comparison by
arc length along the curves would pair the measured points with points of
the snap-back that the test never passed through.

Parameters and steps
--------------------
Values whose bounds are both positive are fitted in log space (a relative
change is what matters for stiffnesses and lengths spanning decades), the
others in units of their bound interval: every optimisation variable then
moves by O(1) across its bounds and ``x_scale = 1``. The Jacobian is made of
forward differences with a relative step ``rel_step`` (default ``1e-4``):
the scene's forces are converged to about ``1e-9`` of their scale (the
Newton tolerances of the solver), so a step near the square root of that
balances round-off (``1e-9 / 1e-4 = 1e-5`` of a column) against truncation
(``1e-4``); smaller steps let the solver's tolerance and the placement of
the path points show through. A column whose step would leave the bounds,
or whose run fails, is taken backwards. The 95 % intervals come from the
Jacobian at the optimum: covariance :math:`s^2 (J^T J)^{-1}` with
:math:`s^2 = 2\\,\\mathrm{cost} / (m - n)` (``m`` measured points, ``n``
values), taken into the values' own units, times Student's ``t`` quantile
for ``m - n`` degrees of freedom.

The command line (``skfem-reissner calibrate``) is
:func:`add_calibrate_arguments` and :func:`calibrate_main`.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import os
import sys
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._modules import make_callable
from .study import Evaluation, evaluate, evaluate_on_one_thread

__all__ = [
    "CalibrationResult",
    "add_calibrate_arguments",
    "branch_forces",
    "calibrate",
    "calibrate_main",
    "force_at",
    "local_client",
    "parse_fit",
    "read_measured",
]

log = logging.getLogger(__name__)

FIT_JSON = "fit.json"
FIT_CSV = "fit.csv"
FIT_PNG = "fit.png"
#: Fewest measured points taken.
MIN_POINTS = 5


# -- the measured curve ------------------------------------------------------

def _finite_pair(u: Any, f: Any, what: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        uu = np.asarray(u, dtype=float)
        ff = np.asarray(f, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what}: displacement and force must be numbers ({err})") from None
    if uu.ndim != 1 or uu.shape != ff.shape:
        raise ValueError(f"{what}: displacement and force must be 1-D arrays of one length, "
                         f"got shapes {uu.shape} and {ff.shape}")
    if not (np.all(np.isfinite(uu)) and np.all(np.isfinite(ff))):
        raise ValueError(f"{what}: displacement and force must be finite numbers")
    if uu.size < MIN_POINTS:
        raise ValueError(f"{what}: {uu.size} points; a calibration needs at least "
                         f"{MIN_POINTS}")
    return uu, ff


def read_measured(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a measured curve: a CSV file with columns ``displacement`` and ``force``.

    The first line names the columns (in any order, other columns are
    ignored); every other non-empty line gives one point.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    displacement, force : ndarray

    Raises
    ------
    ValueError
        A one-line message: the file is missing or unreadable, lacks a
        column, holds a value that is not a finite number, or has fewer than
        five points.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m.csv"
    >>> _ = p.write_text("displacement,force\\n0,0\\n1,2\\n2,3\\n3,2.5\\n4,1\\n")
    >>> u, f = read_measured(p)
    >>> u.tolist(), f.tolist()
    ([0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 2.0, 3.0, 2.5, 1.0])
    >>> _ = p.write_text("displacement,load\\n0,0\\n")
    >>> read_measured(p)
    Traceback (most recent call last):
    ...
    ValueError: ...m.csv: no 'force' column (columns: displacement, load)
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: measured curve not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: cannot be read: {' '.join(str(err).split())}") from None
    rows = [r for r in csv.reader(text.splitlines()) if any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{path}: empty (a header displacement,force and the points)")
    header = [c.strip().lower() for c in rows[0]]
    cols = {}
    for name in ("displacement", "force"):
        if name not in header:
            raise ValueError(f"{path}: no {name!r} column (columns: "
                             f"{', '.join(c.strip() for c in rows[0])})")
        cols[name] = header.index(name)
    values: dict[str, list[float]] = {"displacement": [], "force": []}
    for line, row in enumerate(rows[1:], start=2):
        for name, j in cols.items():
            cell = row[j].strip() if j < len(row) else ""
            try:
                v = float(cell)
            except ValueError:
                raise ValueError(f"{path}: line {line}: {name} {cell!r} is not a number") \
                    from None
            if not math.isfinite(v):
                raise ValueError(f"{path}: line {line}: {name} {cell!r} is not finite")
            values[name].append(v)
    n = len(values["force"])
    if n < MIN_POINTS:
        raise ValueError(f"{path}: {n} points; a calibration needs at least {MIN_POINTS}")
    return np.array(values["displacement"]), np.array(values["force"])


# -- reading a computed path under displacement control -----------------------

def _controlled(u: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points a displacement-controlled test passes, with vertical drops doubled."""
    uu, ff = [float(u[0])], [float(f[0])]
    top = float(u[0])
    for i in range(1, u.size):
        if u[i] <= top:
            continue
        if u[i - 1] < top:
            # the path comes past the turning point again: drop onto it at ``top``
            t = (top - u[i - 1]) / (u[i] - u[i - 1])
            uu.append(top)
            ff.append(float(f[i - 1] + t * (f[i] - f[i - 1])))
        uu.append(float(u[i]))
        ff.append(float(f[i]))
        top = float(u[i])
    return np.array(uu), np.array(ff)


def _curve_arrays(u: Any, f: Any, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A curve's displacements and forces as flat float arrays of one length."""
    uu = np.asarray(u, dtype=float).ravel()
    ff = np.asarray(f, dtype=float).ravel()
    if uu.size == 0 or uu.size != ff.size:
        raise ValueError(f"{what} must be non-empty and of one length, got {uu.size} and "
                         f"{ff.size}")
    return uu, ff

def force_at(displacement: Any, force: Any, at: Any,
             peak: tuple[float, float] | None = None) -> np.ndarray:
    """The force of a computed path at given displacements, as a displacement-controlled test sees it.

    The path's points are taken in their order; those whose displacement
    exceeds every earlier one are kept (the rising branch through the peak
    up to where the path turns back, then the branch beyond that
    displacement), the two joined by a vertical drop at the displacement
    where the path turned back (a point there gets the force before the
    drop). The force is interpolated between the kept points by monotone
    piecewise cubic Hermite polynomials (between drops) and held constant
    beyond them.

    Parameters
    ----------
    displacement, force : array_like
        The computed path, in path order.
    at : array_like
        Displacements at which the force is wanted.
    peak : (float, float), optional
        ``(displacement, force)`` of the peak located between the path points
        (a study row's ``displacement_at_peak`` and ``peak_force``), put into
        the path next to its largest force, on the side of its larger
        neighbour.

    Returns
    -------
    ndarray
        One force per item of ``at``.

    Examples
    --------
    A path that snaps back after its peak at displacement 2: the points on
    the returning branch (1.5) are passed over, the force drops at 2.5 from
    the end of the rising branch onto the final branch.

    >>> u = [0.0, 1.0, 2.0, 2.5, 1.5, 2.0, 3.0, 4.0]
    >>> f = [0.0, 2.0, 3.0, 2.8, 1.0, 0.8, 0.6, 0.4]
    >>> force_at(u, f, [1.0, 2.5, 2.75, 4.0]).round(3).tolist()
    [2.0, 2.8, 0.65, 0.4]
    """
    u, f = _curve_arrays(displacement, force, "force_at: displacement and force")
    x = np.asarray(at, dtype=float).ravel()
    return _interp_hold(*_controlled(*_with_peak(u, f, peak)), x)


#: A decrease between two successive measured points larger than this part
#: of the measured peak force is a sudden drop (the bond breaking).
DROP = 0.5


def _interp_hold(uu: np.ndarray, ff: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Piecewise cubic Hermite interpolation on non-decreasing ``uu``, held beyond its ends.

    ``uu`` repeats a displacement at a vertical drop; the interpolation is
    monotone (:class:`scipy.interpolate.PchipInterpolator`) on each piece
    between drops, and a point at a drop gets the force before it.
    """
    from scipy.interpolate import PchipInterpolator

    if uu.size == 1:
        return np.full(x.shape, ff[0])
    xc = np.clip(x, uu[0], uu[-1])
    k = np.clip(np.searchsorted(uu, xc, side="left"), 1, uu.size - 1)
    out = ff[k - 1].copy()  # a drop's own segment: the force before it
    drops = np.flatnonzero(np.diff(uu) == 0.0)
    for s, e in zip(np.r_[0, drops + 1], np.r_[drops, uu.size - 1]):
        inside = (k - 1 >= s) & (k <= e)
        if e > s and np.any(inside):
            out[inside] = PchipInterpolator(uu[s:e + 1], ff[s:e + 1])(xc[inside])
    return out


def _with_peak(u: np.ndarray, f: np.ndarray,
               peak: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray]:
    """The path with its located peak put in, next to its largest force.

    The peak lies on the path between the point of largest force and the
    larger of its neighbours (in path order; its displacement may lie
    beyond both when the path turns back there).
    """
    if peak is None or not (math.isfinite(peak[0]) and math.isfinite(peak[1])) or u.size < 2:
        return u, f
    c = int(np.argmax(f))
    if peak[1] < f[c]:
        return u, f
    if c == 0:
        a = 0
    elif c == u.size - 1:
        a = c - 1
    else:
        a = c if f[c + 1] >= f[c - 1] else c - 1
    return np.insert(u, a + 1, peak[0]), np.insert(f, a + 1, peak[1])


def branch_forces(displacement: Any, force: Any, measured_displacement: Any,
                  measured_force: Any, peak: tuple[float, float] | None = None) -> np.ndarray:
    """The force of a computed path at measured points, the sudden drop matched.

    The comparison that :func:`calibrate` makes. Without a sudden drop in
    both curves this is :func:`force_at`. Where both drop suddenly after
    their peak (the measured force falls by more than half its peak between
    two points, and the computed path snaps back, see :func:`force_at`),
    the curves are compared branch by branch: the measured points before
    the drop with the computed path up to where it turns back (the rising
    branch, the peak and the short descending branch before the drop), the
    measured points from the drop on with the computed path after the drop,
    each branch held constant beyond its ends. So the computed force at
    every measured point changes continuously with the scene's values even
    where the computed drop moves past a measured point, where
    :func:`force_at` jumps by the whole drop (a least-squares fit then stops
    at the jump).

    Parameters
    ----------
    displacement, force : array_like
        The computed path, in path order.
    measured_displacement, measured_force : array_like
        The measured points, in the order of the test (displacement growing).
    peak : (float, float), optional
        ``(displacement, force)`` of the computed peak located between the
        path points (a study row's ``displacement_at_peak`` and
        ``peak_force``), put into the path next to its largest force, on
        the side of its larger neighbour.

    Returns
    -------
    ndarray
        One force per measured point.

    Examples
    --------
    A computed path that snaps back at displacement 2 while the measured
    force drops after 2.5: the measured point at 2.5 sees the force where
    the path turned back, not the branch after the drop.

    >>> u = [0.0, 1.0, 2.0, 1.5, 3.0, 4.0]
    >>> f = [0.0, 2.0, 3.0, 0.5, 0.4, 0.2]
    >>> mu, mf = [1.0, 2.5, 3.0, 4.0], [2.0, 3.2, 0.5, 0.3]
    >>> branch_forces(u, f, mu, mf).tolist()
    [2.0, 3.0, 0.4, 0.2]
    >>> force_at(u, f, mu).round(3).tolist()
    [2.0, 0.446, 0.4, 0.2]
    """
    u, f = _curve_arrays(displacement, force, "branch_forces: displacement and force")
    mu, mf = _curve_arrays(measured_displacement, measured_force,
                           "branch_forces: the measured displacement and force")
    sign = 1.0 if mf[int(np.argmax(np.abs(mf)))] >= 0 else -1.0
    su, sf = _with_peak(u, sign * f, peak if sign > 0 else None)
    uu, ff = _controlled(su, sf)
    mine = sign * mf
    p = int(np.argmax(mine))
    fall = mine[p:-1] - mine[p + 1:]
    c = int(np.argmax(ff))
    # the computed drop: the first repeated displacement after the peak (see _controlled)
    same = c + np.flatnonzero(np.diff(uu[c:]) == 0.0)
    if fall.size == 0 or fall.max() <= DROP * mine[p] or same.size == 0:
        return sign * _interp_hold(uu, ff, mu)
    q = p + 1 + int(np.argmax(fall))
    d = int(same[0])
    out = np.empty(mu.size)
    out[:q] = _interp_hold(uu[:d + 1], ff[:d + 1], mu[:q])
    out[q:] = _interp_hold(uu[d + 1:], ff[d + 1:], mu[q:])
    return sign * out

def _reach(displacement: np.ndarray) -> tuple[float, float]:
    """Smallest displacement and largest one reached along a path."""
    return float(displacement[0]), float(np.max(displacement))


# -- the fitted values -------------------------------------------------------

@dataclass
class _Variable:
    """A fitted value and its optimisation variable (log, or units of its bounds)."""

    path: str
    lo: float
    hi: float

    @property
    def log(self) -> bool:
        return self.lo > 0.0

    def to_z(self, x: float) -> float:
        return math.log(x) if self.log else (x - self.lo) / (self.hi - self.lo)

    def to_x(self, z: float) -> float:
        if self.log:
            return min(max(math.exp(z), self.lo), self.hi)
        return self.lo + z * (self.hi - self.lo)

    def dx_dz(self, x: float) -> float:
        return x if self.log else self.hi - self.lo

    @property
    def z_bounds(self) -> tuple[float, float]:
        return self.to_z(self.lo), self.to_z(self.hi)

    def step(self, z: float, rel: float) -> float:
        """Forward step of the variable: a relative change ``rel`` of the value."""
        if self.log:
            return rel
        x = self.to_x(z)
        return rel * max(abs(x), 1e-3 * (self.hi - self.lo)) / (self.hi - self.lo)

    def start(self) -> float:
        """Geometric mean of the bounds (arithmetic unless both are positive)."""
        return math.sqrt(self.lo * self.hi) if self.log else 0.5 * (self.lo + self.hi)


def _variables(fit: Mapping[str, Any]) -> list[_Variable]:
    if not isinstance(fit, Mapping) or not fit:
        raise ValueError("fit: give the fitted values as {dotted.path: (lo, hi)}")
    out = []
    for path, b in fit.items():
        if not isinstance(path, str) or not path.strip():
            raise ValueError(f"fit: {path!r} is not a dotted scene path")
        try:
            lo, hi = (float(v) for v in b)
        except (TypeError, ValueError):
            raise ValueError(f"fit: {path}: bounds must be two numbers (lo, hi), got {b!r}") \
                from None
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"fit: {path}: bounds must be finite, got ({lo}, {hi})")
        if lo >= hi:
            raise ValueError(f"fit: {path}: lower bound {lo} must be below the upper {hi}")
        out.append(_Variable(path, lo, hi))
    return out


def _scene_value(data: Any, path: str) -> float | None:
    """The number at a dotted path of scene data, or None."""
    node = data
    for part in path.split("."):
        if isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        return None
    return float(node) if math.isfinite(node) else None


def _scene_data(scene: Any) -> Any:
    if isinstance(scene, (str, Path)):
        from ..scene import load_scene

        return json.loads(load_scene(scene).text)
    if isinstance(scene, Mapping):
        return scene
    return None


def _load(scene: Any, params: Mapping[str, Any]) -> Any:
    from ..scene import load_scene, scene_from_dict
    from .study import override_text

    if isinstance(scene, (str, Path)):
        return load_scene(scene, override_text(params))
    return scene_from_dict(dict(scene), Path.cwd(), "scene", override_text(params))


def _check_scene(scene: Any, params: dict[str, float]) -> None:
    """Load the scene with each fitted value, then all: refused paths, no curve."""
    from ..scene import SceneError

    if not isinstance(scene, (str, Path, Mapping)):
        return
    try:
        _load(scene, {})
    except SceneError as err:
        raise ValueError(" ".join(str(err).split())) from None
    for path, value in params.items():
        try:
            _load(scene, {path: value})
        except SceneError as err:
            raise ValueError(f"fit: {path}: the scene refuses it: "
                             f"{' '.join(str(err).split())}") from None
    try:
        sc = _load(scene, params)
    except SceneError as err:
        raise ValueError(f"fit: the start values together: {' '.join(str(err).split())}") \
            from None
    if sc.curve is None:
        raise ValueError("the scene has no force-displacement curve (give it a [curve] table "
                         "or one support with a prescribed displacement)")


# -- evaluations -------------------------------------------------------------

class _Budget(Exception):
    """The evaluations allowed are used up."""


class _Stop(Exception):
    """The fit cannot go on (a Jacobian column fails both ways)."""


class _Done(Exception):
    """The remaining step is within a tenth of the standard errors: converged."""

    def __init__(self, z: np.ndarray, remaining: float) -> None:
        super().__init__()
        self.z = z
        self.remaining = remaining


@contextmanager
def local_client(workers: int) -> Iterator[Any]:
    """A ``dask.distributed`` client of a local cluster of ``workers`` processes.

    The cluster of :func:`skfem_reissner.apps.sweep.local_cluster`: one thread
    per process, one numba / BLAS thread in each; closed on exit.

    Examples
    --------
    >>> with local_client(1) as client:  # doctest: +SKIP
    ...     client.submit(sum, [1, 2]).result()
    3
    """
    from distributed import Client

    from .sweep import local_cluster

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def _cores() -> int:
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not Linux
        return max(os.cpu_count() or 1, 1)


def _failed(params: Mapping[str, Any], message: str) -> Evaluation:
    return Evaluation({**dict(params), "status": "failed", "message": message}, None)


class _Runs:
    """Evaluations of the scene (serial or on a client), counted and cached."""

    def __init__(self, scene: Any, client: Any, limit: int) -> None:
        self.scene = scene
        self.client = client
        self.limit = limit
        self.count = 0
        self.cache: dict[tuple[float, ...], Evaluation] = {}

    def run(self, sets: list[dict[str, float]]) -> list[Evaluation]:
        keys = [tuple(p.values()) for p in sets]
        todo = [i for i, k in enumerate(keys) if k not in self.cache]
        todo = [i for j, i in enumerate(todo) if keys[i] not in {keys[t] for t in todo[:j]}]
        if self.count + len(todo) > self.limit:
            raise _Budget
        self.count += len(todo)
        if self.client is None or len(todo) == 0:
            done = [evaluate(self.scene, sets[i]) for i in todo]
        else:
            futures = self.client.map(evaluate_on_one_thread, [self.scene] * len(todo),
                                      [sets[i] for i in todo], pure=False, retries=1)
            done = []
            for i, fut in zip(todo, futures):
                try:
                    done.append(fut.result())
                except Exception as err:  # noqa: BLE001 - a worker lost: a failed run
                    done.append(_failed(sets[i], f"task failed: {type(err).__name__}: {err}"))
        for i, ev in zip(todo, done):
            self.cache[keys[i]] = ev
        return [self.cache[k] for k in keys]


# -- the result --------------------------------------------------------------

@dataclass
class CalibrationResult:
    """The outcome of :func:`calibrate`.

    Attributes
    ----------
    parameters : dict of str to float
        The fitted values by dotted path (within their bounds).
    ci95 : dict of str to (float, float)
        95 % confidence intervals from the Jacobian at the fitted values
        (``(-inf, inf)`` for a value the curve does not determine).
    cost : float
        Half the sum of the squared residuals (forces relative to the
        measured peak force) at the fitted values.
    evaluations : int
        Runs of the scene, the start and every Jacobian column included.
    converged : bool
        Whether the least-squares iteration met its tolerances.
    message : str
        Why it stopped.
    measured : tuple of ndarray
        The measured ``(displacement, force)``.
    fitted : tuple of ndarray
        The measured displacements and the computed force there at the
        fitted values.
    path : tuple of ndarray or None
        The computed ``(displacement, force)`` along the whole path at the
        fitted values.
    files : dict of str to Path
        Files written (``json``, ``csv``, ``png``) with ``output``.
    """

    parameters: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    cost: float
    evaluations: int
    converged: bool
    message: str
    measured: tuple[np.ndarray, np.ndarray]
    fitted: tuple[np.ndarray, np.ndarray]
    path: tuple[np.ndarray, np.ndarray] | None = None
    files: dict[str, Path] = field(default_factory=dict)

    def summary(self) -> str:
        """The fitted values with their 95 % intervals, one per line.

        Examples
        --------
        >>> r = CalibrationResult({"k": 1.5e5}, {"k": (1.4e5, 1.6e5)}, 1e-4, 12, True,
        ...                       "done", (np.zeros(5), np.zeros(5)), (np.zeros(5), np.zeros(5)))
        >>> print(r.summary())
        k = 150000  (95 %: 140000 .. 160000)
        """
        return "\n".join(f"{p} = {v:.6g}  (95 %: {self.ci95[p][0]:.6g} .. "
                         f"{self.ci95[p][1]:.6g})" for p, v in self.parameters.items())


def _intervals(variables: list[_Variable], x: list[float], jac: np.ndarray, cost: float,
               m: int) -> dict[str, tuple[float, float]]:
    from scipy.stats import t as student

    n = len(variables)
    dof = m - n
    inf = (-math.inf, math.inf)
    if jac is None or dof < 1 or not np.all(np.isfinite(jac)):
        return {v.path: inf for v in variables}
    jx = jac / np.array([v.dx_dz(xi) for v, xi in zip(variables, x)])[None, :]
    s2 = 2.0 * cost / dof
    _, sv, vt = np.linalg.svd(jx, full_matrices=False)
    good = sv > sv[0] * 1e-12 if sv.size and sv[0] > 0 else np.zeros(sv.shape, bool)
    var = np.full(n, math.inf)
    # a value touched by a direction the curve does not see is not determined
    unseen = np.any(np.abs(vt[~good]) > 1e-12, axis=0) if np.any(~good) else np.zeros(n, bool)
    cov = (vt[good].T / sv[good] ** 2) @ vt[good] * s2
    var[~unseen] = np.diag(cov)[~unseen]
    half = student.ppf(0.975, dof) * np.sqrt(var)
    return {v.path: (float(xi - h), float(xi + h)) for v, xi, h in zip(variables, x, half)}



#: A fit has converged when the Gauss-Newton step that remains is at most this
#: many standard errors of the fitted values (see :func:`_remaining_step`).
REMAINING = 0.1


def _remaining_step(jac: np.ndarray, r: np.ndarray, at_bound: np.ndarray, m: int) -> float:
    """The largest component of the Gauss-Newton step from ``r``, in standard errors.

    The step ``-J^+ r``, each component divided by its standard error
    ``sqrt(s^2 (J^T J)^-1_jj)``, ``s^2 = 2 cost / (m - n)``. A value at a
    bound (``at_bound`` -1 at the lower, 1 at the upper one) whose step
    points out of the bounds is held there and the step taken over the
    others. At a minimum of a smooth least-squares problem it vanishes; a
    tenth of a standard error changes nothing the intervals can tell. 0 where
    it cannot be formed (no residual left, no degree of freedom).
    """
    dof = m - jac.shape[1]
    cost2 = float(r @ r)
    if dof < 1 or cost2 == 0.0 or not np.all(np.isfinite(jac)):
        return 0.0
    at_bound = np.asarray(at_bound)

    def step_over(free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        full = np.zeros(free.size)
        se = np.zeros(free.size)
        if not np.any(free):
            return full, se
        u, sv, vt = np.linalg.svd(jac[:, free], full_matrices=False)
        good = sv > (sv[0] * 1e-12 if sv.size and sv[0] > 0 else np.inf)
        if np.any(good):
            full[free] = -(vt[good].T / sv[good]) @ (u[:, good].T @ r)
            se[free] = np.sqrt(np.diag((vt[good].T / sv[good] ** 2) @ vt[good]) * cost2 / dof)
        return full, se

    step, se = step_over(np.ones(jac.shape[1], bool))
    free = ~((at_bound < 0) & (step < 0) | (at_bound > 0) & (step > 0))
    if not np.all(free):
        step, se = step_over(free)
    seen = free & (se > 0)
    return float(np.max(np.abs(step[seen]) / se[seen])) if np.any(seen) else 0.0

def _json_number(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _write(result: CalibrationResult, folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    files = {}
    doc = {"parameters": {p: {"value": v, "ci95": [_json_number(c) for c in result.ci95[p]]}
                          for p, v in result.parameters.items()},
           "cost": _json_number(result.cost), "evaluations": result.evaluations,
           "converged": result.converged, "message": result.message}
    files["json"] = folder / FIT_JSON
    files["json"].write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    files["csv"] = folder / FIT_CSV
    with open(files["csv"], "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["displacement", "force", "fitted_force"])
        for u, f, g in zip(result.measured[0], result.measured[1], result.fitted[1]):
            w.writerow([repr(float(u)), repr(float(f)), repr(float(g))])
    png = _plot(result, folder / FIT_PNG)
    if png is not None:
        files["png"] = png
    return files


def _plot(result: CalibrationResult, path: Path) -> Path | None:
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        log.info("matplotlib is not installed: %s not written", path)
        return None
    u, f = result.measured
    g = result.fitted[1]
    fig = Figure(figsize=(6.4, 6.0))
    FigureCanvasAgg(fig)
    ax, ar = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(u, f, "o", ms=3, color="k", label="measured")
    if result.path is not None:
        ax.plot(*result.path, "-", lw=0.8, color="0.6", label="computed path")
    ax.plot(u, g, "-", color="C3", label="fitted")
    ax.set_ylabel("force")
    ax.legend(loc="best", fontsize="small")
    ax.set_title("; ".join(f"{p} = {v:.4g}" for p, v in result.parameters.items()),
                 fontsize="small")
    ar.plot(u, g - f, ".-", ms=3, color="C3")
    ar.axhline(0.0, color="0.5", lw=0.5)
    ar.set_xlabel("displacement")
    ar.set_ylabel("fitted - measured")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return path


# -- the fit -----------------------------------------------------------------

def _measured(measured: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(measured, (str, Path)):
        return read_measured(measured)
    if isinstance(measured, Sequence) and not isinstance(measured, str) \
            and len(measured) == 2:
        return _finite_pair(measured[0], measured[1], "measured")
    raise ValueError("measured: give a CSV file (displacement,force) or a pair of arrays "
                     f"(displacement, force), got {type(measured).__name__}")


def _start(variables: list[_Variable], scene: Any, x0: Mapping[str, Any] | None) -> list[float]:
    x0 = dict(x0 or {})
    unknown = [k for k in x0 if k not in {v.path for v in variables}]
    if unknown:
        raise ValueError(f"x0: {unknown[0]} is not a fitted value")
    data = _scene_data(scene) if any(v.path not in x0 for v in variables) else None
    out = []
    for v in variables:
        if v.path in x0:
            try:
                x = float(x0[v.path])
            except (TypeError, ValueError):
                raise ValueError(f"x0: {v.path}: {x0[v.path]!r} is not a number") from None
            if not math.isfinite(x):
                raise ValueError(f"x0: {v.path}: {x} is not finite")
        else:
            own = _scene_value(data, v.path) if data is not None else None
            x = own if own is not None else v.start()
        if not v.lo <= x <= v.hi:
            log.info("start value %s = %g clipped into [%g, %g]", v.path, x, v.lo, v.hi)
        x = min(max(x, v.lo), v.hi)
        # strictly inside: the trust region method starts from interior points
        z = v.to_z(x)
        zl, zh = v.z_bounds
        gap = 1e-6 * (zh - zl)
        out.append(v.to_x(min(max(z, zl + gap), zh - gap)))
    return out


def _scene_argument(scene: Any) -> Any:
    if isinstance(scene, (str, Path)):
        return str(Path(scene).absolute())
    return scene


def calibrate(scene: str | Path | Mapping[str, Any] | Callable[..., Mapping[str, Any]],
              measured: str | Path | tuple[Any, Any], fit: Mapping[str, tuple[float, float]],
              *, client: Any = None, workers: int | None = None, scheduler: str | None = None,
              output: str | Path | None = None, x0: Mapping[str, float] | None = None,
              max_evaluations: int = 60, rel_step: float = 1e-4) -> CalibrationResult:
    """Fit scene values to a measured force--displacement curve.

    Bounded non-linear least squares (trust region reflective) on the
    residuals computed minus measured force at the measured displacements,
    relative to the measured peak force; the computed path is read as a
    displacement-controlled test sees it, a sudden drop branch by branch
    (:func:`branch_forces`, see :mod:`skfem_reissner.apps.calibrate`). It has
    converged when the least-squares tolerances are met and the
    Gauss-Newton step that remains is at most a tenth of the values'
    standard errors (else it stopped at a kink and says so).

    Parameters
    ----------
    scene : str, Path, dict or callable
        As :func:`skfem_reissner.apps.study.evaluate` takes it; its curve is the
        scene's ``[curve]`` (or the default one).
    measured : str, Path or (array_like, array_like)
        A CSV file with columns ``displacement`` and ``force``, or the two
        arrays; sign and units as the scene's curve; at least 5 points.
    fit : mapping of str to (float, float)
        The fitted values: dotted scene path to ``(lo, hi)`` bounds.
    client : distributed.Client or False, optional
        Runs on this client's cluster (not closed); ``False`` runs serially.
    workers : int, optional
        Processes of a local cluster started for the fit (:func:`local_client`)
        when neither ``client`` nor ``scheduler`` is given; ``0`` runs
        serially in this process. Default: one per fitted value, at most one
        per core (serially when that is one).
    scheduler : str, optional
        Address of a running scheduler (``"tcp://host:port"``).
    output : str or Path, optional
        Folder for ``fit.json``, ``fit.csv`` and ``fit.png``.
    x0 : mapping of str to float, optional
        Start values; default the scene's own values, else the geometric
        mean of the bounds (the middle for bounds that are not positive).
        Clipped into the bounds.
    max_evaluations : int
        Most runs of the scene, the start and the Jacobian columns included;
        the fit stops (not converged) with the best values so far.
    rel_step : float
        Relative step of the forward differences.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ValueError
        Before anything is fitted, in one line: a bad measured curve, bad
        bounds, a path the scene refuses, a scene without a curve, measured
        displacements outside those the scene reaches at the start values.

    Examples
    --------
    A callable stands in for a scene (its keyword arguments are the fitted
    values):

    >>> def bond(k, d0):
    ...     u = np.linspace(0.0, 0.3, 31)
    ...     return {"curve": (u, k * u * 0.5 * (1 - np.tanh((u - d0) / 0.02)))}
    >>> u, f = bond(1300.0, 0.065)["curve"]
    >>> r = calibrate(bond, (u, f), {"k": (500, 5000), "d0": (0.02, 0.2)}, workers=0,
    ...               x0={"k": 1000.0, "d0": 0.05})
    >>> r.converged, round(r.parameters["k"], 3), round(r.parameters["d0"], 6)
    (True, 1300.0, 0.065)
    """
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) \
            or max_evaluations < 1:
        raise ValueError(f"max_evaluations must be an integer >= 1, got {max_evaluations!r}")
    if not (isinstance(rel_step, (int, float)) and 0.0 < rel_step < 0.1):
        raise ValueError(f"rel_step must be a number in (0, 0.1), got {rel_step!r}")
    mu, mf = _measured(measured)
    variables = _variables(fit)
    if mu.size <= len(variables):
        raise ValueError(f"measured: {mu.size} points for {len(variables)} fitted values; "
                         "give more points than values")
    scale = float(np.max(np.abs(mf)))
    if scale == 0.0:
        raise ValueError("measured: the force is zero everywhere")
    x_start = _start(variables, scene, x0)
    params0 = {v.path: x for v, x in zip(variables, x_start)}
    _check_scene(scene, params0)
    given = [client is not None and client is not False, bool(workers), scheduler is not None]
    if sum(given) > 1:
        raise ValueError("give one of client, workers and scheduler")
    serial = client is False or workers == 0
    if not serial and client is None and scheduler is None and workers is None:
        workers = min(len(variables), _cores())
        serial = workers <= 1
    if serial:
        return _fit(_scene_argument(scene), None, variables, x_start, mu, mf, scale,
                    max_evaluations, rel_step, output)
    if client is not None:
        return _fit(_scene_argument(scene), client, variables, x_start, mu, mf, scale,
                    max_evaluations, rel_step, output)
    if scheduler is not None:
        from distributed import Client

        with Client(scheduler) as remote:
            return _fit(_scene_argument(scene), remote, variables, x_start, mu, mf, scale,
                        max_evaluations, rel_step, output)
    with local_client(workers) as local:
        return _fit(_scene_argument(scene), local, variables, x_start, mu, mf, scale,
                    max_evaluations, rel_step, output)


def _fit(scene: Any, client: Any, variables: list[_Variable], x_start: list[float],
         mu: np.ndarray, mf: np.ndarray, scale: float, max_evaluations: int,
         rel_step: float, output: str | Path | None) -> CalibrationResult:
    from scipy.optimize import least_squares

    runs = _Runs(scene, client, max_evaluations)
    lo_u, hi_u = float(np.min(mu)), float(np.max(mu))
    tol = 1e-6 * max(hi_u - lo_u, abs(hi_u), abs(lo_u))

    def params(z: np.ndarray) -> dict[str, float]:
        return {v.path: v.to_x(float(zi)) for v, zi in zip(variables, z)}

    def residual(ev: Evaluation) -> np.ndarray | None:
        if ev.curve is None or len(ev.curve[0]) == 0:
            return None
        u, f = ev.curve
        first, last = _reach(u)
        if lo_u < first - tol or hi_u > last + tol:
            return None
        peak = (float(ev.row.get("displacement_at_peak", math.nan)),
                float(ev.row.get("peak_force", math.nan)))
        return (branch_forces(u, f, mu, mf, peak) - mf) / scale

    start = runs.run([params(np.array([v.to_z(x) for v, x in zip(variables, x_start)]))])[0]
    if start.curve is None or len(start.curve[0]) == 0:
        why = start.row.get("message") or "no force-displacement curve"
        raise ValueError(f"the scene gives no curve at the start values: {why}")
    first, last = _reach(start.curve[0])
    if lo_u < first - tol or hi_u > last + tol:
        raise ValueError(f"measured: displacements {lo_u:g} .. {hi_u:g} outside those the "
                         f"scene's curve reaches at the start values ({first:g} .. {last:g})")
    r_start = residual(start)
    penalty = 10.0 * max(1.0, float(np.max(np.abs(r_start))))
    z0 = np.array([v.to_z(x) for v, x in zip(variables, x_start)])
    zlo = np.array([v.z_bounds[0] for v in variables])
    zhi = np.array([v.z_bounds[1] for v in variables])
    state: dict[str, Any] = {"z": None, "jac": None}

    best: dict[str, Any] = {"z": z0.copy(), "cost": 0.5 * float(r_start @ r_start)}

    def fun(z: np.ndarray) -> np.ndarray:
        r = residual(runs.run([params(z)])[0])
        if r is None:
            # a run that fails or stops short is a step the trust region rejects
            return np.full(mu.size, penalty)
        cost = 0.5 * float(r @ r)
        if cost < best["cost"]:
            best["z"], best["cost"] = z.copy(), cost
        return r

    def jac(z: np.ndarray) -> np.ndarray:
        n = len(variables)
        steps = np.array([v.step(float(zi), rel_step) for v, zi in zip(variables, z)])
        steps = np.where(z + steps > zhi, -steps, steps)
        sets = [params(z)]
        for j in range(n):
            zj = z.copy()
            zj[j] += steps[j]
            sets.append(params(zj))
        evs = runs.run(sets)
        base = residual(evs[0])
        if base is None:
            raise _Stop(f"the scene fails at {_describe(sets[0])}: "
                        f"{evs[0].row.get('message', '')}")
        cols = [residual(ev) for ev in evs[1:]]
        again = [j for j in range(n) if cols[j] is None]
        if again:
            back = []
            for j in again:
                steps[j] = -steps[j]
                zj = z.copy()
                zj[j] += steps[j]
                back.append(params(zj))
            for j, ev in zip(again, runs.run(back)):
                cols[j] = residual(ev)
                if cols[j] is None:
                    raise _Stop(f"the scene fails both ways from {_describe(sets[0])} in "
                                f"{variables[j].path}: {ev.row.get('message', '')}")
        J = np.column_stack([(c - base) / h for c, h in zip(cols, steps)])
        state["z"], state["jac"] = z.copy(), J
        if stop_early:
            # a value at a bound whose step points out of the bounds is held there
            span = zhi - zlo
            active = np.where(z <= zlo + 1e-10 * span, -1, np.where(z >= zhi - 1e-10 * span, 1, 0))
            remaining = _remaining_step(J, base, active, mu.size)
            if 2.0 * float(base @ base) > 1e-16 * base.size and remaining <= REMAINING:
                raise _Done(z.copy(), remaining)
        return J

    converged = False
    stop_early = True
    try:
        res = least_squares(fun, z0, jac=jac, bounds=(zlo, zhi), method="trf", x_scale=1.0,
                            ftol=1e-8, xtol=1e-8, gtol=1e-8, max_nfev=max_evaluations)
        z_best = res.x
        converged = bool(res.status > 0)
        message = str(res.message)
        # a step that stops moving at a kink of the curve's dependence on the
        # values (a drop passing a measured point) is not a minimum: the
        # Gauss-Newton step from there is then not small against the values'
        # standard errors
        remaining = _remaining_step(res.jac, res.fun, res.active_mask, mu.size)
        if converged and 2.0 * res.cost > 1e-16 * res.fun.size and remaining > REMAINING:
            converged = False
            message = (f"the fit stopped where the curve does not depend smoothly on the "
                       f"values (a Gauss-Newton step of {remaining:.2g} standard errors "
                       f"remains after '{message}'): not a minimum; start closer (e.g. from "
                       f"the best row of a sweep), fit fewer values or follow the path "
                       f"with a constant arc length")
        if state["z"] is None or not np.array_equal(state["z"], z_best):
            stop_early = False
            try:
                jac(z_best)
            except (_Budget, _Stop):
                state["jac"] = None
    except _Done as done:
        # statistically converged: further steps move the values by less than
        # a tenth of their standard errors
        z_best = done.z
        converged = True
        message = (f"the remaining Gauss-Newton step is {done.remaining:.2g} standard errors "
                   f"of the values (at most {REMAINING:g})")
    except (_Budget, _Stop) as err:
        # the lowest cost seen; its intervals from the latest Jacobian (near it)
        z_best = best["z"]
        message = (f"stopped after {runs.count} evaluations (max_evaluations) with the "
                   f"best values so far: raise max_evaluations, start closer (e.g. from "
                   f"the best row of a sweep) or fit fewer values"
                   if isinstance(err, _Budget) else str(err))
    final = runs.cache[tuple(params(z_best).values())]
    r_best = residual(final)
    x_best = [v.to_x(float(zi)) for v, zi in zip(variables, z_best)]
    if r_best is None:
        fitted = np.full(mu.shape, np.nan)
        cost = math.inf
    else:
        fitted = mf + r_best * scale
        cost = 0.5 * float(r_best @ r_best)
    ci = _intervals(variables, x_best, state["jac"], cost, mu.size)
    out = CalibrationResult(
        parameters={v.path: x for v, x in zip(variables, x_best)}, ci95=ci, cost=cost,
        evaluations=runs.count, converged=converged, message=message,
        measured=(mu.copy(), mf.copy()), fitted=(mu.copy(), fitted),
        path=final.curve)
    log.info("calibration: %s after %d evaluations, cost %.3g", message, runs.count, cost)
    if output is not None:
        out.files = _write(out, Path(output))
    return out


def _describe(params: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in params.items())


# -- the command line --------------------------------------------------------

def parse_fit(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``--fit PATH=LO:HI`` items as the ``fit`` of :func:`calibrate`.

    Examples
    --------
    >>> parse_fit(["interfaces.0.law.k=5e4:5e5", "interfaces.0.law.d0=0.02:0.12"])
    {'interfaces.0.law.k': (50000.0, 500000.0), 'interfaces.0.law.d0': (0.02, 0.12)}
    >>> parse_fit(["interfaces.0.law.k=5e4"])
    Traceback (most recent call last):
    ...
    ValueError: --fit interfaces.0.law.k=5e4: write PATH=LO:HI (two numbers)
    """
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        path, eq, text = item.partition("=")
        path = path.strip()
        parts = text.split(":")
        if not eq or not path or len(parts) != 2:
            raise ValueError(f"--fit {item}: write PATH=LO:HI (two numbers)")
        try:
            lo, hi = float(parts[0]), float(parts[1])
        except ValueError:
            raise ValueError(f"--fit {item}: LO and HI must be numbers") from None
        if path in out:
            raise ValueError(f"--fit {item}: {path} is given twice")
        out[path] = (lo, hi)
    return out


def add_calibrate_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``skfem-reissner calibrate`` (for :func:`calibrate_main`).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_calibrate_arguments(p)
    >>> a = p.parse_args(["s.toml", "m.csv", "--fit", "interfaces.0.law.k=5e4:5e5"])
    >>> a.scene, a.measured, a.fit, a.workers, a.scheduler, a.output, a.max_evaluations
    ('s.toml', 'm.csv', ['interfaces.0.law.k=5e4:5e5'], None, None, None, 60)
    """
    parser.add_argument("scene", help="the scene file (TOML)")
    parser.add_argument("measured", help="the measured curve: CSV with columns "
                                         "displacement,force")
    parser.add_argument("--fit", action="append", default=[], metavar="PATH=LO:HI",
                        help="a fitted scene value and its bounds, e.g. "
                             "interfaces.0.law.k=5e4:5e5 (repeat for more values)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="processes of the local cluster (0: in this process; default "
                             "one per fitted value, at most one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on a running dask cluster, e.g. tcp://host:8786")
    parser.add_argument("-o", "--output", default=None, metavar="DIR",
                        help="output folder (default: out/calibrate_<scene stem>)")
    parser.add_argument("--max-evaluations", type=int, default=60, metavar="N",
                        help="most runs of the scene (default 60)")


def calibrate_main(args: argparse.Namespace) -> int:
    """Run ``skfem-reissner calibrate``: 0 converged, 1 not, 2 bad input (one line on stderr).

    Examples
    --------
    >>> p = argparse.ArgumentParser()
    >>> add_calibrate_arguments(p)
    >>> import contextlib
    >>> with contextlib.redirect_stderr(sys.stdout):
    ...     calibrate_main(p.parse_args(["s.toml", "m.csv"]))
    skfem-reissner calibrate: give at least one --fit PATH=LO:HI
    2
    """
    def fail(text: str, code: int) -> int:
        print(f"skfem-reissner calibrate: {' '.join(str(text).split())}", file=sys.stderr)
        return code

    scene = Path(args.scene)
    try:
        if not args.fit:
            raise ValueError("give at least one --fit PATH=LO:HI")
        fit = parse_fit(args.fit)
        if args.workers is not None and args.workers < 0:
            raise ValueError(f"--workers must be >= 0, got {args.workers}")
        if args.workers is not None and args.scheduler is not None:
            raise ValueError("give --workers or --scheduler, not both")
        if args.max_evaluations < 1:
            raise ValueError(f"--max-evaluations must be >= 1, got {args.max_evaluations}")
    except ValueError as err:
        return fail(str(err), 2)
    output = Path(args.output) if args.output else Path("out") / f"calibrate_{scene.stem}"
    try:
        result = calibrate(scene, args.measured, fit, workers=args.workers,
                           scheduler=args.scheduler, output=output,
                           max_evaluations=args.max_evaluations)
    except ValueError as err:
        return fail(str(err), 2)
    except (OSError, TimeoutError) as err:
        return fail(f"could not run the calibration: {type(err).__name__}: {err}", 1)
    state = "converged" if result.converged else "not converged"
    print(f"calibrate {scene.name}: {state} after {result.evaluations} evaluations, "
          f"cost {result.cost:.3g} ({result.message})")
    for line in result.summary().splitlines():
        print(f"  {line}")
    print(f"results in {output / FIT_JSON}")
    return 0 if result.converged else 1



make_callable(__name__)  # sr.calibrate(scene, measured, fit) calls calibrate()
