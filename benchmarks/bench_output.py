"""Cost of the ParaView output of the shear test against its solve.

Run: ``python benchmarks/bench_output.py [--nelems N] [--every N] [--repeat R]
[--solve-repeat R] [--git-baseline REV] [--folder DIR]``. Solves the shear-test demo (``ShearTest()``, 100 elements
per beam by default) once, then times (median of ``--repeat``, default 3)

* the new writer: :func:`skfem_reissner.post.vtk.write_vtu` of the default
  output (every step, or every N-th and the last with ``--every N``:
  centerline, solid and interface of both layers, FieldData
  ``imposed_displacement`` and ``force`` as the demo writes them), and the
  same streamed as during a run (one :meth:`VtkSeries.write_step` per step,
  each rewriting every ``.pvd``);
* the baseline: the same meshes built with the public builders
  (:func:`~skfem_reissner.post.vtk.centerline_mesh`, ``solid_mesh``,
  ``interface_mesh``, points deformed) and written with ``meshio.write``
  (zlib-compressed base64, meshio's default), plus the ``.pvd`` files;
* with ``--git-baseline REV``: ``write_vtu`` of ``skfem_reissner/vtk.py`` as
  it was at that git revision (same result, same steps);

and prints the solve time (after a warm-up run of ``ShearTest(nelems=4)``
that compiles the numba kernels), both write times, the ratios write /
solve and new / old, the number of files and their size, and where the new
writer's time goes (element results, solid stations, interface meshes,
encoding, writing the files). The machine's load changes all these times;
compare the ratios of one run.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

from skfem_reissner.apps.shear_test import ShearTest, run_shear_test
from skfem_reissner.post import vtk as sv


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _fresh(folder: Path) -> Path:
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    return folder


def _size(folder: Path) -> tuple[int, float]:
    files = [p for p in folder.iterdir() if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files) / 1e6


def _write_new(result, folder: Path, steps, field_data) -> None:
    sv.write_vtu(result, _fresh(folder), prefix="shear", steps=steps, field_data=field_data)


def _write_streamed(result, folder: Path, steps, field_data) -> None:
    """As during a run: one ``write_step`` per step, every ``.pvd`` rewritten each time."""
    series = sv.VtkSeries(result.model, _fresh(folder), prefix="shear")
    for s in steps:
        series.write_step(result, s, field_data={k: float(v[s]) for k, v in field_data.items()})


def _write_old(result, folder: Path, steps) -> None:
    """The meshes built in memory and written by meshio, then the .pvd files."""
    import meshio

    folder = _fresh(folder)
    model = result.model
    layers, itfs = sv._output_names(model)
    series: dict[str, list[tuple[float, int, str]]] = {"centerline": [], "solid": []}
    series.update({name: [] for name in itfs})
    for s in steps:
        for part, (beam, name) in enumerate(zip(model.beams, layers)):
            f = f"shear_{name}_{s:04d}.vtu"
            meshio.write(folder / f, sv.centerline_mesh(result, beam, s, deformed=True))
            series["centerline"].append((s, part, f))
            f = f"shear_{name}_solid_{s:04d}.vtu"
            meshio.write(folder / f, sv.solid_mesh(result, beam, s, deformed=True))
            series["solid"].append((s, part, f))
        for i, name in enumerate(itfs):
            f = f"shear_{name}_{s:04d}.vtu"
            meshio.write(folder / f, sv.interface_mesh(result, i, s, ribbon=True,
                                                       deformed=True))
            series[name].append((s, 0, f))
    for kind, entries in series.items():
        (folder / f"shear_{kind}.pvd").write_text(sv._pvd_text(entries), encoding="utf-8")


def _module_at(rev: str) -> types.ModuleType:
    """``skfem_reissner/vtk.py`` of a git revision, imported inside the package."""
    root = Path(__file__).resolve().parents[1]
    src = subprocess.run(["git", "show", f"{rev}:skfem_reissner/vtk.py"], cwd=root,
                         capture_output=True, text=True, check=True).stdout
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "vtk_at_revision.py"
        path.write_text(src, encoding="utf-8")
        spec = importlib.util.spec_from_file_location("skfem_reissner._vtk_at_revision", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
    return mod


def _breakdown(result, steps, repeat: int, t_total: float) -> dict[str, float]:
    """Median time of each part of the new writer over all written steps."""
    model = result.model
    beams = list(enumerate(model.beams))
    nitf = len(model.interfaces)
    out: dict[str, float] = {}
    out["Result.element_results"] = _median_time(
        lambda: [result.element_results(b, s) for s in steps for _, b in beams], repeat)
    xi = np.linspace(0.0, 1.0, 5)
    out["solid stations (kinematics)"] = _median_time(
        lambda: [sv._station_kinematics(result, b, s, xi) for s in steps for _, b in beams],
        repeat)
    builder = sv._Builder(model)

    def grids():
        out = []
        for s in steps:
            for ib, b in beams:
                fields = sv._element_fields(result, b, s)
                out.append(builder.centerline(result, ib, s, fields))
                out.append(builder.solid(result, ib, s, fields))
            out += [builder.interface(result, i, s) for i in range(nitf)]
        return out

    out["interface meshes"] = _median_time(
        lambda: [builder.interface(result, i, s) for s in steps for i in range(nitf)], repeat)
    out["all meshes (incl. the above)"] = _median_time(grids, repeat)
    all_grids = grids()
    out["encoding the .vtu bytes"] = _median_time(
        lambda: [sv._vtu_chunks(g) for g in all_grids], repeat)
    out["files to disk, .pvd, rest"] = (t_total - out["all meshes (incl. the above)"]
                                        - out["encoding the .vtu bytes"])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nelems", type=int, default=ShearTest().nelems,
                    help="elements per beam (default %(default)s)")
    ap.add_argument("--every", type=int, default=1,
                    help="write every N-th step and the last (default every step)")
    ap.add_argument("--repeat", type=int, default=3, help="timed writes (median)")
    ap.add_argument("--solve-repeat", type=int, default=1,
                    help="timed solves (median; default one)")
    ap.add_argument("--git-baseline", metavar="REV", default=None,
                    help="also time write_vtu of skfem_reissner/vtk.py at this git revision "
                         "(e.g. the one before the raw-binary writer)")
    ap.add_argument("--folder", type=Path, default=None,
                    help="where to write (default: a temporary folder, removed at the end)")
    args = ap.parse_args(argv)
    if min(args.every, args.repeat, args.solve_repeat) < 1:
        ap.error("--every, --repeat and --solve-repeat must be >= 1")

    t0 = time.perf_counter()
    run_shear_test(ShearTest(nelems=4))  # compiles the numba kernels, if any
    print(f"warm-up (ShearTest(nelems=4)): {time.perf_counter() - t0:.2f} s")
    solves = []
    for _ in range(args.solve_repeat):
        t0 = time.perf_counter()
        out = run_shear_test(ShearTest(nelems=args.nelems))
        solves.append(time.perf_counter() - t0)
    t_solve = statistics.median(solves)
    r = out.result
    n = len(r.states)
    steps = sorted(set(range(0, n, args.every)) | {n - 1})
    field_data = {"imposed_displacement": out.imposed, "force": out.force}
    print(f"shear test, {args.nelems} elements per beam: {n - 1} steps, solve {t_solve:.2f} s "
          f"(median of {len(solves)}: {', '.join(f'{t:.2f}' for t in solves)}; "
          f"converged={r.converged})")

    root = Path(tempfile.mkdtemp(prefix="bench_output_")) if args.folder is None \
        else args.folder
    try:
        new_dir, old_dir = root / "new", root / "old"
        t_new = _median_time(lambda: _write_new(r, new_dir, steps, field_data), args.repeat)
        t_stream = _median_time(lambda: _write_streamed(r, root / "stream", steps, field_data),
                                args.repeat)
        t_old = _median_time(lambda: _write_old(r, old_dir, steps), args.repeat)
        files_new, mb_new = _size(new_dir)
        files_old, mb_old = _size(old_dir)
        print(f"written steps: {len(steps)} (every {args.every})")
        print(f"new writer (raw binary .vtu, VtkSeries): {t_new:.2f} s, {files_new} files, "
              f"{mb_new:.1f} MB")
        print(f"  streamed (VtkSeries.write_step per step, .pvd rewritten each step): "
              f"{t_stream:.2f} s (write / solve {t_stream / t_solve:.2f})")
        print(f"old (meshes + meshio.write, zlib):       {t_old:.2f} s, {files_old} files, "
              f"{mb_old:.1f} MB")
        if args.git_baseline:
            mod = _module_at(args.git_baseline)
            rev_dir = root / "rev"
            t_rev = _median_time(lambda: mod.write_vtu(r, _fresh(rev_dir), prefix="shear",
                                                       steps=steps), args.repeat)
            files_rev, mb_rev = _size(rev_dir)
            print(f"write_vtu at {args.git_baseline}:{' ' * max(0, 23 - len(args.git_baseline))}"
                  f"{t_rev:.2f} s, {files_rev} files, {mb_rev:.1f} MB "
                  f"(write / solve {t_rev / t_solve:.2f}, new / this {t_new / t_rev:.2f})")
        print(f"write / solve: new {t_new / t_solve:.2f}, old {t_old / t_solve:.2f}")
        print(f"new / old write time: {t_new / t_old:.2f}")
        print("where the new writer's time goes (medians, all written steps):")
        for k, v in _breakdown(r, steps, args.repeat, t_new).items():
            print(f"  {k:32s} {v:6.2f} s")
    finally:
        if args.folder is None:
            shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
