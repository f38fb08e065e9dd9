"""Command line: ``gelfem run|mesh|curves|check SCENE.toml``.

Bad scene input exits with status 2 and one line naming the key; a run that cannot go on
exits with status 3 and a clear message, leaving every file written so far readable.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .scene import SceneError, load


def _rank() -> int:
    try:
        from mpi4py import MPI
        return MPI.COMM_WORLD.rank
    except ImportError:  # pragma: no cover
        return 0


def _print(*args, **kw) -> None:
    if _rank() == 0:
        print(*args, **kw, flush=True)


def cmd_run(args: argparse.Namespace) -> int:
    from . import api
    scene = load(args.scene)
    out = Path(args.out)
    _print(f"gelfem: model {scene.model!r} from {args.scene} -> {out.resolve()}")
    summary = api.run(scene, out)
    _print(f"gelfem: wrote {out.resolve() / 'summary.json'}")
    for k in ("gel_center", "donnan_potential", "interface_potential", "swelling_ratio"):
        _print(f"  {k}: {summary.get(k)}")
    return 0


def cmd_mesh(args: argparse.Namespace) -> int:
    from .geometry.build import write_msh
    scene = load(args.scene)
    if _rank() == 0:
        rep = write_msh(scene, args.out)
        _print(f"gelfem: wrote {Path(args.out).resolve()}")
        _print(rep.line())
    return 0


def cmd_curves(args: argparse.Namespace) -> int:
    from .theory.statistical import curves
    scene = load(args.scene)
    if _rank() == 0:
        png = curves(scene, Path(args.out))
        _print(f"gelfem: wrote {png.resolve()} and CSV files beside it")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from .auto import resolve
    scene, choice = resolve(load(args.scene))
    _print(f"{args.scene}: valid {scene.model} scene" + (f" (auto: {choice['reason']})" if choice else ""))
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare, parse_levels
    names = parse_levels(args.levels)
    compare(load(args.scene), Path(args.out), names, quick=args.quick, log=_print)
    return 0


def _compare_options(c: argparse.ArgumentParser) -> None:
    c.add_argument("--levels", default=None, help="comma-separated levels (default: every one that applies)")
    c.add_argument("--quick", action="store_true", help="coarse cells and slabs (demo, tests)")


def main(argv: list[str] | None = None) -> int:
    from . import levels
    p = argparse.ArgumentParser(prog="gelfem", description=__doc__.splitlines()[0],
                                epilog=f"models: {', '.join(levels.names())}")
    sub = p.add_subparsers(dest="command", required=True)
    commands = [("run", cmd_run, True, "run a scene, write DIR/summary.json and fields"),
                ("mesh", cmd_mesh, True, "write the scene's Gmsh gel-in-bath mesh (.msh)"),
                ("curves", cmd_curves, True, "statistical theory: swelling/Donnan curves (CSV + PNG)"),
                ("check", cmd_check, False, "validate a scene file"),
                ("compare", cmd_compare, True, "every level on one geometry: compare.csv, figure7.png",
                 _compare_options)]
    for name, func, has_out, text, *extra in commands:
        c = sub.add_parser(name, help=text)
        for add_options in extra:
            add_options(c)
        c.add_argument("scene")
        if has_out:
            c.add_argument("--out", required=True)
        c.add_argument("--verbose", action="store_true",
                       help="also the form compiler's build logs (FFCx/cffi)")
        c.set_defaults(func=func)
    args = p.parse_args(argv)
    if not args.verbose:
        from .api import hide_compiler_logs
        hide_compiler_logs()
    try:
        return args.func(args)
    except SceneError as err:
        if _rank() == 0:
            print(f"gelfem: error: {err}", file=sys.stderr)
        return 2
    except Exception as err:  # solver failures: clear message, files so far stay readable
        from .errors import is_run_failure
        if is_run_failure(err):
            if _rank() == 0:
                print(f"gelfem: run stopped: {err}", file=sys.stderr)
            return 3
        raise


if __name__ == "__main__":
    sys.exit(main())
