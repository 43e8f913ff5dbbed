"""The verification beam cases on two peer codes: Exudyn and OpenSeesRT ExactFrame.

``python benchmarks/peers.py [--quick] [--meshes 16 64 256] [--cases bend45 ...]`` prints,
for every installed peer and case, the tip error against the reference at a few meshes,
the load steps, the Newton iterations and the solve time; then the fewest equal load
steps each peer needs and its time per Newton iteration on the roll-up at 1024 elements.

Peers (optional, ``pip install exudyn opensees``; neither is a dependency of the package):

* ``"exudyn"``: Exudyn's ``ObjectBeamGeometricallyExact`` (two-node shear-deformable beam,
  interpolation on SE(3)) on rigid-body nodes (``NodeRigidBodyRxyz`` for the planar cases,
  ``NodeRigidBodyEP`` for the 3-D bend, see ``EXUDYN_NODES``), clamped to the ground by a
  ``GenericJoint``, solved by ``MainSolverStatic`` (the solver behind ``mbs.SolveStatic``)
  with full Newton, the sparse Eigen solver, one thread.
* ``"exactframe"``: OpenSeesRT's Simo-Reissner element ``ExactFrame`` with an
  ``ElasticFrame`` section (``E = G = 1``, the stiffnesses in ``A, Ay, Az, J, Iy, Iz``),
  static analysis, load control, Newton, ``BandGeneral`` system.

Both stop Newton on the norm of the increment, ``1e-10`` times the length scale of the case
(``NormDispIncr`` and Exudyn's ``residualMode = 1``): with ``EA/EI = 1e9`` a residual test
stalls at round-off. Loads are dead (fixed global directions, the moment too), proportional
to the load factor.

Cases (geometry, section and load as in ``bench_precision.py``):

* ``"rollup"`` / ``"rollup_full"``: cantilever ``L = 1`` along x, ``EA = GA = 1e9``,
  ``GJ = EI = 1``, dead end moment ``M = pi`` / ``2 pi`` about z (half / full circle);
  closed form tip ``(rho sin(L/rho), rho (1 - cos(L/rho)), 0)``, ``rho = EI/M``.
* ``"bend45"``: 45 degree arc of radius 100 in the x-y plane as ``sr.arc_mesh(100, pi/4, n)``
  (from the origin along +x, turning towards +y), clamped at the start, dead tip force
  ``(0, 0, 600)``; reference tip ``(47.1504, 15.6848, 53.4749)``, error relative to R.
* ``"mattiasson3"`` / ``"mattiasson10"``: cantilever ``L = 1``, dead tip force
  ``(0, -alpha, 0)``; error: largest of ``|w/L|, |u/L|, |theta|`` against Mattiasson's values.

Interface (used by the other benchmark scripts)::

    available()                      # {"exudyn": "1.13.6", "exactframe": None, ...}
    run(peer, case, n, steps=None)   # dict: tip, tip_rotation, time_s, setup_s, ...
    fewest_steps(peer, case, n)      # smallest number of equal load steps that converges
    time_per_iteration(peer, n)      # s per Newton iteration, roll-up case
    error(case, result)              # error of a run() result against the reference

``steps=None`` lets the peer choose its load steps: Exudyn's own adaptive load stepping
(``staticSolver.adaptiveStep``) and, for ExactFrame, the same rule written here (start with
one step, halve the increment after a failed step, double it after two good ones);
``newton_iterations`` then includes those of failed steps. With an integer, the load is
applied in that many equal steps without cut-backs. Convergence is not monotone in the
number of steps for either peer (e.g. ExactFrame on the bend at 64 elements converges in
3 and 12 steps but not in 6); :func:`fewest_steps` bisects as if it were.

``tip_rotation`` is the rotation vector (global components, angle in ``[0, pi]``) of the
tip section's rotation from its initial orientation. For Exudyn it comes from the nodal
rotation matrix. For ExactFrame it is built from the rotational dofs of the tip node, which
add up the rotation increments: exact for rotations about one fixed axis (roll-up,
Mattiasson), only approximate for the bend (and dependent on the load steps there).

The peers are imported inside the functions only; this module imports with neither.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

PEERS = ("exudyn", "exactframe")
_DISTRIBUTIONS = {"exudyn": ("exudyn", "exudyn"), "exactframe": ("opensees", "opensees")}


@dataclass(frozen=True)
class Case:
    """Geometry, section, load and reference of one verification case."""

    name: str
    radius: float | None  # None: straight cantilever of length 1 along x
    section: tuple[float, float, float, float, float, float]  # EA GA2 GA3 GJ EI2 EI3
    force: tuple[float, float, float]
    moment: tuple[float, float, float]
    scale: float  # length scale for errors and tolerances


_STIFF = (1e9, 1e9, 1e9, 1.0, 1.0, 1.0)
CASES = {
    "rollup": Case("rollup", None, _STIFF, (0, 0, 0), (0, 0, np.pi), 1.0),
    "rollup_full": Case("rollup_full", None, _STIFF, (0, 0, 0), (0, 0, 2 * np.pi), 1.0),
    "bend45": Case("bend45", 100.0, (1e7, 5e6, 5e6, 5e6 / 6, 1e7 / 12, 1e7 / 12),
                   (0, 0, 600.0), (0, 0, 0), 100.0),
    "mattiasson3": Case("mattiasson3", None, _STIFF, (0, -3.0, 0), (0, 0, 0), 1.0),
    "mattiasson10": Case("mattiasson10", None, _STIFF, (0, -10.0, 0), (0, 0, 0), 1.0),
}
_MATTIASSON = {"mattiasson3": (0.60325, 0.25442, 0.98602),
               "mattiasson10": (0.81061, 0.55500, 1.43029)}
_BEND45_TIP = (47.1504, 15.6848, 53.4749)


def reference_tip(case: str) -> np.ndarray:
    """Reference tip position of ``case`` (closed form or converged published values)."""
    if case in ("rollup", "rollup_full"):
        rho = 1.0 / CASES[case].moment[2]  # EI / M with EI = L = 1
        return np.array([rho * np.sin(1 / rho), rho * (1 - np.cos(1 / rho)), 0.0])
    if case == "bend45":
        return np.array(_BEND45_TIP)
    w, u, _ = _MATTIASSON[case]
    return np.array([1.0 - u, -w, 0.0])


def error(case: str, result: dict) -> float:
    """Error of a :func:`run` result, measured as in ``bench_precision.py``."""
    tip = np.asarray(result["tip"], dtype=float)
    if case in _MATTIASSON:
        theta = -float(result["tip_rotation"][2])
        return float(np.abs(np.array([-tip[1], 1 - tip[0], theta]) - _MATTIASSON[case]).max())
    return float(np.abs(tip - reference_tip(case)).max() / CASES[case].scale)


def available() -> dict[str, str | None]:
    """Version of each peer, or ``None`` if it cannot be imported."""
    out: dict[str, str | None] = {}
    for peer, (module, dist) in _DISTRIBUTIONS.items():
        try:
            __import__(module)
            out[peer] = importlib.metadata.version(dist)
        except Exception:  # noqa: BLE001 - any failure means "not usable"
            out[peer] = None
    return out


def _geometry(case: Case, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Node positions (n+1, 3), node frames (n+1, 3, 3; columns G1 G2 G3), element lengths."""
    phi = np.arange(n + 1) / n
    if case.radius is None:
        x = np.stack([phi, 0 * phi, 0 * phi], axis=1)
        frames = np.repeat(np.eye(3)[None], n + 1, axis=0)
        return x, frames, np.full(n, 1.0 / n)
    r, phi = case.radius, phi * np.pi / 4
    c, s = np.cos(phi), np.sin(phi)
    x = np.stack([r * s, r * (1 - c), 0 * phi], axis=1)
    x[0] = 0.0
    frames = np.zeros((n + 1, 3, 3))
    frames[:, 0, 0], frames[:, 1, 0] = c, s
    frames[:, 0, 1], frames[:, 1, 1] = -s, c
    frames[:, 2, 2] = 1.0
    return x, frames, np.full(n, r * np.pi / 4 / n)


