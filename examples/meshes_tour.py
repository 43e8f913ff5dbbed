"""A tour of the line meshes: build an arc, a helix and a polyline in 3-D and
integrate their lengths with a scikit-fem Functional through the embedded
line mapping.

The mesh integrates along its chords, so the integral equals the sum of the
chord lengths to rounding and approaches the length of the smooth curve as the
mesh is refined.
"""

import numpy as np
from skfem import Functional

from skfem_reissner import (
    arc_mesh,
    element_lengths,
    helix_mesh,
    line_basis,
    node_frames,
    polyline_mesh,
)


@Functional
def length(w):
    return 1.0 + 0.0 * w.x[0]


radius, angle = 2.0, 0.75 * np.pi
helix_radius, pitch, turns = 0.5, 0.3, 3.0
corners = np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0], [3, 4, 12]], dtype=float)

cases = [
    ("arc", arc_mesh(radius, angle, 24), radius * angle),
    ("helix", helix_mesh(helix_radius, pitch, turns, 180),
     turns * np.hypot(2 * np.pi * helix_radius, pitch)),
    ("polyline", polyline_mesh(corners), 3.0 + 4.0 + 12.0),
]

rows = []
for name, mesh, exact in cases:
    integral = length.assemble(line_basis(mesh))
    chords = element_lengths(mesh).sum()
    assert abs(integral - chords) <= 1e-12 * chords, (name, integral, chords)
    assert abs(integral - exact) <= 1e-3 * exact, (name, integral, exact)
    frames = node_frames(mesh)
    assert np.allclose(np.linalg.norm(frames, axis=0), 1.0)
    rows.append((name, mesh.nelements, integral, chords, exact))


if __name__ == "__main__":
    print(f"{'mesh':<10}{'elements':>9}{'Functional':>16}{'chord sum':>16}{'curve length':>16}")
    for name, nelems, integral, chords, exact in rows:
        print(f"{name:<10}{nelems:>9}{integral:>16.12f}{chords:>16.12f}{exact:>16.12f}")
