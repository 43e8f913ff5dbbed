"""Write the gmsh line meshes of ``shear_test_mesh.toml`` (``skfem_reissner/examples/``).

``shear_lower.geo`` / ``shear_upper.geo`` are the gmsh sources of the same
meshes; this script writes the equivalent ``.msh`` files without gmsh:
``python skfem_reissner/examples/meshes/write_shear_meshes.py``.
"""

from pathlib import Path

import numpy as np

import skfem_reissner as sr

HERE = Path(__file__).parent
N, L, OVERLAP, T = 48, 50.0, 25.0, 2.0


def write(folder: Path = HERE) -> tuple[Path, Path]:
    lower = sr.line_mesh([0, 0, 0], [L, 0, 0], N)
    xl = lower.p[0, lower.t].mean(axis=0)
    lower = lower.with_subdomains({"free": np.flatnonzero(xl < L - OVERLAP),
                                   "bond": np.flatnonzero(xl >= L - OVERLAP)})
    upper = sr.line_mesh([L - OVERLAP, 0, T], [2 * L - OVERLAP, 0, T], N)
    xu = upper.p[0, upper.t].mean(axis=0)
    upper = upper.with_subdomains({"bond": np.flatnonzero(xu <= L),
                                   "free": np.flatnonzero(xu > L)})
    paths = folder / "shear_lower.msh", folder / "shear_upper.msh"
    sr.save_mesh(lower, paths[0])
    sr.save_mesh(upper, paths[1])
    return paths


if __name__ == "__main__":
    print(*write(), sep="\n")