def _rotvec(R: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(R).as_rotvec()


def _rotmat(v: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(v).as_matrix()


def _result(tip, rot, t_solve, t_setup, iters, steps, ok) -> dict:
    return {"tip": np.asarray(tip, dtype=float)[:3].copy(),
            "tip_rotation": np.asarray(rot, dtype=float).copy(), "time_s": float(t_solve),
            "setup_s": float(t_setup), "newton_iterations": iters, "load_steps": int(steps),
            "converged": bool(ok)}


# --------------------------------------------------------------------------- output


@contextlib.contextmanager
def _quiet():
    """Send what the peers' C++ cores print (Newton failures) to /dev/null."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


# --------------------------------------------------------------------------- Exudyn

#: Exudyn node type per case. The static solver adds the Newton increment to the node
#: coordinates, which suits Tait-Bryan angles for rotations about one fixed axis (exact,
#: no singularity at 2 pi). Euler parameter nodes (what Exudyn's own curved-beam test uses)
#: stall at EA/EI = 1e9 in the planar cases but are the most robust for the 3-D bend;
#: rotation-vector (Lie group) nodes fail in 3-D and at 2 pi.
EXUDYN_NODES = {"bend45": "EP"}
_EXUDYN_DEFAULT_NODE = "Rxyz"


def _exudyn(case: Case, n: int, steps: int | None) -> dict:
    import exudyn as exu
    from exudyn import itemInterface as ii
    from exudyn import rigidBodyUtilities as rbu

    exu.config.printToConsole = False
    t0 = time.perf_counter()
    x, frames, lengths = _geometry(case, n)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    sec = exu.BeamSection()
    sec.stiffnessMatrix = np.diag(case.section)
    if EXUDYN_NODES.get(case.name, _EXUDYN_DEFAULT_NODE) == "EP":
        node, rot0 = ii.NodeRigidBodyEP, [rbu.RotationMatrix2EulerParameters(F) for F in frames]
    else:
        node, rot0 = ii.NodeRigidBodyRxyz, [rbu.RotationMatrix2RotXYZ(F) for F in frames]
    nodes = [mbs.AddNode(node(referenceCoordinates=[*x[i], *rot0[i]])) for i in range(n + 1)]
    for e in range(n):
        mbs.AddObject(ii.ObjectBeamGeometricallyExact(
            nodeNumbers=[nodes[e], nodes[e + 1]], length=float(lengths[e]), sectionData=sec,
            visualization=ii.VObjectBeamGeometricallyExact(show=False)))
    ground = mbs.AddObject(ii.ObjectGround(visualization=ii.VObjectGround(show=False)))
    m_ground = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localPosition=list(x[0])))
    m_start = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[0]))
    mbs.AddObject(ii.GenericJoint(markerNumbers=[m_ground, m_start], constrainedAxes=[1] * 6,
                                  visualization=ii.VGenericJoint(show=False)))
    m_tip = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[-1]))
    if any(case.force):  # dead loads: fixed global directions
        mbs.AddLoad(ii.LoadForceVector(markerNumber=m_tip, loadVector=list(case.force),
                                       bodyFixed=False))
    if any(case.moment):
        mbs.AddLoad(ii.LoadTorqueVector(markerNumber=m_tip, loadVector=list(case.moment),
                                        bodyFixed=False))
    mbs.Assemble()

    s = exu.SimulationSettings()
    s.solution.file.write = False
    s.solution.sensors.active = False
    s.show.computationTime = False
    s.show.globalTimers = False
    s.show.statistics = False
    s.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    s.parallel.numberOfThreads = 1
    st = s.staticSolver
    st.verboseMode = 0
    st.verboseModeFile = 0
    st.newton.useModifiedNewton = False
    st.newton.maxIterations = 25
    # Newton increment as the error (like ExactFrame's NormDispIncr): with EA/EI = 1e9 the
    # residual test either stalls at round-off or, with the adapted initial residual,
    # stops early (tip errors of 1e-4 in the roll-up).
    st.newton.residualMode = 1
    st.newton.adaptInitialResidual = False
    st.newton.relativeTolerance = 1e-10 * case.scale
    st.newton.absoluteTolerance = 1e-10 * case.scale
    st.numberOfLoadSteps = 1 if steps is None else int(steps)
    st.adaptiveStep = steps is None
    st.minimumStepSize = 1e-4
    solver = exu.MainSolverStatic()
    setup = time.perf_counter() - t0

    t0 = time.perf_counter()
    with _quiet():
        try:
            ok = bool(solver.SolveSystem(mbs, s))
        except Exception:  # noqa: BLE001 - Exudyn raises on singular or diverged systems
            ok = False
    t_solve = time.perf_counter() - t0

    out = exu.OutputVariableType
    tip = np.asarray(mbs.GetNodeOutput(nodes[-1], out.Position), dtype=float)
    R = np.asarray(mbs.GetNodeOutput(nodes[-1], out.RotationMatrix), dtype=float).reshape(3, 3)
    ok = ok and bool(np.all(np.isfinite(tip)))
    if steps is None:
        n_steps = int(solver.it.currentStepIndex)
    else:
        n_steps = int(steps) if ok else 0
    rot = _rotvec(R @ frames[-1].T) if ok else np.full(3, np.nan)
    return _result(tip, rot, t_solve, setup, int(solver.it.newtonStepsCount), n_steps, ok)


# --------------------------------------------------------------------------- ExactFrame


def _exactframe(case: Case, n: int, steps: int | None) -> dict:
    import opensees.openseespy as ops

    t0 = time.perf_counter()
    x, frames, _ = _geometry(case, n)
    m = ops.Model(ndm=3, ndf=6)
    for i in range(n + 1):
        m.node(i + 1, *map(float, x[i]))
    m.fix(1, 1, 1, 1, 1, 1, 1)
    EA, GA2, GA3, GJ, EI2, EI3 = case.section
    # local x along the chord, x-z plane through G3 (the plane normal): local y, z = G2, G3
    m.section("ElasticFrame", 1, E=1.0, G=1.0, A=EA, Ay=GA2, Az=GA3, J=GJ, Iy=EI2, Iz=EI3)
    m.geomTransf("Linear", 1, *map(float, frames[0][:, 2]))
    for e in range(n):
        m.element("ExactFrame", e + 1, (e + 1, e + 2), section=1, transform=1)
    m.pattern("Plain", 1, "Linear")  # dead nodal loads, proportional to the load factor
    m.load(n + 1, *map(float, case.force), *map(float, case.moment))
    m.system("BandGeneral")
    m.numberer("RCM")
    m.constraints("Plain")
    m.test("NormDispIncr", 1e-10 * case.scale, 25, 0)
    m.algorithm("Newton")
    m.integrator("LoadControl", 1.0 if steps is None else 1.0 / steps)
    m.analysis("Static")
    setup = time.perf_counter() - t0

    iters, done, ok = 0, 0, True
    t0 = time.perf_counter()
    with _quiet():
        if steps is not None:
            for _ in range(int(steps)):
                ok = m.analyze(1) == 0
                iters += int(m.numIter())
                if not ok:
                    break
                done += 1
        else:  # a failed step leaves the last committed state; retry with half the increment
            lam, dlam, good = 0.0, 1.0, 0
            while lam < 1.0 - 1e-12:
                dlam = min(dlam, 1.0 - lam)
                m.integrator("LoadControl", dlam)
                res = m.analyze(1)
                iters += int(m.numIter())
                if res == 0:
                    lam, done, good = lam + dlam, done + 1, good + 1
                    if good >= 2:
                        dlam, good = 2 * dlam, 0
                else:
                    dlam, good = dlam / 2, 0
                    if dlam < 1e-4:
                        ok = False
                        break
    t_solve = time.perf_counter() - t0

    u = np.asarray(m.nodeDisp(n + 1), dtype=float)
    m.wipe()
    # ExactFrame's nodal rotation dofs accumulate the rotation increments: the rotation
    # vector for rotations about a fixed axis (roll-up, Mattiasson), not exactly in 3-D.
    rot = _rotvec(_rotmat(u[3:6])) if ok else np.full(3, np.nan)
    return _result(x[-1] + u[:3], rot, t_solve, setup, iters, done if ok else 0, ok)


# --------------------------------------------------------------------------- interface

_RUNNERS = {"exudyn": _exudyn, "exactframe": _exactframe}


def run(peer: str, case: str, n_elements: int, steps: int | None = None) -> dict:
    """Solve ``case`` with ``peer`` on ``n_elements`` elements.

    Returns a dict with ``tip`` (position, (3,)), ``tip_rotation`` (rotation vector of the
    tip section from its initial orientation, global, (3,)), ``time_s`` (wall time of the
    solve), ``setup_s`` (building the model), ``newton_iterations`` (total, failed steps
    included), ``load_steps`` (accepted) and ``converged``.
    """
    if peer not in _RUNNERS:
        raise ValueError(f"unknown peer {peer!r}; choose from {PEERS}")
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}; choose from {tuple(CASES)}")
    if available()[peer] is None:
        raise RuntimeError(f"peer {peer!r} is not installed")
    return _RUNNERS[peer](CASES[case], int(n_elements), steps)


def fewest_steps(peer: str, case: str, n_elements: int, max_steps: int = 64) -> int | None:
    """Smallest number of equal load steps with which ``peer`` converges, ``None`` if none.

    Doubles 1, 2, 4, ... up to ``max_steps``, then bisects between the last failure and the
    first success.
    """
    def ok(k: int) -> bool:
        return run(peer, case, n_elements, steps=k)["converged"]

    k, bad = 1, 0
    while not ok(k):
        bad = k
        if k >= max_steps:
            return None
        k = min(2 * k, max_steps)
    good = k
    while good - bad > 1:
        mid = (good + bad) // 2
        if ok(mid):
            good = mid
        else:
            bad = mid
    return good


def time_per_iteration(peer: str, n_elements: int, repeat: int = 3) -> float | None:
    """Seconds per Newton iteration on the roll-up (solve time / iterations, median)."""
    if available().get(peer) is None:
        return None
    times = []
    for _ in range(repeat):
        r = run(peer, "rollup", n_elements)
        if not r["converged"] or not r["newton_iterations"]:
            return None
        times.append(r["time_s"] / r["newton_iterations"])
        if r["time_s"] > 2.0:
            break
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", type=int, nargs="+", default=[16, 64, 256])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--peers", nargs="+", default=list(PEERS), choices=list(PEERS))
    ap.add_argument("--quick", action="store_true", help="skip fewest steps and 1024 elements")
    args = ap.parse_args()
    versions = available()
    print("peers:", ", ".join(f"{p} {v or 'not installed'}" for p, v in versions.items()))
    peers = [p for p in args.peers if versions[p] is not None]
    print(f"{'peer':10s} {'case':13s} {'n':>5s} {'steps':>5s} {'error':>9s} {'iter':>5s} "
          f"{'time ms':>9s}")
    for peer in peers:
        for case in args.cases:
            for n in args.meshes:
                r = run(peer, case, n)
                err = error(case, r) if r["converged"] else float("nan")
                print(f"{peer:10s} {case:13s} {n:5d} {r['load_steps']:5d} {err:9.2e} "
                      f"{r['newton_iterations']:5d} {r['time_s'] * 1e3:9.2f}"
                      + ("" if r["converged"] else "  NOT CONVERGED"))
    if args.quick:
        return
    n_steps = max(args.meshes)
    print(f"\nfewest equal load steps at {n_steps} elements:")
    for peer in peers:
        print(f"  {peer:10s}", "  ".join(f"{c} {fewest_steps(peer, c, n_steps)}"
                                         for c in args.cases))
    print("\ntime per Newton iteration, roll-up, 1024 elements:")
    for peer in peers:
        t = time_per_iteration(peer, 1024)
        print(f"  {peer:10s} " + ("failed" if t is None else f"{t * 1e3:.2f} ms"))


if __name__ == "__main__":
    main()
