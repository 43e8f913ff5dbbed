"""A two-layer cantilever with a delamination, driven by mesh files.

The layers are gmsh line meshes (``examples/meshes/*.geo`` are their
sources; this script writes the equivalent ``.msh`` files into
``out/delaminated_cantilever`` and reads them back, so no gmsh is needed). The lower
layer carries the physical groups "bonded" and "delaminated"; the interface
is bonded on the "bonded" group only. The example checks that the tip
deflection lies between the fully bonded and the free answer.
"""

from pathlib import Path

import numpy as np

import skfem_reissner as sr
from skfem_reissner.interface.laws import Linear

OUT = Path("out") / "delaminated_cantilever"  # the .msh files are written here
L, EA, EI, P, N = 1.0, 1e4, 1.0, 1e-6, 40
H = np.sqrt(12 * EI / EA)
DELAMINATED = 0.3  # length of the crack at the free end


def write_meshes(folder: Path) -> tuple[Path, Path]:
    """The two layer meshes as gmsh files with physical groups."""
    folder.mkdir(parents=True, exist_ok=True)
    lower = sr.line_mesh([0, 0, -H / 2], [L, 0, -H / 2], N)
    x = lower.p[0, lower.t].mean(axis=0)
    lower = lower.with_subdomains({"bonded": np.flatnonzero(x < L - DELAMINATED),
                                   "delaminated": np.flatnonzero(x >= L - DELAMINATED)})
    upper = sr.line_mesh([0, 0, H / 2], [L, 0, H / 2], N).with_subdomains(
        {"layer": np.arange(N)})
    paths = folder / "lower.msh", folder / "upper.msh"
    sr.save_mesh(lower, paths[0])
    sr.save_mesh(upper, paths[1])
    return paths


def tip_deflection(lower_mesh, upper_mesh, region) -> float:
    section = sr.Section(EA, 1e9, 1e9, 1.0, EI, EI)
    lower = sr.Beam(lower_mesh, section, name="lower")
    upper = sr.Beam(upper_mesh, section, name="upper")
    model = sr.Model([lower, upper])
    model.clamp(lower, "start")
    model.clamp(upper, "start")
    if region is not None:
        model.interface(lower, upper, Linear([1e5, 1e9, 1e9]), offset_a=[0, 0, H / 2],
                        offset_b=[0, 0, -H / 2], region=region)
    model.force(upper, "end", [0.0, 0.0, -P])
    result = sr.solve(model)
    assert result.converged
    return -result.displacements(upper)[2, -1]


lower_path, upper_path = write_meshes(OUT)
lower_mesh, upper_mesh = sr.load_mesh(lower_path), sr.load_mesh(upper_path)
assert set(lower_mesh.subdomains) >= {"bonded", "delaminated"}
w_delaminated = tip_deflection(lower_mesh, upper_mesh, "bonded")
w_bonded = tip_deflection(lower_mesh, upper_mesh, ["bonded", "delaminated"])
w_free = tip_deflection(lower_mesh, upper_mesh, None)
assert abs(w_free / (P * L**3 / (3 * EI)) - 1) < 1e-3  # the upper layer alone
assert w_bonded < w_delaminated < w_free

if __name__ == "__main__":
    print(f"tip deflection: bonded {w_bonded:.4e}, delaminated over {DELAMINATED} "
          f"{w_delaminated:.4e}, free {w_free:.4e}")
