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
    from .theory.donnan import bath_line

    _print(f"gelfem: bath ions before t = 0: {bath_line(scene.species, scene.bath.salt_initial)}; "
           f"after: {bath_line(scene.species, scene.bath.salt)}")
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


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import bench
    scene = load(args.scene)
    try:
        from mpi4py import MPI
        if MPI.COMM_WORLD.size > 1:
            raise SceneError("gelfem bench: runs serially (wall times of one process); "
                             "allowed: without mpirun")
    except ImportError:  # pragma: no cover
        pass
    for path in bench(scene, Path(args.out), quick=args.quick, stability=args.stability,
                      log=_print).values():
        _print(f"gelfem: wrote {Path(path).resolve()}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from .api import on_rank0
    from .view import render
    png = on_rank0(lambda: render(Path(args.scene), Path(args.out), field=args.field, time=args.time))
    _print(f"gelfem: wrote {png.resolve()}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare, parse_levels
    names = parse_levels(args.levels)
    compare(load(args.scene), Path(args.out), names, quick=args.quick, log=_print)
    return 0


EXTRA_ARGS = {
    "compare": [("--levels", {"default": None, "help": "comma-separated levels (default: all that apply)"}),
                ("--quick", {"action": "store_true", "help": "coarse cells and slabs (demo, tests)"})],
    "bench": [("--quick", {"action": "store_true", "help": "few settings (1D: ~1 minute)"}),
              ("--stability", {"action": "store_true", "help": "also the stability map"})],
    "view": [("--field", {"default": None, "help": "point field (default: the cation)"}),
             ("--time", {"type": float, "default": None, "help": "time (default: the last)"})],
}


def main(argv: list[str] | None = None) -> int:
    from . import levels
    p = argparse.ArgumentParser(prog="gelfem", description=__doc__.splitlines()[0],
                                epilog=f"models: {', '.join(levels.names())}")
    sub = p.add_subparsers(dest="command", required=True)
    commands = [("run", cmd_run, True, "run a scene, write DIR/summary.json and fields"),
                ("mesh", cmd_mesh, True, "write the scene's Gmsh gel-in-bath mesh (.msh)"),
                ("curves", cmd_curves, True, "statistical theory: swelling/Donnan curves (CSV + PNG)"),
                ("check", cmd_check, False, "validate a scene file"),
                ("bench", cmd_bench, True, "work-precision chart (and --stability map) of a scene"),
                ("view", cmd_view, True, "render a run directory off-screen (pyvista) to a PNG"),
                ("compare", cmd_compare, True, "every level on one geometry: compare.csv, figure7.png")]
    for name, func, has_out, text in commands:
        c = sub.add_parser(name, help=text)
        c.add_argument("scene")
        if has_out:
            c.add_argument("--out", required=True)
        for flag, kw in EXTRA_ARGS.get(name, ()):
            c.add_argument(flag, **kw)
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
