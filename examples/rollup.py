"""Roll-up of a straight cantilever into a full circle and a double circle.

An end moment M = 2 pi k EI / L bends the beam into k full turns. Constant
curvature is exact for the strain-based element: one element, one load step.
"""

import numpy as np

import skfem_reissner as sr

L, EI = 1.0, 2.0
section = sr.Section(EA=1e4, GA2=1e4, GA3=1e4, GJ=1.0, EI2=EI, EI3=EI)
results = {}
for turns in (1, 2):
    for nelems in (1, 16):
        beam = sr.Beam(sr.line_mesh([0, 0, 0], [L, 0, 0], nelems), section)
        model = sr.Model([beam])
        model.clamp(beam, "start")
        model.moment(beam, "end", [0.0, 0.0, 2 * np.pi * turns * EI / L])
        result = sr.solve(model, steps=1)
        tip = result.positions(beam)[:, -1]
        assert result.converged and len(result.load_factors) == 2  # one load step
        assert np.abs(tip).max() < 1e-10 * L  # back at the clamp
        results[turns, nelems] = (np.abs(tip).max(), result.iterations[-1])

if __name__ == "__main__":
    for (turns, nelems), (err, its) in results.items():
        print(f"{turns} turn(s), {nelems:2d} element(s): |tip| = {err:.1e}, {its} Newton iterations")
