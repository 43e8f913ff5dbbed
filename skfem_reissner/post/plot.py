"""Pictures of results: 3-D views with pyvista and curves with matplotlib.

Both libraries are optional (``pip install "skfem-reissner[vtk,plot]"``) and
imported inside the functions. The 3-D views show the meshes of
:mod:`skfem_reissner.post.vtk`.

On a machine without a display, :func:`screenshot` renders off screen; on
Linux without ``DISPLAY`` it asks VTK for an EGL render window
(``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, unless that variable is
already set) before pyvista is imported.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # pragma: no cover
    import meshio
    import pyvista

    from ..solvers.result import Result

__all__ = ["plot_curve", "plot_step", "rendering_available", "screenshot", "to_pyvista"]

_PROBE = """
import pyvista
p = pyvista.Plotter(off_screen=True, window_size=(16, 16))
p.add_mesh(pyvista.Sphere())
img = p.screenshot(return_img=True)
p.close()
assert img.shape[:2] == (16, 16) and len(set(img.reshape(-1).tolist())) > 1
"""

_probe_result: tuple[bool, str] | None = None


def _prepare_environment() -> None:
    """Choose an off-screen OpenGL window on Linux machines without a display."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") \
            and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def _import_pyvista():
    _prepare_environment()
    try:
        import pyvista
    except ImportError as err:  # pragma: no cover - depends on the installation
        raise ImportError(
            "3-D plots need pyvista: pip install pyvista (or skfem-reissner[vtk])"
        ) from err
    return pyvista


def rendering_available(timeout: float = 60.0) -> tuple[bool, str]:
    """Whether VTK can render off screen here, and why not.

    The check renders a tiny picture in a separate Python process (a
    missing OpenGL driver can abort a process rather than raise), once per
    session; later calls return the stored answer.

    Parameters
    ----------
    timeout : float
        Seconds to wait for the check.

    Returns
    -------
    (bool, str)
        The answer and, if False, the reason (the end of the error output).

    Examples
    --------
    >>> ok, reason = rendering_available()
    >>> isinstance(ok, bool) and isinstance(reason, str)
    True
    """
    global _probe_result
    if _probe_result is None:
        _prepare_environment()
        try:
            proc = subprocess.run(
                [sys.executable, "-c", _PROBE], check=False, capture_output=True, text=True,
                timeout=timeout, env=dict(os.environ),
            )
            if proc.returncode == 0:
                _probe_result = (True, "")
            else:
                tail = (proc.stderr or proc.stdout).strip().splitlines()[-5:]
                _probe_result = (False, f"test render failed (exit code {proc.returncode}): "
                                 + " | ".join(tail))
        except (OSError, subprocess.TimeoutExpired) as err:
            _probe_result = (False, f"test render did not run: {err}")
    return _probe_result


def to_pyvista(mesh: meshio.Mesh) -> pyvista.UnstructuredGrid:
    """Convert a mesh of :mod:`skfem_reissner.post.vtk` to a pyvista grid.

    Parameters
    ----------
    mesh : meshio.Mesh

    Returns
    -------
    pyvista.UnstructuredGrid
        With the same points, cells, point data and cell data.
    """
    pyvista = _import_pyvista()
    return pyvista.from_meshio(mesh)


