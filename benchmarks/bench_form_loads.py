"""Cost of scikit-fem forms as loads against the built-in loads they stand for.

Run from the repository root::

    python benchmarks/bench_form_loads.py

Cases (cantilever of length 2, EI = 100, clamped at the start):

foundation
    Springs k = 50 on the centre line and an end force (0, 30, 10):
    ``model.load(beam, springs, tangent=springs_derivative, scaled=False)``
    against ``model.foundation(beam, laws.Linear(50))`` (the same equations).
uniform
    A uniform load along y: ``model.load(beam, LinearForm(q v[1]))`` against
    ``model.distributed_force`` (a dead form is assembled once; the built-in
    distributed load takes the numpy element kernel).

For each case and size the script times whole ``solve`` runs (median of 5,
after one warm-up run) and prints the time per Newton iteration and the ratio
forms / built-in measured in the same run.
"""

from __future__ import annotations

import statistics
import time

from skfem import BilinearForm, LinearForm

import skfem_reissner as sr
from skfem_reissner.interface import laws

SECTION = sr.Section(1e4, 1e4, 1e4, 50.0, 100.0, 100.0)
K = 50.0


@LinearForm
def springs(v, w):
    return -K * (w["u"][0] * v[0] + w["u"][1] * v[1] + w["u"][2] * v[2])


@BilinearForm
def springs_derivative(u, v, w):
    return -K * (u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


UNIFORM = LinearForm(lambda v, w: 1.0 * v[1])


def model(case: str, nelems: int, forms: bool):
    beam = sr.Beam(sr.line_mesh([0, 0, 0], [2, 0, 0], nelems), SECTION)
    m = sr.Model([beam])
    m.clamp(beam, "start")
    if case == "foundation":
        m.force(beam, "end", [0, 30.0, 10.0])
        if forms:
            m.load(beam, springs, tangent=springs_derivative, scaled=False)
        else:
            m.foundation(beam, laws.Linear(K))
    elif forms:
        m.load(beam, UNIFORM)
    else:
        m.distributed_force(beam, [0, 1.0, 0])
    return m


def timed(m) -> tuple[float, int]:
    sr.solve(m)  # warm-up
    runs, its = [], 0
    for _ in range(5):
        t = time.perf_counter()
        r = sr.solve(m)
        runs.append(time.perf_counter() - t)
        its = sum(r.iterations)
    return statistics.median(runs), its


def main() -> None:
    print(f"{'case':<11} {'nelems':>6} {'its':>4} {'forms ms/it':>12} {'built-in ms/it':>15} "
          f"{'ratio':>6}")
    for case in ("foundation", "uniform"):
        for n in (8, 64, 512):
            tf, itf = timed(model(case, n, True))
            tb, itb = timed(model(case, n, False))
            print(f"{case:<11} {n:>6} {itf:>4} {1e3 * tf / itf:>12.2f} {1e3 * tb / itb:>15.2f} "
                  f"{tf / itf / (tb / itb):>6.2f}")


if __name__ == "__main__":
    main()
