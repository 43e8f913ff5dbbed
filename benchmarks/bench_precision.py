"""Speed against error: work-precision sweeps of the verification cases.

Run from the repository root::

    python benchmarks/bench_precision.py            # full sweeps (about 10 minutes)
    python benchmarks/bench_precision.py --quick    # three meshes per case, no peers' sweeps
    python benchmarks/bench_precision.py --cases bend45 mattiasson3 --no-peers
    python benchmarks/bench_precision.py --from-json   # markdown and plots from the JSON

Cases (names as in ``--cases``)
-------------------------------
rollup
    Straight cantilever rolled up into a half circle by the end moment
    ``M = pi EI / L``; the constant-curvature element is exact with any mesh
    (closed-form tip), so the whole mesh list is run to show the round-off floor.
mattiasson3, mattiasson10
    Mattiasson's elastica under a dead tip load, ``alpha = P L^2 / EI``.
bend45
    The Bathe-Bolourchi 45 degree bend under the tip force ``P = 600`` (4 steps).
winkler
    Long beam on a Winkler foundation, point load (Hetenyi, infinite beam).
newmark
    Two-layer beam with interlayer slip, ``K = 1e4`` (Newmark, Siess & Viest).
shear
    Peak force of the adhesive shear test (:mod:`skfem_reissner.apps.shear_test`).

For each case the mesh is doubled from a few elements until the error is below
1e-8 or the mesh reaches 1e4 elements. Each row records the error against the
published reference (docs/verification.md, "References") and against a self-convergence reference
(Richardson extrapolation, order 2, from two meshes finer than the sweep; for
the shear test from the two finest meshes of the sweep with the observed
order), load steps, Newton iterations and the solve time (median of several
runs in this process, fewer for large meshes).

Peers: if ``benchmarks/peers.py`` imports, the beam-only cases are also run
with every available peer on the same mesh sizes; the report gives our time
over the peer's at equal error (log-time interpolated against log-error on
both curves where their error ranges overlap), the fewest equal load steps
each needs, and the speed targets against ExactFrame (time per Newton iteration at most
half of its, time to a 1e-4 tip error on the 45 degree bend at most its).

Output: ``benchmarks/results/precision.json`` and ``precision.csv``,
``docs/precision.md`` and ``docs/precision.png`` (all cases) plus
``docs/precision_<case>.png``; ``--results`` / ``--docs`` write elsewhere
(``run_all.py --quick`` does), ``--no-write`` prints only.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner.apps.shear_test import ShearTest, build_shear_test
from skfem_reissner.interface.laws import Linear
from skfem_reissner.math import rotations as rot
from skfem_reissner.solvers import newton
from skfem_reissner.solvers.estimates import EstimateNotAvailable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

try:  # written separately; every use below is guarded
    import peers as _peers
except Exception as err:  # noqa: BLE001 - any failure means "no peers"
    _peers = None
    PEERS_ERROR = f"benchmarks/peers.py not importable ({type(err).__name__}: {err})"
else:
    PEERS_ERROR = None

FAILURES: list[str] = []  # peer calls that failed or timed out (reported in the markdown)
ROUNDOFF = 1e-12  # errors below this count as exact (round-off)
TOL = 1e-8          # sweep stops when the self-convergence error is below this
MAX_ELEMS = 10_000  # ... or the mesh reaches this
BEND_SECTION = sr.Section(1e7, 5e6, 5e6, 5e6 / 6, 1e7 / 12, 1e7 / 12)
BEND_TIP = np.array([47.1504, 15.6848, 53.4749])


# --------------------------------------------------------------------------- cases
def _rollup_model(n, turns=0.5):
    L, EI = 1.0, 1.0
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [L, 0, 0], n), sr.Section(1e4, 1e4, 1e4, 1.0, EI, EI))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.moment(beam, "end", [0.0, 0.0, 2 * np.pi * turns * EI / L])
    return model, beam


def _rollup(n, steps=1, **kw):
    model, beam = _rollup_model(n)
    r = sr.solve(model, steps=steps, **kw)
    return r.positions(beam)[:, -1], r


def _bend45_model(n):
    beam = sr.Beam(sr.arc_mesh(100.0, np.pi / 4, n), BEND_SECTION)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    return model, beam


def _bend45(n, steps=4, **kw):
    model, beam = _bend45_model(n)
    r = sr.solve(model, steps=steps, **kw)
    return r.positions(beam)[:, -1], r


def _mattiasson_model(alpha, n):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [1, 0, 0], n), sr.Section(1e9, 1e9, 1e9, 1, 1, 1))
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, -float(alpha), 0.0])
    return model, beam


def _mattiasson_q(tip, rotvec):
    """(w/L, u/L, theta) from the tip position and rotation vector (L = 1)."""
    return np.array([abs(tip[1]), 1.0 - tip[0], float(np.linalg.norm(rotvec))])


def _mattiasson(alpha):
    def run(n, steps=1, **kw):
        model, beam = _mattiasson_model(alpha, n)
        r = sr.solve(model, steps=steps, **kw)
        q = _mattiasson_q(r.positions(beam)[:, -1], rot.to_rotation_vector(
            r.quaternions(beam)[:, -1]))
        return q, r
    return run


WINKLER_LAMBDA = 1 / np.sqrt(2.0)  # (k / 4 EI)^(1/4) with k = 1, EI = 1


def _winkler_model(n, load=1e-4):
    """The Winkler case's model (point load ``load`` at the middle node) and beam."""
    L = 20 / WINKLER_LAMBDA
    beam = sr.Beam(sr.line_mesh([-L / 2, 0, 0], [L / 2, 0, 0], n),
                   sr.Section(1e6, 1e6, 1e6, 1.0, 1.0, 1.0))
    model = sr.Model([beam])
    model.foundation(beam, Linear(1.0))
    model.fix(beam, n // 2, ["theta^1"])
    model.force(beam, n // 2, [0.0, -load, 0.0])
    return model, beam


def _winkler(n, steps=1, **kw):
    model, beam = _winkler_model(n)
    r = sr.solve(model, steps=steps, **kw)
    return np.array([-r.displacements(beam)[1, n // 2]]), r


# q = 1e-3 (w/L ~ 4e-6, still linear): with the q = 1e-6 of the tests the midspan
# deflection (4e-9) scatters by ~1e-5 relative above ~500 elements (the absolute increment
# tolerance of Newton against the 1e9 penalty springs), see docs/precision.md.
NEWMARK = {"EA": 1e4, "EI": 1.0, "K": 1e4, "q": 1e-3}


def _newmark_exact():
    EA, EI, K, q = NEWMARK["EA"], NEWMARK["EI"], NEWMARK["K"], NEWMARK["q"]
    h = np.sqrt(12 * EI / EA)
    EI0, EAs = 2 * EI, EA / 2
    EIinf = EI0 + EAs * h**2
    a = np.sqrt(K * EIinf / (EAs * EI0))
    return 5 * q / (384 * EIinf) + (EIinf - EI0) / EIinf * q / (EI0 * a**4) * (
        a**2 / 8 - 1 + 1 / np.cosh(a / 2))


def _newmark(n, steps=1, **kw):
    EA, EI, K, big = NEWMARK["EA"], NEWMARK["EI"], NEWMARK["K"], 1e9
    h = np.sqrt(12 * EI / EA)
    sec = sr.Section(EA, big, big, 1.0, EI, EI)
    top = sr.Beam(sr.line_mesh([0, 0, h / 2], [1, 0, h / 2], n), sec)
    bot = sr.Beam(sr.line_mesh([0, 0, -h / 2], [1, 0, -h / 2], n), sec)
    model = sr.Model([top, bot])
    model.fix(bot, "start", ["r^1", "r^2", "r^3", "theta^1"])
    model.fix(bot, "end", ["r^2", "r^3"])
    model.fix(top, "start", ["r^2", "theta^1"])
    model.interface(top, bot, Linear([K, big, big]), offset_a=[0, 0, -h / 2],
                    offset_b=[0, 0, h / 2])
    model.distributed_force(top, [0, 0, -NEWMARK["q"]])
    r = sr.solve(model, steps=steps, **kw)
    return np.array([-r.displacements(bot)[2, n // 2]]), r


SHEAR_ARC = 0.5  # max_arc_length of the shear-test sweep (see the step study)


class _ShearRun:
    """Shear-test path: force (pull of the clamp), peak, steps and iterations."""

    def __init__(self, n, max_arc_length=SHEAR_ARC, target_iterations=5, max_steps=None):
        p = ShearTest(nelems=n, max_arc_length=max_arc_length)
        model, lower, _ = build_shear_test(p)
        r = sr.solve_path(model, initial_increment=p.initial_increment,
                          max_arc_length=max_arc_length, max_steps=max_steps or p.max_steps,
                          target_iterations=target_iterations)
        self.load_factors, self.iterations = r.load_factors, r.iterations
        self.converged = r.converged
        self.force = np.array([-r.reaction(lower, "start", s)[0]
                               for s in range(len(r.load_factors))])
        self.peak_step = int(np.argmax(self.force))
        self.peak = float(self.force[self.peak_step])
        self.peak_inside = 0 < self.peak_step < len(self.force) - 1
        self.result, self.lower = r, lower

    def peak_error(self):
        """Estimated error of the peak force and whether it is reliable (see
        :attr:`skfem_reissner.apps.shear_test.ShearTestResult.peak_error`)."""
        from skfem_reissner.apps.shear_test import shear_test_result

        out = shear_test_result(ShearTest(nelems=len(self.lower.mesh.t[0])), self.result,
                                self.lower, self.result.model.beams[1])
        return out.peak_error, out.peak_error_reliable


def _shear(n, **kw):
    out = _ShearRun(n, **kw)
    return np.array([out.peak]), out


# --------------------------------------------------------------------------- error estimates
# each: (estimated error in the case's error measure, estimate reliable) from the run's
# result (Result.error_estimate: the coarsened-mesh comparison of skfem_reissner.solvers.estimates)
def _est_tip_rel(ref_norm):
    def est(q, r):
        e = r.error_estimate
        beam = r.model.beams[0]
        return float(np.linalg.norm(e.nodes(beam)[:, -1])) / ref_norm, e.reliable
    return est


def _est_mattiasson(q, r):
    e = r.error_estimate
    beam = r.model.beams[0]
    d = e.nodes(beam)[:, -1]
    return float(max(abs(d[1]), abs(d[0]), e.node_rotations(beam)[-1])), e.reliable


def _est_mid(beam_index, component):
    def est(q, r):
        e = r.error_estimate
        beam = r.model.beams[beam_index]
        n = beam.nelems
        return float(abs(e.nodes(beam)[component, n // 2] / q[0])), e.reliable
    return est


def _est_shear(q, out):
    err, reliable = out.peak_error()
    return abs(err / out.peak), reliable


def _rel_vec(q, ref):
    return float(np.linalg.norm(np.subtract(q, ref)) / np.linalg.norm(ref))


def _abs_max(q, ref):
    return float(np.abs(np.subtract(q, ref)).max())


def _rel_scalar(q, ref):
    return float(abs(q[0] / ref[0] - 1.0))


@dataclass
class Case:
    key: str
    title: str
    run: object                 # run(n, steps=..., **solve kw) -> (quantity, result)
    meshes: list
    reference: np.ndarray       # published reference of the quantity (docs/verification.md)
    error: object               # error(quantity, reference) -> float
    error_label: str
    ref_label: str
    ref_digits: str             # precision of the published reference
    self_meshes: tuple | None   # Richardson pair finer than the sweep (None: sweep's two finest)
    peer_case: str | None = None
    steps: int = 1
    full_list: bool = False     # run every mesh (the error does not fall with the mesh)
    extras: dict = field(default_factory=dict)
    estimate: object = None     # estimate(quantity, result) -> (estimated error, reliable)


def _geom(a, b):
    return [int(a * 2**k) for k in range(int(np.log2(b / a)) + 1)]


CASES = {
    "rollup": Case(
        "rollup", "half-circle roll-up M = pi EI/L", _rollup, _geom(1, 8192),
        np.array([0.0, 2 / np.pi, 0.0]), _rel_vec, "norm(tip - exact) / L",
        "closed form (exact for the model)", "exact", None, "rollup", 1, True,
        estimate=_est_tip_rel(1.0)),
    "mattiasson3": Case(
        "mattiasson3", "Mattiasson alpha = 3", _mattiasson(3), _geom(4, 8192),
        np.array([0.60325, 0.25442, 0.98602]), _abs_max, "max(abs(dw)/L, abs(du)/L, abs(dtheta))",
        "Mattiasson (1981) table", "5 decimals: floor 5e-6", (16384, 32768), "mattiasson3",
        estimate=_est_mattiasson),
    "mattiasson10": Case(
        "mattiasson10", "Mattiasson alpha = 10", _mattiasson(10), _geom(4, 8192),
        np.array([0.81061, 0.55500, 1.43029]), _abs_max, "max(abs(dw)/L, abs(du)/L, abs(dtheta))",
        "Mattiasson (1981) table", "5 decimals: floor 5e-6", (16384, 32768), "mattiasson10",
        estimate=_est_mattiasson),
    "bend45": Case(
        "bend45", "45 degree bend P = 600", _bend45, _geom(4, 8192), BEND_TIP, _rel_vec,
        "norm(tip - ref) / norm(ref)", "converged tip, ODE shooting (6 digits)",
        "4 decimals of ~50: floor ~1e-6", (16384, 32768), "bend45", 4,
        estimate=_est_tip_rel(float(np.linalg.norm(BEND_TIP)))),
    "winkler": Case(
        "winkler", "Winkler foundation (point load)", _winkler, _geom(16, 8192),
        np.array([1e-4 * WINKLER_LAMBDA / 2]), _rel_scalar, "abs(w(0) / ref - 1)",
        "Hetenyi, infinite Euler-Bernoulli beam", "closed form of a slightly different model",
        (16384, 32768), estimate=_est_mid(0, 1)),
    "newmark": Case(
        "newmark", "two-layer slip K = 1e4", _newmark, _geom(8, 8192),
        np.array([_newmark_exact()]), _rel_scalar, "abs(w(L/2) / ref - 1)",
        "Newmark, Siess & Viest (Euler-Bernoulli layers)",
        "closed form of a slightly different model",
        (16384, 32768), estimate=_est_mid(1, 2)),
    "shear": Case(
        "shear", "shear-test peak force", _shear, _geom(25, 6400), np.array([np.nan]),
        _rel_scalar, "abs(F_peak / ref - 1)", "(none: self-convergence only)", "-", None,
        estimate=_est_shear),
}
QUICK_MESHES = {"rollup": [1, 2, 4], "shear": [50, 100]}


def _repeats(n, key):
    if key == "shear":
        return 1
    return 5 if n <= 256 else 3 if n <= 2048 else 1


def _timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def _richardson(q_coarse, q_fine, p=2.0):
    return q_fine + (q_fine - q_coarse) / (2.0**p - 1.0)


def self_reference(case, quick=False):
    """Richardson extrapolation (order 2) from two meshes finer than the sweep."""
    if case.self_meshes is None:
        return None
    m1, m2 = case.self_meshes
    if quick:
        m1, m2 = m1 // 16, m2 // 16
    q1 = case.run(m1)[0]
    q2 = case.run(m2)[0]
    q0 = case.run(m1 // 2)[0]
    ref = _richardson(q1, q2)
    ref_prev = _richardson(q0, q1)
    return {"meshes": [m1, m2], "value": ref.tolist(),
            "uncertainty": case.error(ref_prev, ref) if np.all(np.isfinite(ref)) else None,
            "observed_order": _order(q0, q1, q2)}


def _order(q0, q1, q2):
    d1, d2 = np.linalg.norm(q1 - q0), np.linalg.norm(q2 - q1)
    return float(np.log2(d1 / d2)) if d1 > 0 and d2 > 0 else None


def sweep(case, meshes, selfref):
    rows = []
    for n in meshes:
        reps = _repeats(n, case.key)
        t, (q, r) = _timed(lambda m=n: case.run(m), reps)
        row = {"case": case.key, "code": "skfem_reissner", "elements": n,
               "quantity": np.asarray(q).tolist(),
               "error_ref": case.error(q, case.reference) if np.all(
                   np.isfinite(case.reference)) else None,
               "error_self": case.error(q, selfref) if selfref is not None else None,
               "steps": len(r.load_factors) - 1, "iterations": int(sum(r.iterations)),
               "converged": bool(r.converged), "time_s": t, "repeats": reps}
        if case.estimate is not None:
            t0 = time.perf_counter()
            try:
                row["error_est"], row["est_reliable"] = case.estimate(q, r)
            except EstimateNotAvailable:  # e.g. one element: nothing to merge
                row["error_est"], row["est_reliable"] = None, False
            row["estimate_s"] = time.perf_counter() - t0
        rows.append(row)
        print(_line(row), flush=True)
        stop = row["error_self"] if row["error_self"] is not None else row["error_ref"]
        if not case.full_list and stop is not None and stop < TOL:
            break
    return rows


def _line(row):
    def e(v):
        return "      -" if v is None else f"{v:.2e}"
    return (f"{row['case']:13s} {row['code']:14s} {row['elements']:6d}  ref {e(row['error_ref'])}"
            f"  self {e(row['error_self'])}  est. {e(row.get('error_est'))}"
            f"  steps {row['steps']}  it {row['iterations']}"
            f"  {row['time_s'] * 1e3:9.2f} ms")


def rate(rows, column, floor=0.0):
    """-(log-log slope of error against elements), least squares."""
    pts = [(r["elements"], r[column]) for r in rows
           if r[column] is not None and r[column] > max(floor, 1e-13)]
    if len(pts) < 2:
        return None
    n, e = np.log(np.array(pts, dtype=float)).T
    return float(-np.polyfit(n, e, 1)[0])


# --------------------------------------------------------------------------- shear test
def shear_study(quick):
    """Path-step resolution of the peak: one mesh, several arc-length controls.

    Near the peak the step is set by ``target_iterations`` (the arc length
    shrinks when Newton needs more iterations), far from it by
    ``max_arc_length``; the finest run stops after the peak (``max_steps``).
    """
    n = 50
    runs = [(2.0, 5, None), (0.5, 5, None)] + ([] if quick else [(0.25, 5, None),
                                                                 (0.5, 3, 1500)])
    rows = []
    for a, ti, ms in runs:
        t0 = time.perf_counter()
        out = _ShearRun(n, max_arc_length=a, target_iterations=ti, max_steps=ms)
        t = time.perf_counter() - t0
        rows.append({"elements": n, "max_arc_length": a, "target_iterations": ti,
                     "max_steps": ms, "steps": len(out.force) - 1, "peak_step": out.peak_step,
                     "peak_inside": out.peak_inside,
                     "iterations": int(sum(out.iterations)), "time_s": t, "peak": out.peak})
        print(f"shear step study n={n} max_arc_length={a} target_iterations={ti}: peak "
              f"{out.peak:.6f} at step {out.peak_step} of {len(out.force) - 1}  {t:.1f} s",
              flush=True)
    best = max(r["peak"] for r in rows if r["peak_inside"])
    for r in rows:
        r["vs_best"] = abs(r["peak"] / best - 1)
    return rows


def shear_self_reference(rows):
    q = [r["quantity"][0] for r in rows]
    if len(q) < 3:
        p = 2.0
    else:
        p = _order(np.array(q[-3:-2]), np.array(q[-2:-1]), np.array(q[-1:])) or 2.0
    ref = _richardson(np.array(q[-2:-1]), np.array(q[-1:]), p)
    for r in rows:
        r["error_self"] = abs(r["quantity"][0] / ref[0] - 1)
    return {"meshes": [rows[-2]["elements"], rows[-1]["elements"]], "value": ref.tolist(),
            "observed_order": p, "uncertainty": abs(ref[0] / q[-1] - 1)}


# --------------------------------------------------------------------------- peers
PEER_TIMEOUT = 60.0  # seconds per call into a peer (a hung or very slow run is cut off)
_POOL = None


def _peer_call(fn, *args, timeout=PEER_TIMEOUT):
    """``peers.<fn>(*args)`` in a worker process, with a timeout.

    Raises TimeoutError (the worker is killed) or whatever the peer raised.
    The peers' own timers (``time_s``) measure the solve inside the worker.
    """
    import multiprocessing as mp

    global _POOL
    if _POOL is None:
        _POOL = mp.get_context("spawn").Pool(1)
    try:
        return _POOL.apply_async(_peer_worker, (fn, *args)).get(timeout)
    except mp.TimeoutError:
        _POOL.terminate()
        _POOL = None
        raise TimeoutError(f"peers.{fn}{args} took more than {timeout:g} s") from None


def _peer_worker(fn, *args):
    import peers

    return getattr(peers, fn)(*args)


def _close_pool():
    global _POOL
    if _POOL is not None:
        _POOL.terminate()
        _POOL = None


def peers_available():
    if _peers is None:
        return {}, PEERS_ERROR
    try:
        avail = _peers.available()
    except Exception as err:  # noqa: BLE001
        return {}, f"peers.available() failed: {err}"
    missing = [p for p, v in avail.items() if v is None]
    note = f"not installed: {', '.join(missing)}" if missing else None
    return {p: v for p, v in avail.items() if v is not None}, note


def _peer_quantity(case, out):
    tip = np.asarray(out["tip"], dtype=float)
    if case.key.startswith("mattiasson"):
        return _mattiasson_q(tip, np.asarray(out["tip_rotation"], dtype=float))
    return tip


def peer_sweep(case, peer, meshes, selfref, budget_s=120.0):
    rows = []
    for n in meshes:
        reps = _repeats(n, case.key)
        times, out = [], None
        try:
            for _ in range(reps):
                out = _peer_call("run", peer, case.peer_case, n)
                times.append(float(out["time_s"]))
                if out["time_s"] > 1.0:  # slow runs: fewer repeats
                    break
        except Exception as err:  # noqa: BLE001
            print(f"{case.key} {peer} {n}: failed ({err})", flush=True)
            FAILURES.append(f"{case.key}, {peer}, {n} elements: {type(err).__name__}: {err}")
            break
        q = _peer_quantity(case, out)
        row = {"case": case.key, "code": peer, "elements": n, "quantity": q.tolist(),
               "error_ref": case.error(q, case.reference),
               "error_self": case.error(q, selfref) if selfref is not None else None,
               "steps": int(out.get("load_steps") or 0),
               "iterations": int(out.get("newton_iterations") or 0),
               "converged": bool(out.get("converged", True)),
               "time_s": float(np.median(times)), "setup_s": out.get("setup_s"),
               "repeats": len(times)}
        rows.append(row)
        print(_line(row), flush=True)
        stop = row["error_self"] if row["error_self"] is not None else row["error_ref"]
        if (stop is not None and stop < TOL) or row["time_s"] > budget_s:
            break
    return rows


def _curve(rows, column):
    pts = sorted((r[column], r["time_s"]) for r in rows
                 if r[column] is not None and r[column] > 0 and r["converged"])
    return np.log10(np.array(pts)) if pts else np.zeros((0, 2))


def time_at_error(rows, column, err):
    """Interpolated solve time (s) at an error level, or None outside the curve.

    Uses the lower envelope of the work-precision curve: for each error level
    the cheapest run that reaches it.
    """
    c = _curve(rows, column)
    if len(c) == 0 or not (c[0, 0] <= np.log10(err) <= c[-1, 0]):
        return None
    le, lt = c[:, 0], np.minimum.accumulate(c[:, 1])
    return float(10 ** np.interp(np.log10(err), le, lt))


def equal_error_ratio(ours, theirs, column):
    """Our time over the peer's at equal error, on the overlap of both error ranges."""
    exact = [min((r["time_s"] for r in rows if r[column] is not None and r[column] < ROUNDOFF
                  and r["converged"]), default=None) for rows in (ours, theirs)]
    if exact[0] and exact[1]:  # both exact to round-off: compare the cheapest exact runs
        return {"kind": "bound", "ratio": exact[0] / exact[1], "errors": None,
                "note": f"both at round-off (< {ROUNDOFF:g}): cheapest such runs"}
    a, b = _curve(ours, column), _curve(theirs, column)
    if len(a) == 0 or len(b) == 0:
        return None
    lo, hi = max(a[0, 0], b[0, 0]), min(a[-1, 0], b[-1, 0])
    if lo > hi:
        # no overlap: compare the cheapest run of the code that is more precise
        # everywhere with the other's most precise run (a bound, not a ratio)
        best_a, best_b = ours, theirs
        if a[-1, 0] < b[0, 0]:   # our worst error below their best
            eb = min(r[column] for r in theirs if r[column])
            tb = min(r["time_s"] for r in theirs if r[column] == eb)
            ta = min(r["time_s"] for r in best_a)
            return {"kind": "bound", "ratio": ta / tb, "errors": None,
                    "note": f"ours below their best error {eb:.1e} on every mesh"}
        ea = min(r[column] for r in best_a if r[column])
        ta = min(r["time_s"] for r in best_a if r[column] == ea)
        tb = min(r["time_s"] for r in best_b)
        return {"kind": "bound", "ratio": ta / tb, "errors": None,
                "note": f"theirs below our best error {ea:.1e} on every mesh"}
    levels = np.logspace(lo, hi, 7)
    ratios = []
    for e in levels:
        ta, tb = time_at_error(ours, column, e), time_at_error(theirs, column, e)
        if ta and tb:
            ratios.append(ta / tb)
    if not ratios:
        return None
    return {"kind": "interpolated", "ratio": float(np.median(ratios)),
            "min": float(min(ratios)), "max": float(max(ratios)),
            "errors": [float(10**lo), float(10**hi)]}


def fewest_steps_ours(case, n, max_steps=64):
    """Fewest equal load steps (1, 2, 4, ...) with which ``sr.solve`` converges.

    ``grow=1`` keeps the steps equal; a cut-back (more steps than asked)
    counts as a failure.
    """
    k = 1
    while k <= max_steps:
        try:
            r = case.run(n, steps=k, grow=1.0)[1]
            if r.converged and len(r.load_factors) - 1 == k:
                return k
        except Exception as err:  # noqa: BLE001 - a failed solve is a failure
            print(f"{case.key} n={n} steps={k}: {type(err).__name__}", flush=True)
        k *= 2
    return None


def time_per_iteration_ours(n, repeats=3):
    """Time per Newton iteration, half-circle roll-up: (wall of ``sr.solve``, Newton loops).

    The first includes the set-up of ``sr.solve`` (compiling the model, the
    mechanism check, the initial linearisation); the second is the time in
    ``newton._newton`` (``bench_beam._NewtonTimer``), both over the iterations.
    """
    from bench_beam import _NewtonTimer


    model, _ = _rollup_model(n)
    walls, loops, r = [], [], None
    for _ in range(repeats):
        timer = _NewtonTimer()
        newton._newton = timer
        try:
            t0 = time.perf_counter()
            r = sr.solve(model)
            walls.append(time.perf_counter() - t0)
        finally:
            newton._newton = timer.inner
        loops.append(timer.total)
    its = int(sum(r.iterations))
    return float(np.median(walls)) / its, float(np.median(loops)) / its, its


def _peer_columns(row, avail, what, label, *args):
    """``row[peer] = _peer_call(what, peer, *args)`` for every peer; a failing
    peer gets ``None`` and a line in ``FAILURES`` (``label`` names the case)."""
    for peer in avail:
        try:
            row[peer] = _peer_call(what, peer, *args)
        except Exception as err:  # noqa: BLE001
            row[peer] = None
            print(f"{what} {peer} {label}: {err}")
            FAILURES.append(f"{what} {label}, {peer}: {type(err).__name__}: {err}")


def peer_extras(avail, quick):
    """Fewest load steps, time per iteration (targets)."""
    out = {"fewest_steps": [], "time_per_iteration": []}
    n = 32
    for key in ("rollup", "rollup_full", "bend45", "mattiasson3", "mattiasson10"):
        if key == "rollup_full":
            case = Case("rollup_full", "full-circle roll-up", None, [], np.zeros(3), None, "",
                        "", "", None, "rollup_full")

            def run(m, steps=1, **kw):
                model, beam = _rollup_model(m, turns=1.0)
                r = sr.solve(model, steps=steps, **kw)
                return r.positions(beam)[:, -1], r
            case.run = run
        else:
            case = CASES[key]
        row = {"case": key, "elements": n, "skfem_reissner": fewest_steps_ours(case, n)}
        _peer_columns(row, avail, "fewest_steps", key, key, n)
        out["fewest_steps"].append(row)
        print("fewest steps", row, flush=True)
    for n in ([1000] if quick else [1000, 10000]):
        wall, loop, its = time_per_iteration_ours(n)
        row = {"elements": n, "skfem_reissner": wall, "skfem_reissner_newton": loop,
               "iterations": its}
        _peer_columns(row, avail, "time_per_iteration", n, n)
        out["time_per_iteration"].append(row)
        print("time per iteration", row, flush=True)
    return out


# --------------------------------------------------------------------------- report
def _fmt(v, f=".2e"):
    return "-" if v is None else format(v, f)


def _cell(value):
    """A table cell's text with every bare ``|`` escaped (``\\|``): a pipe in a cell
    would split it in two."""
    return re.sub(r"(?<!\\)\|", r"\\|", str(value))


def _case_text(key, c):
    """The labels of a case in the report: those of its definition in ``CASES`` (a report
    read back with ``--from-json`` may carry older wording), else the report's."""
    case = CASES.get(key)
    names = ("title", "error_label", "ref_label", "ref_digits")
    return [_cell(getattr(case, n) if case is not None else c[n]) for n in names]


def _ratio_text(c):
    if c is None:
        return "-"
    if c["kind"] == "bound":
        return f"{c['ratio']:.2g} ({c['note']})"
    return (f"{c['ratio']:.2g} (range {c['min']:.2g}-{c['max']:.2g}, errors "
            f"{c['errors'][0]:.0e}-{c['errors'][1]:.0e})")


def targets(report):
    lines = []
    tpi = report.get("peers", {}).get("time_per_iteration", [])
    ok = [r for r in tpi if r.get("exactframe")]
    if ok:
        for r in ok:
            for key, what in (("skfem_reissner", "solve() wall / it"),
                              ("skfem_reissner_newton", "Newton loop / it")):
                if not r.get(key):
                    continue
                ratio = r[key] / r["exactframe"]
                state = "met" if ratio <= 0.5 else f"not met (by a factor {ratio / 0.5:.2f})"
                lines.append(f"| (a) time per Newton iteration <= 0.5 x ExactFrame's, roll-up, "
                             f"{r['elements']:g} elements, ours as {what} | "
                             f"{1e3 * r[key]:.3g} ms vs {1e3 * r['exactframe']:.3g} ms: "
                             f"ratio {ratio:.2f} | {state} |")
    else:
        lines.append("| (a) time per Newton iteration <= 0.5 x ExactFrame's | ExactFrame not "
                     "run | not measured |")
    ours = [r for r in report["rows"] if r["case"] == "bend45"]
    theirs = [r for r in report.get("peer_rows", []) if r["case"] == "bend45"
              and r["code"] == "exactframe"]
    ta = time_at_error(ours, "error_ref", 1e-4)
    tb = time_at_error(theirs, "error_ref", 1e-4) if theirs else None
    if ta and tb:
        state = "met" if ta <= tb else f"not met (by a factor {ta / tb:.2f})"
        lines.append(f"| (b) time to 1e-4 relative tip error, 45 degree bend <= ExactFrame's | "
                     f"{1e3 * ta:.3g} ms vs {1e3 * tb:.3g} ms | {state} |")
    else:
        lines.append(f"| (b) time to 1e-4 relative tip error, 45 degree bend <= ExactFrame's | "
                     f"ours {_fmt(ta and 1e3 * ta, '.3g')} ms, ExactFrame "
                     f"{_fmt(tb and 1e3 * tb, '.3g')} ms | not measured |")
    return lines


def markdown(report):
    cases = report["cases"]
    L = ["# Speed against error", "",
         "Work-precision sweeps from `python benchmarks/bench_precision.py` (or",
         "`python benchmarks/run_all.py`); raw numbers in `benchmarks/results/precision.json`",
         "and `precision.csv`. Machine: " + report["machine"].get("cpu", "?") + ", "
         + str(report["machine"].get("nproc", "?")) + " cores, shared (load average "
         + f"{report['machine'].get('loadavg_start')} at the start, "
         + f"{report['machine'].get('loadavg_end')} at the end), the compiled (numba) "
         "kernels in every case.",
         "",
         (f"Each mesh is twice the previous one, from a few elements until the self-convergence "
         f"error is below {TOL:g} or the mesh reaches {MAX_ELEMS:g} elements (the roll-up runs "
         "the whole list: it is exact on every mesh). Time: median of 5 solves in one process "
         "up to 256 elements, 3 up to 2048, 1 above (shear test: 1), set-up included "
         "(`sr.solve` from the built model)."), "",
         "Two error columns, each against its own reference:", "",
         ("* **error (published ref.)** — against the published reference (the values and their "
         "sources are in [verification.md](verification.md#references)). Where "
         "that reference has 5-6 digits (Mattiasson table, bend tip) or belongs to a slightly "
         "different model (Hetenyi: infinite Euler-Bernoulli beam; Newmark: Euler-Bernoulli "
         "layers), the error stops falling at that floor (column *floor* below)."),
         ("* **error (self-conv.)** — against the converged value of our own model: Richardson "
         "extrapolation (order 2) from two meshes finer than the sweep (column *self ref. "
         "meshes*); its own uncertainty is the change from the Richardson value of the next "
         "coarser pair. Shear test: Richardson from the sweep's two finest meshes with the "
         "observed order of the three finest, so its finest row is just the Richardson "
         "correction (an estimate); below the path-step resolution of the peak (next "
         "section) the shear-test errors are not resolved."), "",
         "![error against time, all cases](precision.png)", "",
         "## References and convergence rates", "",
         ("| case | error measure | published reference | floor | self ref. meshes | self ref. "
         "value | self ref. uncertainty | published ref. minus self ref. | rate (published) | "
         "rate (self-conv.) |"),
         "|---|---|---|---|---|---|---|---|---|---|"]
    for key, c in cases.items():
        s = c.get("self_reference") or {}
        L.append("| " + " | ".join(_case_text(key, c)) + " | "
                 f"{s.get('meshes', '-')} | "
                 f"{', '.join(f'{v:.10g}' for v in s.get('value', [])) or '-'} | "
                 f"{_fmt(s.get('uncertainty'), '.1e')} | {_fmt(c.get('ref_vs_self'), '.1e')} | "
                 f"{_fmt(c.get('rate_ref'), '.2f')} | {_fmt(c.get('rate_self'), '.2f')} |")
    L += ["", ("Rates: minus the least-squares slope of log(error) against log(elements), over "
          "the rows above 10x the floor (published) or above 1e-13 and coarser than the "
          "self-reference meshes (self-convergence); 2 is "
          "second order in the element length. *published ref. minus self ref.*: the error "
          "measure applied to the two references, i.e. the floor that the published column "
          "reaches."), ""]
    L += ["Notes:", "",
          ("* Two-layer slip: run with q = 1e-3 (midspan deflection 4.3e-6 L, still linear; "
           "the closed form is linear in q, so the relative error does not depend on it). With "
           "the q = 1e-6 of the tests (deflection 4e-9) the deflection scatters by ~1e-5 "
           "relative from mesh to mesh above ~500 elements instead of converging: Newton "
           "accepts a state when the position increment is below `displacement_tol` x model "
           "size (1e-10, absolute) and the residual cannot fall further against the 1e9 "
           "penalty springs, so tiny displacements are resolved only to that absolute level."),
          ("* Two-layer slip, self-convergence: at q = 1e-3 the same absolute tolerance still "
           "leaves ~1e-7 of the deflection on the finest meshes (16384 elements: "
           "4.3176785e-06 with the default tolerances, 4.3176789e-06 with `displacement_tol` "
           "and `rotation_tol` 1e-14), and the Richardson value of the two finest meshes "
           "amplifies it: a self-convergence column that levels off near 1e-6 and its rate "
           "measure that of Newton's tolerance, not of the discretisation (with the tight "
           "tolerances the 16384-element value agrees with the one before the bond points "
           "moved with their element ends to 1.1e-10)."),
          ("* Winkler: the Hetenyi value is the infinite Euler-Bernoulli beam; ours is a finite "
          "(lambda L = 20), shear-deformable (GA = 1e6) beam, which puts the published column's "
          "floor near the *published ref. minus self ref.* value; the published error dips "
          "below it where the discretisation error crosses that difference."),
          ("* Times on a shared 2-core machine: the numba kernel runs two threads, and when "
          "another process holds a core each parallel region waits for a time slice, which "
          "adds milliseconds to the smallest solves. Compare the load averages above."), ""]
    sh = report.get("shear_study")
    if sh:
        L += ["## Shear test: path-step resolution of the peak", "",
              ("The peak force is the largest force of the converged path points "
              "(`Result.limit_points` are turns of the load factor, i.e. of the imposed "
              "displacement, which come just after the force peak, not the peak itself). Its "
              f"path-step error, on one mesh ({sh[0]['elements']} elements per beam) with "
              "several arc-length controls: `max_arc_length` bounds the arc length relative "
              "to the first step, `target_iterations` shrinks it where Newton needs more "
              "iterations (near the peak); the last run stops after the peak (`max_steps`). "
              "*diff.*: relative to the largest peak of the study. The sweep uses "
              f"`max_arc_length={SHEAR_ARC}`, `target_iterations=5` (the default "
              "`max_arc_length=2` steps over the peak)."), "",
              ("| max_arc_length | target_iterations | path steps | peak at step | Newton "
              "iterations | time (s) | peak force | diff. |"), "|---|---|---|---|---|---|---|---|"]
        for r in sh:
            L.append(f"| {r['max_arc_length']} | {r['target_iterations']} | {r['steps']} | "
                     f"{r['peak_step']} | {r['iterations']} | {r['time_s']:.1f} | "
                     f"{r['peak']:.6f} | {r['vs_best']:.1e} |")
        L += ["", ("The path-step part of the shear-test error is about the *diff.* of the "
              f"`max_arc_length={SHEAR_ARC}` row; the mesh part is the self-convergence "
              "column of the sweep."), ""]
    L += ["## Sweeps", "",
          ("*error (estimated)*: the error estimate every result carries "
           "(`result.error_estimate`, docs/index.md \"Error estimates\"; the shear test's "
           "`peak_error`) in the case's error measure; *estimated / true*: over the "
           "self-convergence error (the published-reference error for the roll-up; '-' where "
           "the true error is at round-off); (n.r.): the estimate says it is not reliable "
           "(observed order outside 1.5 to 3 on the next coarser meshes). *estimate / solve "
           "time*: the estimate's time over the solve's, in one process."), ""]
    for key, c in cases.items():
        rows = [r for r in report["rows"] if r["case"] == key]
        L += [f"### {c['title']}", "", f"![{key}](precision_{key}.png)", "",
              ("| elements | error (published ref.) | error (self-conv.) | error (estimated) | "
              "estimated / true | load steps | Newton iterations | time (ms) | estimate / "
              "solve time |"), "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            ratio = r.get("est_over_true")
            flag = "" if r.get("est_reliable", True) else " (n.r.)"
            cost = r.get("estimate_s")
            L.append(f"| {r['elements']} | {_fmt(r['error_ref'])} | {_fmt(r['error_self'])} | "
                     f"{_fmt(r.get('error_est'))}{flag} | {_fmt(ratio, '.2f')} | "
                     f"{r['steps']} | {r['iterations']} | {r['time_s'] * 1e3:.2f} | "
                     f"{_fmt(cost and cost / r['time_s'], '.2f')} |")
        L.append("")
    L += ["## Peers", ""]
    p = report.get("peers", {})
    if not p.get("available"):
        L += [f"Peers skipped: {p.get('note') or 'none available'}.", ""]
    else:
        L += ["Peers: " + ", ".join(f"{k} {v}" for k, v in p["available"].items())
              + (f" ({p['note']})" if p.get("note") else "") + ". Same cases and mesh sizes "
              "(`benchmarks/peers.py`), errors computed here from their tip with the same "
              "measures and references; the peers' times are theirs (`time_s` of "
              "`peers.run`, median of as many runs as ours). The peers run the beam cases "
              "(roll-up, Mattiasson, bend): the foundation, the two-layer slip and the shear "
              "test need contact distributed along the beam, which the peers' beam elements "
              "do not have (springs at the nodes would be a different model).", "",
              ("Our time over the peer's at equal error (log-time interpolated against "
              "log-error on the lower envelope of each work-precision curve, median over the "
              "overlapping error range; <1 means we are faster). Where the error ranges do not "
              "overlap, a bound: the cheapest run of the code that is below the other's best "
              "error, over the other's most precise run. *at 1e-x*: the ratio at that "
              "self-convergence error (where both curves reach it)."), "",
              ("| case | peer | vs published ref. | vs self-conv. ref. | at 1e-3 | at 1e-4 | "
              "at 1e-6 | at 1e-8 |"), "|---|---|---|---|---|---|---|---|"]
        for c in p.get("equal_error", []):
            at = c.get("at_error_self", {})
            L.append(f"| {_cell(c['case'])} | {_cell(c['peer'])} | {_cell(_ratio_text(c['ref']))} | "
                     f"{_cell(_ratio_text(c['self']))} | "
                     + " | ".join(_fmt(at.get(k), ".2g") for k in ("0.001", "0.0001", "1e-06",
                                                                     "1e-08")) + " |")
        L += ["", "Peers' sweeps:", "",
              ("| case | peer | elements | error (published ref.) | error (self-conv.) | "
              "load steps | Newton iterations | time (ms) |"), "|---|---|---|---|---|---|---|---|"]
        for r in report.get("peer_rows", []):
            L.append(f"| {_cell(r['case'])} | {_cell(r['code'])} | {r['elements']} | "
                     f"{_fmt(r['error_ref'])} | "
                     f"{_fmt(r['error_self'])} | {r['steps']} | {r['iterations']} | "
                     f"{r['time_s'] * 1e3:.2f} |")
        names = ["skfem_reissner", *p["available"]]
    if p.get("available") and p.get("fewest_steps"):
        L += ["", (f"Fewest equal load steps that converge ({p['fewest_steps'][0]['elements']} "
              "elements; ours: `sr.solve(model, steps=k, grow=1)` for k = 1, 2, 4, ... without "
              "a cut-back; peers: `peers.fewest_steps`):"), "",
              "| case | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
        for r in p["fewest_steps"]:
            L.append(f"| {_cell(r['case'])} | "
                     + " | ".join(_cell(r.get(k)) for k in names) + " |")
        cols = ["skfem_reissner", "skfem_reissner_newton", *p["available"]]
        L += ["", ("Time per Newton iteration, half-circle roll-up (ours: wall time of "
              "`sr.solve` over its Newton iterations, set-up included, and the time in the "
              "Newton loops only, median of 3; peers: `peers.time_per_iteration`, their solve "
              "time over their iterations, model building excluded):"), "",
              "| elements | iterations (ours) | " + " | ".join(f"{k} (ms)" for k in cols)
              + " |", "|---" * (len(cols) + 2) + "|"]
        for r in p["time_per_iteration"]:
            L.append(f"| {r['elements']:g} | {r.get('iterations')} | " + " | ".join(
                _fmt(r.get(k) and 1e3 * r[k], ".3g") for k in cols) + " |")
        L.append("")
        if p.get("failures"):
            L += [(f"Peer calls that failed or took more than {PEER_TIMEOUT:g} s (the sweep of "
                  "that peer and case stops there):"), "", *[f"* {f}" for f in p["failures"]],
                  ""]
    L += ["## Targets", "", "| target | measured | status |", "|---|---|---|", *targets(report),
          ""]
    return "\n".join(L) + "\n"


def plots(report, docs):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("no plots: matplotlib missing")
        return
    docs.mkdir(parents=True, exist_ok=True)
    allrows = report["rows"] + report.get("peer_rows", [])

    def draw(ax, key, label_prefix=""):
        for k, code in enumerate(dict.fromkeys(r["code"] for r in allrows if r["case"] == key)):
            sel = [r for r in allrows if r["case"] == key and r["code"] == code]
            for column, style in (("error_self", "-"), ("error_ref", ":")):
                pts = [(r["time_s"], max(r[column], 1e-16)) for r in sel
                       if r[column] is not None]
                if pts:
                    t, e = zip(*pts)
                    ref = "self-conv." if column == "error_self" else "published"
                    ax.loglog(t, e, "o" + style, ms=3, color=f"C{k}",
                              label=f"{label_prefix}{code}, {ref}")

    for key, c in report["cases"].items():
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        draw(ax, key)
        ax.axhline(TOL, color="0.6", lw=0.8)
        ax.set_title(c["title"])
        ax.set_xlabel("solve time (s)")
        ax.set_ylabel(c["error_label"])
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(docs / f"precision_{key}.png", dpi=100)
        plt.close(fig)
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for k, (key, c) in enumerate(report["cases"].items()):
        sel = [r for r in report["rows"] if r["case"] == key]
        col = "error_self" if any(r["error_self"] is not None for r in sel) else "error_ref"
        pts = [(r["time_s"], max(r[col], 1e-16)) for r in sel if r[col] is not None]
        if pts:
            t, e = zip(*pts)
            ax.loglog(t, e, "o-", ms=3, color=f"C{k}", label=c["title"])
    ax.axhline(TOL, color="0.6", lw=0.8)
    ax.set_xlabel("solve time (s)")
    ax.set_ylabel("error of each case (self-convergence reference)")
    ax.set_title("skfem_reissner: error against time")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(docs / "precision.png", dpi=110)
    plt.close(fig)


CSV_FIELDS = ["case", "code", "elements", "error_ref", "error_self", "error_est",
              "est_over_true", "est_reliable", "steps", "iterations", "converged", "time_s",
              "estimate_s", "repeats"]


def write(report, results, docs):
    results.mkdir(parents=True, exist_ok=True)
    docs.mkdir(parents=True, exist_ok=True)
    (results / "precision.json").write_text(json.dumps(report, indent=1) + "\n")
    with (results / "precision.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in report["rows"] + report.get("peer_rows", []):
            w.writerow(r)
    text = markdown(report)
    old = docs / "precision.md"
    if old.exists() and REFINE_SECTION in old.read_text():
        # the section of bench_refine.py's figures stays (to the end of the file)
        kept = old.read_text()
        text = text.rstrip("\n") + "\n\n" + kept[kept.index(REFINE_SECTION):]
    (docs / "precision.md").write_text(text)
    plots(report, docs)


#: The section of docs/precision.md with the figures of bench_refine.py (kept).
REFINE_SECTION = "## Refinement to a tolerance"


def _machine():
    try:
        from bench_beam import machine
        return machine()
    except Exception as err:  # noqa: BLE001 - informational only
        return {"error": str(err)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="three meshes per case, coarse self references, no peers' sweeps")
    ap.add_argument("--cases", nargs="*", default=None, choices=list(CASES))
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--results", default=str(ROOT / "benchmarks" / "results"))
    ap.add_argument("--docs", default=str(ROOT / "docs"))
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--from-json", action="store_true",
                    help="only rebuild the markdown, CSV and plots from precision.json")
    args = ap.parse_args(argv)
    if args.from_json:
        report = json.loads((Path(args.results) / "precision.json").read_text())
        write(report, Path(args.results), Path(args.docs))
        return report
    info = _machine()
    t_start = time.perf_counter()
    sr.solve(_rollup_model(2)[0])  # numba compile / cache load before timing
    report = {"machine": info, "tolerance": TOL, "max_elements": MAX_ELEMS, "quick": args.quick,
              "cases": {}, "rows": [], "peer_rows": []}
    avail, note = ({}, "--no-peers") if args.no_peers else peers_available()
    if args.quick and avail:
        note = ((note + "; ") if note else "") + "--quick: peers not swept"
    report["peers"] = {"available": avail, "note": note}
    print("peers:", avail or "none", f"({note})" if note else "", flush=True)
    for key in args.cases or list(CASES):
        case = CASES[key]
        meshes = QUICK_MESHES.get(key, case.meshes[:3]) if args.quick else case.meshes
        selfref = self_reference(case, args.quick)
        sref = None if selfref is None else np.array(selfref["value"])
        if key == "rollup":
            sref = case.reference  # exact for the model
            selfref = {"meshes": "exact", "value": sref.tolist(), "uncertainty": 0.0}
        rows = sweep(case, meshes, sref)
        if key == "shear":
            selfref = shear_self_reference(rows)
        for row in rows:
            true = row["error_ref"] if key == "rollup" else row["error_self"]
            est = row.get("error_est")
            row["est_over_true"] = (est / true if est is not None and true is not None
                                    and true > ROUNDOFF else None)
        report["rows"] += rows
        floor = case.error(sref, case.reference) if (
            sref is not None and np.all(np.isfinite(case.reference))) else None
        report["cases"][key] = {
            "title": case.title, "error_label": case.error_label, "ref_label": case.ref_label,
            "ref_digits": case.ref_digits, "reference": case.reference.tolist(),
            "self_reference": selfref, "ref_vs_self": floor,
            "rate_ref": None if key == "rollup" else rate(rows, "error_ref", 10 * (floor or 0.0)),
            "rate_self": None if key == "rollup" else rate(
                rows[:-1] if key == "shear" else [r for r in rows if case.self_meshes is None
                                                  or r["elements"] < case.self_meshes[0]],
                "error_self"),
        }
        if avail and not args.quick and case.peer_case:
            for peer in avail:
                report["peer_rows"] += peer_sweep(case, peer, case.meshes, sref)
    if "shear" in (args.cases or CASES) and not args.quick:
        report["shear_study"] = shear_study(args.quick)
    if avail and not args.quick:
        report["peers"].update(peer_extras(avail, args.quick))
        eq = []
        for key, case in CASES.items():
            ours = [r for r in report["rows"] if r["case"] == key]
            for peer in avail:
                theirs = [r for r in report["peer_rows"] if r["case"] == key and r["code"] == peer]
                if ours and theirs:
                    at = {}
                    for e in (1e-3, 1e-4, 1e-6, 1e-8):
                        ta = time_at_error(ours, "error_self", e)
                        tb = time_at_error(theirs, "error_self", e)
                        at[f"{e:g}"] = ta / tb if ta and tb else None
                    eq.append({"case": key, "peer": peer,
                               "ref": equal_error_ratio(ours, theirs, "error_ref"),
                               "self": equal_error_ratio(ours, theirs, "error_self"),
                               "at_error_self": at})
        report["peers"]["equal_error"] = eq
        report["peers"]["failures"] = FAILURES
    _close_pool()
    report["machine"]["loadavg_end"] = _loadavg()
    report["wall_s"] = time.perf_counter() - t_start
    print(f"bench_precision: {report['wall_s']:.0f} s", flush=True)
    if not args.no_write:
        write(report, Path(args.results), Path(args.docs))
    return report


def _loadavg():
    try:
        import os
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return None


if __name__ == "__main__":
    main()
