"""Command line of skfem-reissner (``skfem-reissner ...`` or ``python -m skfem_reissner ...``).

Subcommands: ``demo`` (the adhesive shear test), ``run`` (a TOML scene),
``example`` (copy a shipped scene). Exit codes: 0 converged, 1 not
converged or a write error, 2 bad input, 130 / 143 stopped by SIGINT /
SIGTERM (outputs complete up to the last converged step; resume with
``--resume``).
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

__all__ = ["main"]

_DESCRIPTION = """\
Geometrically exact 3-D Reissner beams with contact between layers.

  skfem-reissner demo [FOLDER]          run the adhesive shear test, write its curve and VTK
  skfem-reissner run SCENE.toml         check, solve and write a scene
  skfem-reissner run SCENE.toml --check check a scene, solve nothing
  skfem-reissner example NAME [FOLDER]  copy a shipped scene (list them: example --list)
  skfem-reissner sweep SCENE.toml --vary interfaces.0.law.k=6e4,1.25e5 -o DIR
  skfem-reissner calibrate SCENE.toml measured.csv --fit interfaces.0.law.k=5e4:5e5

Results are streamed as the solver goes: CSV rows and VTK files of every
converged step. Ctrl-C (or SIGTERM) stops after the current step, keeps
what is written and a checkpoint; --resume continues from it.
Exit codes: 0 converged, 1 not converged or a write error, 2 bad input,
130 / 143 stopped by SIGINT / SIGTERM."""


class _Usage(Exception):
    """A command-line error: one line, exit 2."""


def _parse_bool(name: str, value: str) -> bool:
    if value.lower() == "true":
        return True
    if value.lower() == "false":
        return False
    raise _Usage(f"--set {name}={value}: needs true or false")


def _shear_overrides(items: Sequence[str]) -> dict[str, Any]:
    """``--set NAME=VALUE`` of the demo: ShearTest fields, strictly typed."""
    from .apps.shear_test import ShearTest

    defaults = ShearTest()
    names = [f.name for f in fields(ShearTest)]
    out: dict[str, Any] = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq:
            raise _Usage(f"--set {item}: give NAME=VALUE")
        if key not in names:
            raise _Usage(f"--set {item}: unknown parameter {key!r}; known: {', '.join(names)}")
        kind = type(getattr(defaults, key))
        if kind is bool:
            out[key] = _parse_bool(key, value)
            continue
        try:
            out[key] = int(value) if kind is int else float(value)
        except ValueError:
            raise _Usage(f"--set {item}: {key} needs {'an integer' if kind is int else 'a number'}"
                         f", got {value!r}") from None
    return out


def _steps_value(text: str | None) -> Any:
    """``--steps all|last|0,10,20`` as a scene value."""
    if text is None:
        return None
    if text in ("all", "last"):
        return text
    try:
        steps = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise _Usage(f"--steps {text}: give all, last or step indices like 0,10,20") from None
    if not steps or min(steps) < 0:
        raise _Usage(f"--steps {text}: give all, last or step indices like 0,10,20")
    return steps


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"needs a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"needs a positive integer, got {text!r}")
    return v


def _progress(args: argparse.Namespace, total: float | None, interfaces: bool):
    from .progress import Progress, announce_compilation

    # off a terminal one line per step (pipes, CI, notebooks); on one a live bar
    p = Progress(sys.stderr, verbose=True, total=total)
    announce_compilation(p, interfaces=interfaces)
    return p


def _finish_line(outcome, what: str, resume_cmd: str, stop) -> None:
    r = outcome.result
    steps = len(r.states) - 1
    lam = float(r.load_factors[-1])
    if outcome.stopped:
        print(f"{what}: stopped by {stop.name} after step {steps} (load factor {lam:.6g}); "
              f"outputs up to it in {outcome.folder}; resume with: {resume_cmd} --resume",
              file=sys.stderr)
        return
    its = sum(r.iterations)
    print(f"{what}: {steps} steps, {its} Newton iterations, {r.timings['total']:.1f} s; "
          f"{r.message}")
    est = r.__dict__.get("_error_estimate")  # formed by the run writer at the end
    if est is not None:
        print(f"{what}: {est}" if not est.available else
              f"{what}: estimated discretisation error {est.position:.3g} (largest position "
              f"error over the nodes; {est.rotation:.3g} rad in rotation)")


def _checkpoint(spec, args, where: str):
    """The checkpoint to resume (``--resume``), or None; raises _Usage."""
    if not args.resume:
        return None
    from .runs import load_checkpoint

    try:
        return load_checkpoint(spec)
    except (OSError, ValueError, EOFError) as err:
        raise _Usage(f"{where}--resume: {err}") from None


def _execute(spec, args, what: str, resume_cmd: str, total: float | None = 1.0, cp=None):
    """Run a spec under signal handling; (outcome or None, exit code)."""
    from .runs import EXIT_FAILED, OutputError, execute, stop_on_signals

    with stop_on_signals() as stop, _progress(args, total,
                                              bool(spec.model.interfaces)) as progress:
        if progress.interactive:  # off a terminal the one closing line says it all
            stop.on_first = lambda signum: progress.note(
                "stopping after the current step (again to abandon it)")
        try:
            outcome = execute(spec, resume=cp if cp is not None else False, stop=stop,
                              progress=progress)
        except OutputError as err:
            progress.close()
            print(f"error: {err}; the outputs written before are complete "
                  f"(in {spec.folder})", file=sys.stderr)
            return None, EXIT_FAILED
        except KeyboardInterrupt:
            progress.close()
            print(f"{what}: abandoned by {stop.name if stop else 'SIGINT'} during a step; "
                  f"outputs up to the step before it in {spec.folder}; resume with: "
                  f"{resume_cmd} --resume", file=sys.stderr)
            return None, stop.exit_code if stop else 130
    _finish_line(outcome, what, resume_cmd, stop)
    return outcome, outcome.exit_code


def _demo(args: argparse.Namespace) -> int:
    from .apps.shear_test import ShearTest, shear_test_result, shear_test_spec
    from .runs import OutputError, check_folder

    try:
        overrides = _shear_overrides(args.set or [])
        steps = _steps_value(args.steps)
    except _Usage as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        params = ShearTest(**overrides)
    except (TypeError, ValueError) as err:
        print(f"error: --set: {err}", file=sys.stderr)
        return 2
    folder = args.output or args.folder
    try:
        check_folder(folder)
    except OutputError as err:
        print(f"error: output folder: {err}", file=sys.stderr)
        return 2
    spec = shear_test_spec(params, folder, vtk=not args.no_vtk, vtk_every=args.every or 1,
                           vtk_steps=steps or "all", deformed=args.deformed)
    cmd = "skfem-reissner demo " + " ".join(
        [str(folder)] + [f"--set {s}" for s in args.set or []])
    try:
        cp = _checkpoint(spec, args, "error: ")
    except _Usage as err:
        print(err, file=sys.stderr)
        return 2
    outcome, code = _execute(spec, args, "shear test", cmd, cp=cp)
    if outcome is None:
        return code
    lower, upper = spec.model.beams
    out = shear_test_result(params, outcome.result, lower, upper)
    if not outcome.stopped:
        peak, at = out.peak
        note = "" if out.peak_error_reliable else (
            ", not reliable: the mesh does not resolve the bond well enough")
        print(f"peak force {peak:.6g} at imposed displacement {at:.6g} (estimated "
              f"discretisation error {out.peak_error:.2g}{note}); final force "
              f"{out.force[-1]:.3g}")
    for name, path in outcome.files.items():
        print(f"  {name:10s} {path}")
    return code


def _run(args: argparse.Namespace) -> int:
    from .runs import OutputError, check_folder, scene_spec
    from .scene import SceneError, load_scene

    overrides = list(args.set or [])
    try:
        if args.output is not None:
            overrides.append(f"output.folder={json.dumps(str(args.output))}")
        if args.every is not None:
            overrides.append(f"output.every={args.every}")
        steps = _steps_value(args.steps)
        if steps is not None:
            overrides.append(f"output.steps={json.dumps(steps)}")
        if args.deformed:
            overrides.append("output.deformed=true")
    except _Usage as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        scene = load_scene(args.scene, overrides)
    except SceneError as err:
        print(err, file=sys.stderr)
        return 2
    try:
        check_folder(scene.folder, create=not args.check)
    except OutputError as err:
        print(f"{scene.path}: output.folder: {err}", file=sys.stderr)
        return 2
    if args.check:
        nel = sum(b.nelems for b in scene.model.beams)
        print(f"{scene.path}: ok: {len(scene.beams)} layers, {nel} elements, "
              f"{len(scene.model.supports)} supports, {len(scene.model.interfaces)} "
              f"interfaces; {scene.method}; outputs into {scene.folder}")
        return 0
    if "tol" in scene.solver_options:  # the refinement rounds, then the streamed solve
        from .scene import refined_scene
        from .solvers.adaptive import RefinementError

        try:
            scene = refined_scene(scene)
        except RefinementError as err:
            print(f"{scene.path}: solver.tol: {err}", file=sys.stderr)
            return 1
        print(f"{scene.path}: {scene.refinement}")
    spec = scene_spec(scene)
    cmd = " ".join(["skfem-reissner run", str(args.scene)]
                   + [f"--set {s}" for s in args.set or []]
                   + ([f"-o {args.output}"] if args.output is not None else []))
    total = scene.solver_options.get("max_load_factor", 1.0)
    try:
        cp = _checkpoint(spec, args, f"{scene.path}: ")
    except _Usage as err:
        print(err, file=sys.stderr)
        return 2
    outcome, code = _execute(spec, args, str(scene.path), cmd, total, cp=cp)
    if outcome is not None:
        for name, path in outcome.files.items():
            print(f"  {name:10s} {path}")
    return code


def _example(args: argparse.Namespace) -> int:
    from .examples import copy_example, list_examples

    if args.list or args.name is None:
        print("\n".join(list_examples()))
        return 0
    try:
        path = copy_example(args.name, args.folder)
    except (ValueError, FileExistsError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{path}\n  run it: skfem-reissner run {path}")
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", type=Path, metavar="FOLDER",
                   help="output folder (relative to the current folder)")
    p.add_argument("--every", type=_positive, metavar="N",
                   help="write the VTK files of every N-th step (and the last)")
    p.add_argument("--steps", metavar="all|last|I,J,...",
                   help="the steps whose VTK files are written")
    p.add_argument("--deformed", action="store_true",
                   help="VTK points at the deformed geometry (default: reference + "
                        "displacement, for ParaView's Warp By Vector)")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run from its last checkpoint")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="log every step of the solvers")


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (exit 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="skfem-reissner", description=_DESCRIPTION,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=_Parser)
    demo = sub.add_parser("demo", help="run the adhesive shear test and write its output",
                          description="Run the adhesive shear test; write curve.csv, "
                          "curve.png, bond.npz, layers.npz and VTK series into FOLDER.")
    demo.add_argument("folder", nargs="?", type=Path, default=Path("out") / "shear_test")
    demo.add_argument("--set", action="append", metavar="NAME=VALUE",
                      help="a ShearTest parameter (repeatable), e.g. nelems=200, "
                           "irreversible=true")
    demo.add_argument("--no-vtk", action="store_true", help="skip the VTK files")
    _common(demo)
    run = sub.add_parser("run", help="check, solve and write a TOML scene",
                         description="Check, solve and write a TOML scene; outputs stream "
                         "into the scene's [output] folder (or -o).")
    run.add_argument("scene", type=Path)
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a scene value by its dotted path (repeatable), e.g. "
                          "interfaces.0.law.k=2e5")
    run.add_argument("--check", action="store_true", help="check the scene, solve nothing")
    _common(run)
    sw = sub.add_parser("sweep", help="a parameter study of a scene (dask.distributed)",
                        description="Run a scene over a grid, a list or a Latin hypercube of "
                        "scene values on a local or remote Dask cluster; writes results.csv "
                        "and a plot of the summaries (needs pip install skfem-reissner[sweep]).")
    cal = sub.add_parser("calibrate", help="fit scene values to a measured curve",
                         description="Fit scene values (within bounds) so that the scene's "
                         "force-displacement curve matches a measured one (least squares, "
                         "the Jacobian's columns in parallel on Dask).")
    for p, module, adder in ((sw, "sweep", "add_sweep_arguments"),
                             (cal, "calibrate", "add_calibrate_arguments")):
        try:
            getattr(importlib.import_module(f".apps.{module}", __package__), adder)(p)
        except ImportError as err:  # the study modules import dask lazily; this is a guard
            p.set_defaults(_missing=str(err))
    ex = sub.add_parser("example", help="copy a shipped example scene",
                        description="Copy a shipped example scene (and its meshes).")
    ex.add_argument("name", nargs="?")
    ex.add_argument("folder", nargs="?", type=Path, default=Path("."))
    ex.add_argument("--list", action="store_true", help="list the examples")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``skfem-reissner``; returns the exit code.

    Examples
    --------
    An unknown parameter is refused before anything runs (exit status 2):

    >>> main(["demo", "--set", "size=3"])
    2
    """
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if getattr(args, "verbose", False)
                        else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command == "demo":
        return _demo(args)
    if args.command == "run":
        return _run(args)
    if args.command in ("sweep", "calibrate"):
        if getattr(args, "_missing", None):
            print(f"error: {args.command}: {args._missing}", file=sys.stderr)
            return 2
        module = importlib.import_module(f".apps.{args.command}",
                                         __package__)
        return getattr(module, f"{args.command}_main")(args)
    return _example(args)
