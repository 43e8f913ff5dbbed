"""The adhesive shear test: two bonded beams pulled apart (the package's main job).

Two beams overlap over a bonded length and are held together by the tanh
adhesive between their facing surfaces. The lower beam is clamped at its far
end (x = 0); the upper beam is gripped at its far end and pulled along x by
an imposed displacement (displacement control, followed by arc length so
that snap-backs are traced). The output is the force-displacement curve of
both beams, the gap and traction along the bond at every step and the
deformed layers; after the bond breaks both beams are back in their
initial shape (the law is elastic).

Units are consistent but free; the defaults read as mm, N and MPa:
aluminium adherends 50 x 25 x 2, a 25 mm overlap.
"""

from __future__ import annotations

import csv
import io
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import _checks
from ..beam.section import Section
from ..interface.laws import TanhAdhesive, TanhDamage
from ..mesh.meshes import line_mesh
from ..model import Beam, Model
from ..post.recorders import Recorder
from ..runs import OutputError, RunSpec, RunWriter, _atomic_write_bytes
from ..solvers.newton import StepObserver
from ..solvers.path import solve_path
from ..solvers.result import Result

__all__ = ["ShearCurveRecorder", "ShearTest", "ShearTestResult", "build_shear_test",
           "refine_shear_test", "run_shear_test", "shear_test_result", "shear_test_spec",
           "write_shear_test"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ShearTest:
    """Parameters of the shear test (defaults: mm, N, MPa).

    Attributes
    ----------
    length : float
        Length of each beam.
    overlap : float
        Bonded overlap length.
    width, thickness : float
        Rectangular section (width along G2 = y, thickness along G3 = z).
    E, nu : float
        Adherend Young's modulus and Poisson ratio.
    k : float
        Initial adhesive stiffness per unit length (force / length^2), equal
        in all directions so that the bond has a potential.
    d0, w : float
        Adhesive break distance and transition width of
        ``s(d) = 1/2 [1 - tanh((d - d0) / w)]``.
    pull : float
        Imposed displacement of the grip at the end of the test.
    nelems : int
        Elements per beam (of the first meshes with ``tol``).
    order : int
        Gauss points per element on the bond.
    irreversible : bool
        Use the damage variant of the law (largest distance reached).
    initial_increment, max_arc_length, max_steps
        Arc-length controls (see :class:`skfem_reissner.ArcLengthSettings`).
    tol : float or None
        Refine the meshes until the estimated error of the peak force
        (:attr:`ShearTestResult.peak_error`), relative to the peak force, is
        at most ``tol`` and reliable: each round follows the whole path,
        estimates at the peak and splits the elements that carry the largest
        share of the peak force's error (the estimated traction errors of
        their bond points times the points' weights; bulk marking,
        :mod:`skfem_reissner.solvers.adaptive`), so the meshes are graded towards
        the bond ends and the adhesive's process zone. Raises :class:`~skfem_reissner.ToleranceNotMet` or
        :class:`~skfem_reissner.UnreliableEstimate` when it cannot.
    max_rounds, max_elements : int
        The budget of ``tol``: refinements, and elements of both beams
        together (:class:`~skfem_reissner.RefinementSettings`).
    """

    length: float = 50.0
    overlap: float = 25.0
    width: float = 25.0
    thickness: float = 2.0
    E: float = 7.0e4
    nu: float = 0.33
    k: float = 1.25e5
    d0: float = 0.05
    w: float = 0.02
    pull: float = 1.0
    nelems: int = 100
    order: int = 2
    irreversible: bool = False
    initial_increment: float = 0.01
    max_arc_length: float = 2.0
    max_steps: int = 3000
    tol: float | None = None
    max_rounds: int = 10
    max_elements: int = 20_000

    def __post_init__(self) -> None:
        for name in ("length", "overlap", "width", "thickness", "E", "k", "d0", "w", "pull",
                     "initial_increment", "max_arc_length"):
            object.__setattr__(self, name, _checks.real(f"ShearTest: {name}", getattr(self, name),
                                                        positive=True))
        object.__setattr__(self, "nu", _checks.real("ShearTest: nu", self.nu))
        if not -1.0 < self.nu < 0.5:
            raise _checks.InputError(f"ShearTest: nu must lie in (-1, 0.5), got {self.nu}")
        if self.tol is not None:
            from ..solvers.adaptive import check_tol

            object.__setattr__(self, "tol", check_tol("ShearTest: tol", self.tol))
        for name, low in (("nelems", 2), ("order", 1), ("max_steps", 1), ("max_rounds", 0),
                          ("max_elements", 4)):
            object.__setattr__(self, name, _checks.integer(f"ShearTest: {name}",
                                                           getattr(self, name), minimum=low))
        object.__setattr__(self, "irreversible",
                           _checks.boolean("ShearTest: irreversible", self.irreversible))
        if self.overlap > self.length:
            raise _checks.InputError(
                f"ShearTest: overlap {self.overlap} exceeds the beam length {self.length}")


@dataclass
class ShearTestResult:
    """Result of :func:`run_shear_test`.

    Attributes
    ----------
    params : ShearTest
    result : Result
        The solver's converged path.
    lower, upper : Beam
    imposed : ndarray
        Imposed grip displacement at every step.
    force : ndarray
        Axial force: the pull of the clamp on the lower beam (positive in
        tension), at every step.
    force_grip : ndarray
        Axial force of the grip on the upper beam.
    lower_end, upper_start : ndarray
        Axial displacement of the lower beam's overlap end and of the upper
        beam's overlap end.
    located : list of LocatedPoint
        The extrema of the clamp force located between the path points
        (``result.located_extrema``; the limit points of the imposed
        displacement are in ``result.located_limits``).
    refinement : Refinement or None
        With ``ShearTest(tol=...)``: the rounds, the elements per beam and
        the final estimate (relative to the peak force); the meshes are
        ``lower.mesh`` and ``upper.mesh``.
    """

    params: ShearTest
    result: Result
    lower: Beam
    upper: Beam
    imposed: np.ndarray
    force: np.ndarray
    force_grip: np.ndarray
    lower_end: np.ndarray
    upper_start: np.ndarray
    located: list = field(default_factory=list)
    refinement: object = None
    _peak_estimate: object = field(default=None, repr=False)

    @property
    def peak_estimate(self):
        """Error estimate at the path point of the peak force (formed when first asked).

        An :class:`~skfem_reissner.solvers.estimates.ErrorEstimate` of the step with
        the largest clamp force: the model on meshes with pairs of elements
        merged, solved at that step's imposed displacement from its state
        (the adhesive's history carried to the coarse points).
        """
        if self._peak_estimate is None:
            from ..solvers.estimates import estimate_error

            self._peak_estimate = estimate_error(self.result, step=int(np.argmax(self.force)))
        return self._peak_estimate

    @property
    def peak_error(self) -> float:
        """Estimated discretisation error of the peak force (NaN if not available).

        The coarse model's clamp force at the imposed displacement of the
        fine peak, ``F_2h(u_h)``, against the fine peak ``F_h(u_h)``:
        ``(F_2h(u_h) - F_h(u_h)) / 3``. The coarse peak lies at another
        displacement, but the force is stationary at the peak, so taking it
        at the fine peak's displacement changes it only by the square of the
        peak's shift. Sign: fine value minus converged value. The step
        resolution of the path (the peak between path points) is not part
        of it.

        Examples
        --------
        >>> out = run_shear_test(ShearTest(nelems=24, pull=0.9))  # ends after the peak
        >>> bool(abs(out.peak_error) < 0.05 * out.peak[0])
        True
        >>> out.peak_error_reliable  # 24 elements do not resolve the bond's process zone
        False
        """
        est = self.peak_estimate
        if not est.available:
            return float("nan")
        return float(-est.reaction(self.lower, "start")[0])

    @property
    def peak_error_reliable(self) -> bool:
        """Whether the peak force's estimate is in the asymptotic range.

        The clamp force's differences on the next coarser pair of meshes
        (``4h`` against ``2h``) and on this pair (``2h`` against ``h``) must
        give an observed order between 1.5 and 3, and so must the positions
        (:attr:`~skfem_reissner.solvers.estimates.ErrorEstimate.reliable`).
        """
        est = self.peak_estimate
        nxt = est.next_coarser if est.available else None
        if nxt is None or not est.reliable:
            return False
        lower = nxt._model.beams[self.result.model.beams.index(self.lower)]
        p = est.order_of(self.peak_error, -nxt.reaction(lower, "start")[0])
        return p is not None and 1.5 <= p <= 3.0

    @property
    def peak(self) -> tuple[float, float]:
        """Peak force and the imposed displacement where it occurs.

        The largest force of the located maxima (between path points, to the
        path's ``locate_tol``) and of the path points themselves.
        """
        i = int(np.argmax(self.force))
        best = (float(self.force[i]), float(self.imposed[i]))
        for loc in self.located:
            if loc.kind == "maximum" and loc.value > best[0]:
                best = (float(loc.value), float(loc.load_factor * self.params.pull))
        return best

    @property
    def peak_located(self) -> bool:
        """Whether :attr:`peak` is a located maximum (not only a path point)."""
        i = int(np.argmax(self.force))
        return any(loc.kind == "maximum" and loc.located and loc.value >= self.force[i]
                   for loc in self.located)


def build_shear_test(p: ShearTest, meshes=None) -> tuple[Model, Beam, Beam]:
    """The model of the shear test.

    Parameters
    ----------
    p : ShearTest
        The test's parameters.
    meshes : tuple of two skfem.MeshLine1, optional
        Meshes of the lower and the upper beam instead of the uniform ones of
        ``p.nelems`` elements (graded meshes, say): each must run along its
        beam, the lower from ``(0, 0, 0)`` to ``(length, 0, 0)``, the upper
        from ``(x0, 0, thickness)`` to ``(x0 + length, 0, thickness)``,
        ``x0 = length - overlap``.

    Examples
    --------
    >>> model, lower, upper = build_shear_test(ShearTest(nelems=4))
    >>> len(model.beams), len(model.interfaces)
    (2, 1)
    """
    sec = Section.rectangle(width=p.width, height=p.thickness, E=p.E, nu=p.nu)
    n = int(p.nelems)
    x0 = p.length - p.overlap
    ends = (([0.0, 0.0, 0.0], [p.length, 0.0, 0.0]),
            ([x0, 0.0, p.thickness], [x0 + p.length, 0.0, p.thickness]))
    if meshes is None:
        meshes = tuple(line_mesh(a, b, n) for a, b in ends)
    elif not (isinstance(meshes, (tuple, list)) and len(meshes) == 2):
        raise _checks.InputError("build_shear_test: meshes must be a pair (lower, upper) of "
                                 f"line meshes, got {type(meshes).__name__}")
    for name, mesh, (a, b) in zip(("lower", "upper"), meshes, ends):
        p0, p1 = np.asarray(mesh.p)[:, 0], np.asarray(mesh.p)[:, -1]
        if not (np.allclose(p0, a, atol=1e-9 * p.length)
                and np.allclose(p1, b, atol=1e-9 * p.length)):
            raise _checks.InputError(
                f"build_shear_test: meshes: the {name} beam's mesh runs from {p0.tolist()} to "
                f"{p1.tolist()}; the shear test needs {a} to {b}")
    lower = Beam(meshes[0], sec, name="lower")
    upper = Beam(meshes[1], sec, name="upper")
    model = Model([lower, upper])
    model.clamp(lower, "start")
    model.prescribe(upper, "end", displacement=[p.pull, 0.0, 0.0], rotation=[0.0, 0.0, 0.0])
    law = (TanhDamage if p.irreversible else TanhAdhesive)(p.k, p.d0, p.w)
    h = p.thickness / 2
    model.interface(lower, upper, law, offset_a=[0.0, 0.0, h], offset_b=[0.0, 0.0, -h],
                    region=(x0, p.length), cutoff=0.1 * p.thickness, order=p.order,
                    name="adhesive")
    return model, lower, upper


def _monitor(pt) -> float:
    """The clamp force of a path point (the lower beam is the model's first)."""
    return -pt.reaction(pt.model.beams[0], "start")[0]


def _path(p: ShearTest, model: Model, progress=None, observer=None) -> Result:
    return solve_path(model, initial_increment=p.initial_increment,
                      max_arc_length=p.max_arc_length, max_steps=p.max_steps,
                      progress=progress, monitor=_monitor, observer=observer)


class _PastThePeak(StepObserver):
    """Stops a path once the clamp force has fallen to ``drop`` of its largest value
    (the peak and its neighbours are then on the path, and located)."""

    def __init__(self, drop: float = 0.9) -> None:
        self.drop, self.best = drop, 0.0

    def completed(self, result: Result, checkpoint) -> bool:
        force = -result.reaction(result.model.beams[0], "start")[0]
        self.best = max(self.best, force)
        return self.best > 0.0 and force < self.drop * self.best


def _force_indicators(result: Result, est) -> np.ndarray:
    """Per element: its bond points' share of the peak force's estimated error.

    The clamp force is the sum of the adhesive's tractions over the bond
    points times their weights, so its error is the sum of theirs: each
    element gathers ``weight |traction error|`` of the points it carries, on
    both layers. Elements without bond points get none (the force does not
    see the free parts' local errors directly; the position indicators of
    the free parts, large for the bending of the long free lengths, would
    draw the refinement away from the bond).
    """
    itf = result._compiled.interfaces[0]
    share = itf.weight * np.linalg.norm(est.interface(0)["traction"], axis=0)
    n = result.model.nelems
    eta = np.bincount(itf.elem_a, share, n)
    if not itf.foundation:
        eta += np.bincount(itf.elem_b, share, n)
    return eta


def refine_shear_test(p: ShearTest, progress=None) -> ShearTestResult:
    """The shear test refined until its peak-force estimate meets ``p.tol``.

    See :attr:`ShearTest.tol`; the result's ``refinement`` tells the rounds.
    The rounds follow the path until the force has fallen to 0.9 of the peak
    (the peak is then behind them and located; a round's path that fails
    after the force has fallen by 5 % keeps its peak); the final meshes
    follow the whole path.
    After the peak the bond breaks from the ends inwards over the whole
    overlap, where the peak's meshes may be coarse: a path that then stops
    (a jump, a closed loop) is returned as it is, with ``converged`` false
    and a warning, its peak unaffected.

    Examples
    --------
    >>> import skfem_reissner as sr
    >>> try:  # 24 elements per beam do not resolve the process zone, and no round is allowed
    ...     refine_shear_test(ShearTest(nelems=24, tol=1e-3, max_rounds=0))
    ... except sr.RefinementError as err:
    ...     print(type(err).__name__, err.refinement.rounds, err.refinement.elements)
    ToleranceNotMet 0 (24, 24)
    """
    from ..solvers.adaptive import Measure, RefinementSettings, refine_to_tolerance

    if p.tol is None:
        raise _checks.InputError("refine_shear_test: the ShearTest has no tol")
    model, _, _ = build_shear_test(p)
    scale = [float("nan")]

    def measure(result: Result) -> Measure:
        out = shear_test_result(p, result, result.model.beams[0], result.model.beams[1])
        peak = out.peak[0]
        scale[0] = peak
        est = out.peak_estimate
        step = int(np.argmax(out.force))
        if not est.available:
            return Measure(float("nan"), False, np.zeros(result.model.nelems), (step,),
                           est.reason)
        reliable = out.peak_error_reliable
        return Measure(abs(out.peak_error) / peak, reliable, _force_indicators(result, est),
                       (step,),
                       "" if reliable else "the observed orders of the peak force and the "
                       "positions at the peak are not both between 1.5 and 3", reading=peak)

    settings = RefinementSettings(max_rounds=p.max_rounds, max_elements=p.max_elements)
    def run(m: Model) -> Result:
        r = _path(p, m, progress, _PastThePeak())
        if not r.converged and not r.stopped:  # failed: after the peak is good enough
            force = np.array([-r.reaction(m.beams[0], "start", k)[0]
                              for k in range(len(r.states))])
            i = int(np.argmax(force))
            if 0 < i < len(force) - 1 and force[-1] < 0.95 * force[i]:
                log.info("round path stopped after the peak (%s): its peak is kept", r.message)
                r.stopped = True
        return r

    _, record = refine_to_tolerance(
        model, run, measure, p.tol, settings,
        scale=float("nan"), quantity="peak force", where="ShearTest", keep_model=True)
    record.scale = scale[0]
    result = _path(p, record.model, progress)
    if not result.converged:
        log.warning("shear test on the refined meshes stopped early: %s", result.message)
    out = shear_test_result(p, result, result.model.beams[0], result.model.beams[1])
    out.refinement = record
    return out


def _curves(result: Result, lower: Beam, upper: Beam, pull: float):
    n = len(result.load_factors)
    force = np.array([-result.reaction(lower, "start", s)[0] for s in range(n)])
    grip = np.array([result.reaction(upper, "end", s)[0] for s in range(n)])
    lower_end = np.array([result.displacements(lower, s)[0, -1] for s in range(n)])
    upper_start = np.array([result.displacements(upper, s)[0, 0] for s in range(n)])
    return result.load_factors * pull, force, grip, lower_end, upper_start


def run_shear_test(p: ShearTest | None = None, progress=None) -> ShearTestResult:
    """Run the shear test along the whole path (rise, peak, break, return).

    The clamp force is monitored: its maxima are located between the path
    points (:attr:`ShearTestResult.peak`), as are the limit points of the
    imposed displacement (``result.located_limits``). A path that jumps or
    goes round a closed loop stops with ``result.converged`` false and a
    message saying what to change.

    Examples
    --------
    >>> out = run_shear_test(ShearTest(nelems=24))
    >>> out.result.converged, bool(abs(out.force[-1]) < 1e-6 * out.peak[0])
    (True, True)
    """
    p = p or ShearTest()
    if not isinstance(p, ShearTest):
        raise _checks.InputTypeError(
            f"run_shear_test: p must be a ShearTest, got {type(p).__name__}")
    if p.tol is not None:
        return refine_shear_test(p, progress)
    model, lower, upper = build_shear_test(p)
    result = _path(p, model, progress)
    if not result.converged:
        log.warning("shear test stopped early: %s", result.message)
    return shear_test_result(p, result, lower, upper)


class ShearCurveRecorder(Recorder):
    """The shear test's curve, one row per path point (``curve.csv``).

    Columns: ``imposed_displacement`` (of the grip), ``force_clamp`` (the
    pull of the clamp on the lower beam, positive in tension),
    ``force_grip`` (the axial reaction of the grip), the axial displacements
    ``displacement_lower_overlap_end`` and ``displacement_upper_overlap_end``
    of both overlap ends, and ``newton_iterations``.

    Examples
    --------
    >>> model, lower, upper = build_shear_test(ShearTest(nelems=4))
    >>> ShearCurveRecorder(lower, upper, 1.0).header()[:4]
    ['step', 'load_factor', 'imposed_displacement', 'force_clamp']
    """

    name = "curve"

    def __init__(self, lower: Beam, upper: Beam, pull: float) -> None:
        self.lower, self.upper, self.pull = lower, upper, float(pull)

    def columns(self) -> list[str]:
        """The value columns."""
        return ["imposed_displacement", "force_clamp", "force_grip",
                "displacement_lower_overlap_end", "displacement_upper_overlap_end",
                "newton_iterations"]

    def values(self, result: Result, step: int) -> list[float]:
        """One path point."""
        return [float(result.load_factors[step] * self.pull),
                float(-result.reaction(self.lower, "start", step)[0]),
                float(result.reaction(self.upper, "end", step)[0]),
                float(result.displacements(self.lower, step)[0, -1]),
                float(result.displacements(self.upper, step)[0, 0]),
                int(result.iterations[step])]


def shear_test_spec(p: ShearTest, folder: str | Path, *, vtk: bool = True,
                    vtk_every: int = 1, vtk_steps="all", deformed: bool = False,
                    plot: bool = True, checkpoint_every: int = 10) -> RunSpec:
    """The shear test as a run (:func:`skfem_reissner.runs.execute`): streamed
    ``curve.csv`` and VTK series (FieldData: the imposed displacement and the
    clamp force), and at the end ``parameters.csv``, ``peak.csv``, ``bond.npz``,
    ``layers.npz`` and ``curve.png``. With ``p.tol`` the refinement rounds
    (:func:`refine_shear_test`) run first, unstreamed, and the run streams
    the path on the refined meshes (the last round's path once more).

    Examples
    --------
    >>> spec = shear_test_spec(ShearTest(nelems=4), "out/demo", vtk=False)
    >>> spec.method, [r.name for r in spec.recorders]
    ('arc-length', ['curve'])
    """
    if p.tol is None:
        model, lower, upper = build_shear_test(p)
    else:  # the rounds first; the run streams the path on the refined meshes
        refined = refine_shear_test(p)
        model, lower, upper = refined.result.model, refined.lower, refined.upper
    options = {"initial_increment": p.initial_increment, "max_arc_length": p.max_arc_length,
               "max_steps": p.max_steps, "monitor": _monitor}

    def field_data(result: Result, step: int) -> dict[str, float]:
        return {"imposed_displacement": float(result.load_factors[step] * p.pull),
                "force": float(-result.reaction(lower, "start", step)[0])}

    def finish(result: Result, folder: Path) -> dict[str, Path]:
        out = shear_test_result(p, result, lower, upper)
        return _final_files(out, folder, plot)

    return RunSpec("shear", model, "arc-length", options, Path(folder),
                   recorders=[ShearCurveRecorder(lower, upper, p.pull)], vtk=vtk,
                   vtk_every=vtk_every, vtk_steps=vtk_steps, deformed=deformed,
                   field_data=field_data, checkpoint_every=checkpoint_every,
                   identity=repr(sorted(asdict(p).items())), finish=finish)


def shear_test_result(p: ShearTest, result: Result, lower: Beam, upper: Beam
                      ) -> ShearTestResult:
    """The curves of a solved shear test (see :func:`run_shear_test`)."""
    return ShearTestResult(p, result, lower, upper, *_curves(result, lower, upper, p.pull),
                           located=list(getattr(result, "located_extrema", [])))


def write_shear_test(out: ShearTestResult, folder: str | Path, vtk: bool = True,
                     plot: bool = True, *, vtk_every: int = 1, vtk_steps="all",
                     deformed: bool = False, progress=None) -> dict[str, Path]:
    """Write the curve (CSV, PNG), the bond history and the layers (npz, VTK).

    Files: ``curve.csv``, ``curve.png`` (needs matplotlib), ``peak.csv``
    (the peak force, its imposed displacement, its estimated error
    :attr:`ShearTestResult.peak_error` and whether that is reliable), ``error_estimate.csv`` (of the last
    step), ``bond.npz`` (gap,
    traction and bond factor along the bond at every step),
    ``layers.npz`` (node positions and quaternions of both layers at every
    step), ``parameters.csv`` and, with ``vtk``, a ``vtk/`` folder with
    ``.vtu`` files and ``.pvd`` series for ParaView (``vtk_every``,
    ``vtk_steps`` and ``deformed`` as in :class:`skfem_reissner.runs.RunSpec`).
    The same writer streams these files while the test runs
    (``skfem-reissner demo``); here a finished result is written at once,
    replacing the files of an earlier run in the same folder;
    ``progress.writing(done, total)`` (e.g. of
    :class:`skfem_reissner.progress.Progress`) is told of every step written.

    Returns
    -------
    dict
        Name -> path of everything written.
    """
    r = out.result
    spec = RunSpec("shear", r.model, "arc-length", {}, Path(folder),
                   recorders=[ShearCurveRecorder(out.lower, out.upper, out.params.pull)],
                   vtk=vtk, vtk_every=vtk_every, vtk_steps=vtk_steps, deformed=deformed,
                   field_data=lambda res, s: {"imposed_displacement": float(out.imposed[s]),
                                              "force": float(out.force[s])},
                   finish=lambda res, folder: _final_files(out, folder, plot))
    writer = RunWriter(spec)
    writer.begin()
    n = len(r.states)
    for step in range(n):
        writer.stored(r, step)
        if progress is not None:
            progress.writing(step + 1, n)
    return writer.finish(r, keep_checkpoint=False)


def _final_files(out: ShearTestResult, folder: Path, plot: bool) -> dict[str, Path]:
    """``parameters.csv``, ``bond.npz``, ``layers.npz`` and ``curve.png``."""
    folder = Path(folder)
    r = out.result
    files: dict[str, Path] = {}
    path = folder / "parameters.csv"
    buf = io.StringIO()
    wr = csv.writer(buf)
    for key, val in asdict(out.params).items():
        wr.writerow([key, val])
    _atomic_write_bytes(path, buf.getvalue().encode())
    files["parameters"] = path
    path = folder / "peak.csv"
    peak, at = out.peak
    _atomic_write_bytes(path, (
        "peak_force,imposed_displacement,estimated_error,estimate_reliable\n"
        f"{peak!r},{at!r},{out.peak_error!r},{int(out.peak_error_reliable)}\n").encode())
    files["peak"] = path
    steps = range(len(r.load_factors))
    data = [r.interface(0, s) for s in steps]
    law = r.model.interfaces[0].law
    path = folder / "bond.npz"
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        arclength=data[0]["arclength"],
        imposed_displacement=out.imposed,
        gap=np.array([d["gap"] for d in data]),
        traction=np.array([d["traction"] for d in data]),
        bond_factor=np.array([law.bond_factor(d["gap"].T, d.get("history")) for d in data]),
    )
    _atomic_write_bytes(path, buf.getvalue())
    files["bond"] = path
    path = folder / "layers.npz"
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        imposed_displacement=out.imposed,
        **{f"{b.name}_positions": np.array([r.positions(b, s) for s in steps])
           for b in (out.lower, out.upper)},
        **{f"{b.name}_quaternions": np.array([r.quaternions(b, s) for s in steps])
           for b in (out.lower, out.upper)},
    )
    _atomic_write_bytes(path, buf.getvalue())
    files["layers"] = path
    if plot:
        try:
            files["plot"] = _plot_png(out, folder / "curve.png")
        except ImportError as err:  # pragma: no cover - matplotlib missing
            log.warning("no plot (matplotlib is an optional extra): %s", err)
        except OSError as err:
            raise OutputError(folder / "curve.png", str(err)) from None
    return files


def _plot_png(out: ShearTestResult, path: Path) -> Path:
    """Force against the displacement of the grip and of both overlap ends."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(out.imposed, out.force, "k-", label="imposed (grip)")
    ax.plot(out.lower_end, out.force, "C0--", label="lower beam, overlap end")
    ax.plot(out.upper_start, out.force, "C1:", label="upper beam, overlap end")
    ax.set_xlabel("displacement")
    ax.set_ylabel("force")
    ax.set_title("Adhesive shear test")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
