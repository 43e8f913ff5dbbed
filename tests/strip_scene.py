"""A fast scene for studies and calibration (shared by their tests)."""

# A strip on a tanh foundation, pulled along its axis at one end past the
# peak of the bond (arc length with a constant arc length: the path points
# move smoothly with the law's values). About 0.2-0.4 s per run.
SCENE = """
[solver]
method = "arc-length"
initial_increment = 0.04
max_arc_length = 1.0

[output]
vtk = false

[sections.s]
kind = "stiffness"
EA = 1.0e6
GA2 = 1.0e6
GA3 = 1.0e6
GJ = 1.0e5
EI2 = 1.0e5
EI3 = 1.0e5

[[layers]]
name = "strip"
section = "s"
line = { start = [0, 0, 0], end = [20, 0, 0], nelems = 4 }

[[supports]]
layer = "strip"
at = "end"
type = "prescribe"
displacement = [0.15, 0.0, 0.0]
rotation = [0.0, 0.0, 0.0]

[[interfaces]]
a = "strip"
law = { kind = "tanh", k = K, d0 = D0, w = 0.02 }
"""


def scene_text(k: float, d0: float) -> str:
    return SCENE.replace("K,", f"{k!r},").replace("D0,", f"{d0!r},")
