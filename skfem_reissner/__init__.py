"""Geometrically exact 3-D Reissner beams with quaternion rotations on scikit-fem."""

__version__ = "0.1.0"

from . import laws
from .adaptive import RefinementError, RefinementSettings, ToleranceNotMet, UnreliableEstimate
from .dofs import BEAM_DOFNAMES, ElementLineBeamP1, beam_basis, dof_index
from .frames import frame_matrices, frames_from_matrices, node_frames, node_tangents
from .mapping import MappingLine3D, line_basis
from .mesh_io import load_mesh, save_mesh
from .meshes import (
    arc_mesh,
    chain_nodes,
    element_lengths,
    helix_mesh,
    line_mesh,
    mesh_length,
    path_mesh,
    polyline_mesh,
    validate_line_mesh,
    with_end_boundaries,
)
from .model import Beam, Model
from .path import ArcLengthSettings, solve_path
from .section import Section, SectionShape
from .solver import (
    Checkpoint,
    MechanismError,
    NewtonSettings,
    Result,
    State,
    StepObserver,
    load_result,
    solve,
)

#: :func:`solve` under a name that ``from skfem_reissner import *`` exports:
#: ``solve`` itself is left out of ``__all__`` so that the star import does not
#: replace :func:`skfem.solve` in scikit-fem scripts (``from skfem import *``).
solve_model = solve

# ``solve`` and ``__version__`` are left out of ``__all__``: ``from skfem import *``
# exports both, and a star import of this package must not replace them.
__all__ = [
    "BEAM_DOFNAMES",
    "ArcLengthSettings",
    "Beam",
    "Checkpoint",
    "ElementLineBeamP1",
    "MappingLine3D",
    "MechanismError",
    "Model",
    "NewtonSettings",
    "RefinementError",
    "RefinementSettings",
    "Result",
    "Section",
    "SectionShape",
    "State",
    "StepObserver",
    "ToleranceNotMet",
    "UnreliableEstimate",
    "arc_mesh",
    "beam_basis",
    "chain_nodes",
    "dof_index",
    "element_lengths",
    "frame_matrices",
    "frames_from_matrices",
    "helix_mesh",
    "laws",
    "line_basis",
    "line_mesh",
    "load_mesh",
    "load_result",
    "mesh_length",
    "node_frames",
    "node_tangents",
    "path_mesh",
    "polyline_mesh",
    "save_mesh",
    "solve_model",
    "solve_path",
    "sweep",
    "validate_line_mesh",
    "with_end_boundaries",
]

#: Modules of optional extras (dask), imported when first used; each module is
#: also callable as its main function: ``sr.sweep(scene, vary)``,
#: ``sr.calibrate(scene, measured, fit)``.
_LAZY = ("sweep", "calibrate")


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