def plot_step(
    result: Result,
    step: int = -1,
    plotter: pyvista.Plotter | None = None,
    solid: bool = True,
    **add_mesh_kwargs: Any,
) -> pyvista.Plotter:
    """Add the layers of a step to a pyvista plotter.

    Parameters
    ----------
    result : Result
    step : int
        Stored step (default: the last).
    plotter : pyvista.Plotter, optional
        Plotter to draw into; a new one if not given.
    solid : bool
        Draw each layer as a solid (:func:`skfem_reissner.post.vtk.solid_mesh`),
        else its centerline (:func:`skfem_reissner.post.vtk.centerline_mesh`).
    **add_mesh_kwargs
        Passed to ``plotter.add_mesh`` (default: coloured by the magnitude of
        the displacement, with one colour range for all layers).

    Returns
    -------
    pyvista.Plotter
        Call ``.show()`` or ``.screenshot(path)`` on it.
    """
    pyvista = _import_pyvista()
    from .vtk import centerline_mesh, solid_mesh

    if plotter is None:
        plotter = pyvista.Plotter()
    grids = []
    for beam in result.model.beams:
        mesh = (solid_mesh(result, beam, step, deformed=True) if solid
                else centerline_mesh(result, beam, step, deformed=True))
        grids.append(to_pyvista(mesh))
    umax = max(float(np.linalg.norm(g.point_data["displacement"], axis=1).max())
               for g in grids)
    kwargs: dict[str, Any] = {
        "scalars": "displacement",
        "clim": (0.0, umax if umax > 0.0 else 1.0),
    }
    if not solid:
        kwargs["line_width"] = 4
    kwargs.update(add_mesh_kwargs)
    for i, grid in enumerate(grids):
        plotter.add_mesh(grid, show_scalar_bar=(i == 0), **kwargs)
    return plotter


def screenshot(
    result: Result,
    path: str | Path,
    step: int = -1,
    window_size: tuple[int, int] = (800, 600),
    solid: bool = True,
    check: bool = True,
) -> Path:
    """Render a step off screen into a PNG file.

    Parameters
    ----------
    result : Result
    path : str or Path
        Output file (``.png``).
    step : int
        Stored step (default: the last).
    window_size : (int, int)
        Width and height of the picture in pixels.
    solid : bool
        Solids or centerlines (see :func:`plot_step`).
    check : bool
        First check in a separate process that off-screen rendering works
        (:func:`rendering_available`), so that a machine without a usable
        OpenGL driver gives a RuntimeError instead of a crash.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    RuntimeError
        If rendering is not possible on this machine.
    """
    if check:
        ok, reason = rendering_available()
        if not ok:
            raise RuntimeError(f"off-screen rendering is not possible here: {reason}")
    pyvista = _import_pyvista()
    path = Path(path)
    try:
        plotter = pyvista.Plotter(off_screen=True, window_size=list(window_size))
    except Exception as err:  # VTK raises a variety of errors
        raise RuntimeError(f"off-screen rendering is not possible here: {err}") from err
    try:
        plot_step(result, step, plotter=plotter, solid=solid)
        plotter.show_axes()
        plotter.view_isometric()
        plotter.screenshot(str(path))
    except Exception as err:
        raise RuntimeError(f"rendering failed: {err}") from err
    finally:
        plotter.close()
    return path


def plot_curve(
    x: ArrayLike,
    ys: Mapping[str, ArrayLike],
    path: str | Path,
    xlabel: str,
    ylabel: str,
    title: str | None = None,
) -> Path:
    """Plot curves (e.g. load against displacement) into a PNG file.

    Uses matplotlib's Agg canvas directly (no pyplot, no window).

    Parameters
    ----------
    x : array_like, shape (n,)
        Common abscissa.
    ys : mapping of str to array_like, shape (n,)
        Curves by legend label.
    path : str or Path
        Output file.
    xlabel, ylabel : str
        Axis labels.
    title : str, optional

    Returns
    -------
    Path
        ``path``.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = plot_curve([0, 1, 2], {"tip": [0, 1, 4]}, os.path.join(tmp, "c.png"),
    ...                      "load factor", "displacement")
    ...     out.stat().st_size > 0
    True
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    xs = np.asarray(x, dtype=float).reshape(-1)
    if not ys:
        raise ValueError("ys needs at least one curve")
    fig = Figure(figsize=(6.4, 4.8), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, y in ys.items():
        yv = np.asarray(y, dtype=float).reshape(-1)
        if yv.shape != xs.shape:
            raise ValueError(f"curve {label!r} has {yv.size} values, x has {xs.size}")
        ax.plot(xs, yv, marker="o", markersize=3, label=str(label))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, format="png")
    return path
