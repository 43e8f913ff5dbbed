"""Command line: ``skfem-reissner demo`` runs the shear test and writes its output;
``skfem-reissner run scene.toml`` checks, solves and writes a scene
(:mod:`skfem_reissner.scene`). ``python -m skfem_reissner ...`` does the same.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path

__all__ = ["main"]


def _progress_bar(stream=sys.stderr):
    """A one-line progress display (only on a terminal)."""
    if not stream.isatty():
        return None

    def show(step: int, load_factor: float, iterations: int) -> None:
        stream.write(f"\r  step {step:5d}  load factor {load_factor:+.5f}  "
                     f"({iterations} iterations)   ")
        stream.flush()

    return show


def _demo(args: argparse.Namespace) -> int:
    from .shear_test import ShearTest, run_shear_test, write_shear_test

    overrides = {}
    for item in args.set or []:
        key, _, value = item.partition("=")
        names = {f.name: f.type for f in fields(ShearTest)}
        if key not in names:
            print(f"unknown parameter {key!r}; known: {', '.join(names)}", file=sys.stderr)
            return 2
        kind = type(getattr(ShearTest(), key))
        try:
            overrides[key] = (value.lower() in ("1", "true", "yes")) if kind is bool else kind(value)
        except ValueError:
            print(f"parameter {key!r} needs a {kind.__name__}, got {value!r}", file=sys.stderr)
            return 2
    try:
        params = ShearTest(**overrides)
    except ValueError as err:
        print(f"bad parameter: {err}", file=sys.stderr)
        return 2
    out = run_shear_test(params, progress=_progress_bar())
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    files = write_shear_test(out, args.folder, vtk=not args.no_vtk)
    r = out.result
    peak, at = out.peak
    print(f"shear test: {len(r.load_factors) - 1} path steps, {sum(r.iterations)} Newton "
          f"iterations, {r.timings['total']:.1f} s; {r.message}")
    print(f"peak force {peak:.6g} at imposed displacement {at:.6g}; "
          f"final force {out.force[-1]:.3g}")
    for name, path in files.items():
        print(f"  {name:10s} {path}")
    return 0 if r.converged else 1


def _run(args: argparse.Namespace) -> int:
    from .scene import SceneError, run_scene

    try:
        result, files = run_scene(args.scene, progress=_progress_bar())
    except SceneError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.scene}: {len(result.load_factors) - 1} steps, "
          f"{sum(result.iterations)} Newton iterations, {result.timings['total']:.1f} s; "
          f"{result.message}")
    for name, path in files.items():
        print(f"  {name:10s} {path}")
    return 0 if result.converged else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``skfem-reissner``.

    Examples
    --------
    An unknown parameter is refused before anything runs (exit status 2):

    >>> main(["demo", "--set", "size=3"])
    2
    """
    parser = argparse.ArgumentParser(prog="skfem-reissner", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="run the adhesive shear test and write its output")
    demo.add_argument("folder", nargs="?", type=Path, default=Path("out") / "shear_test")
    demo.add_argument("--set", action="append", metavar="NAME=VALUE",
                      help="override a ShearTest parameter (repeatable), e.g. nelems=200")
    demo.add_argument("--no-vtk", action="store_true", help="skip the VTK files")
    demo.add_argument("-v", "--verbose", action="store_true", help="log the solver steps")
    run = sub.add_parser("run", help="check, solve and write a TOML scene")
    run.add_argument("scene", type=Path)
    run.add_argument("-v", "--verbose", action="store_true", help="log the solver steps")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if getattr(args, "verbose", False) else logging.WARNING)
    return _demo(args) if args.command == "demo" else _run(args)
