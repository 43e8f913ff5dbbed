"""Bathe-Bolourchi 45-degree bend: a curved cantilever under a tip load out of its plane.

Checks the tip position against the converged reference (an independent ODE shooting
solution of the same continuum problem, six digits; docs/verification.md, "References")
and shows second-order convergence under mesh refinement.
"""

import numpy as np

import skfem_reissner as sr

CONVERGED = np.array([47.1504, 15.6848, 53.4749])  # P = 600


def tip(nelems: int) -> np.ndarray:
    mesh = sr.arc_mesh(radius=100.0, angle=np.pi / 4, nelems=nelems)
    section = sr.Section(EA=1e7, GA2=5e6, GA3=5e6, GJ=5e6 / 6, EI2=1e7 / 12, EI3=1e7 / 12)
    beam = sr.Beam(mesh, section)
    model = sr.Model([beam])
    model.clamp(beam, "start")
    model.force(beam, "end", [0.0, 0.0, 600.0])
    result = sr.solve(model, steps=4)
    assert result.converged and max(result.iterations) <= 5
    return result.positions(beam)[:, -1]


meshes = [8, 16, 32, 64]
errors = np.array([np.abs(tip(n) - CONVERGED).max() / 100.0 for n in meshes])
rate = np.polyfit(np.log(1.0 / np.array(meshes)), np.log(errors), 1)[0]
assert errors[-1] < 1e-4 and abs(rate - 2.0) < 0.15

if __name__ == "__main__":
    for n, e in zip(meshes, errors):
        print(f"{n:4d} elements: tip error {e:.2e} R")
    print(f"rate {rate:.2f}")
