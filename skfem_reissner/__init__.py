"""Geometrically exact 3-D Reissner beams with quaternion rotations on scikit-fem.

The package's layout, imports running downward only:

* :mod:`~skfem_reissner.math`: rotations (unit quaternions, exponential and
  logarithm, tangent maps) and the compiled 3 x 3 algebra of the kernels;
* :mod:`~skfem_reissner.mesh`: line meshes in 3-D, mesh files, the beam dofs,
  the mapping of a line mesh;
* :mod:`~skfem_reissner.beam`: sections, frames, element geometry, the
  compiled element kernel, loads given as scikit-fem forms;
* :mod:`~skfem_reissner.interface`: laws, pairing, interfaces and their
  compiled passes;
* :mod:`~skfem_reissner.linalg`: assembly, band storage, band LU, the
  assemble-in-sweep solve (nothing of beams);
* :mod:`skfem_reissner.model`: beams, supports, loads and interfaces of a
  problem;
* :mod:`~skfem_reissner.solvers`: the discrete system, state, Newton, path
  following, results, error estimates and refinement;
* :mod:`~skfem_reissner.post`: recorders, VTK, pictures;
* :mod:`~skfem_reissner.apps`: the shear test, parameter studies, calibration;
* on top: :mod:`~skfem_reissner.scene` (scene files),
  :mod:`~skfem_reissner.runs` (streamed runs), :mod:`~skfem_reissner.cli`,
  :mod:`~skfem_reissner.testing` (conformance checks).

The modules of the flat layout of earlier versions (``skfem_reissner.laws``,
``skfem_reissner.shear_test``, ``skfem_reissner.solver``, ...) stay
importable under their old names (:data:`MOVED_MODULES`).
"""

__version__ = "0.1.0"

from .beam.frames import frame_matrices, frames_from_matrices, node_frames, node_tangents
from .beam.section import Section, SectionShape
from .interface import laws
from .mesh.dofs import BEAM_DOFNAMES, ElementLineBeamP1, beam_basis, dof_index
from .mesh.files import load_mesh, save_mesh
from .mesh.mapping import MappingLine3D, line_basis
from .mesh.meshes import (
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
from .solvers.adaptive import (
    RefinementError,
    RefinementSettings,
    ToleranceNotMet,
    UnreliableEstimate,
)
from .solvers.newton import Checkpoint, StepObserver, solve
from .solvers.path import ArcLengthSettings, solve_path
from .solvers.result import Result, load_result
from .solvers.settings import NewtonSettings
from .solvers.state import State
from .solvers.system import DiscreteSystem, MechanismError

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
    "DiscreteSystem",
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

#: Old module names (the flat layout of earlier versions) and the modules that
#: hold their contents now; ``import skfem_reissner.shear_test`` gives
#: :mod:`skfem_reissner.apps.shear_test` itself (:mod:`._moved`).
MOVED_MODULES = {
    "rotations": "math.rotations",
    "meshes": "mesh.meshes",
    "mesh_io": "mesh.files",
    "dofs": "mesh.dofs",
    "mapping": "mesh.mapping",
    "section": "beam.section",
    "frames": "beam.frames",
    "beam_kernels": "beam.geometry",
    "form_loads": "beam.form_loads",
    "laws": "interface.laws",
    "interfaces": "interface.interfaces",
    "interface_kernels": "interface.kernels",
    "assembly": "linalg.assembly",
    "solver": "solvers.newton",
    "path": "solvers.path",
    "adaptive": "solvers.adaptive",
    "estimates": "solvers.estimates",
    "vtk": "post.vtk",
    "plot": "post.plot",
    "recorders": "post.recorders",
    "shear_test": "apps.shear_test",
    "study": "apps.study",
    "sweep": "apps.sweep",
    "calibrate": "apps.calibrate",
}

from ._moved import install as _install_moved

_install_moved(__name__, MOVED_MODULES)

# The modules of optional extras (dask), ``sr.sweep`` and ``sr.calibrate``, are
# imported when first used, as attributes of the package (like the other moved
# modules); each is also callable as its main function: ``sr.sweep(scene,
# vary)``, ``sr.calibrate(scene, measured, fit)``.


def __getattr__(name: str):
    # the lazy modules, and the old names of moved modules (``sr.estimates``)
    if name in MOVED_MODULES:
        import importlib

        return importlib.import_module(f".{MOVED_MODULES[name]}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
