"""Command line: ``gelfem run|mesh|curves|check SCENE.toml``.

Bad input exits with status 2 and one line naming the key; everything a run would reject is
found at its start, before any mesh is built (``gelfem.guard``, ``gelfem.outdir``). A run
that cannot go on exits with status 3 and one clear line, leaving every file written so far
readable and a summary.json with ``"status": "incomplete"``. SIGINT/SIGTERM stop at the next
slab boundary (``"status": "interrupted"``, exit 130/143). Under mpirun the checks at the
start are collective: an error on any rank ends every rank with the same line.
"""

from __future__ import annotations

import sys
from pathlib import Path

from . import stop

if __name__ == "__main__" or Path(sys.argv[0]).name == "gelfem":  # the program, not an import
    stop.early()  # a signal while the rest imports: exit 130/143 and one line

import argparse  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402

from . import faults, guard, outdir, outfile  # noqa: E402
from .collective import Serial, agree, leave  # noqa: E402
from .errors import RunFailure, is_run_failure  # noqa: E402
from .scene import SceneError, load, usable_path  # noqa: E402
from .summary import dolfinx_version  # noqa: E402


def _world():
    try:
        from mpi4py import MPI

        return MPI.COMM_WORLD
    except ImportError:  # pragma: no cover
        return Serial()


def _rank() -> int:
    return _world().rank


def signal_name(signum: int) -> str:
    import signal

    return signal.Signals(signum).name


def _print(*args, **kw) -> None:
    if _rank() == 0:
        print(*args, **kw, flush=True)


def _start(args, comm, command: str):
    """Scene (model = "auto" resolved), size estimate and pre-run checks on every rank
    (collective). ``args.original`` keeps the scene as written (the API resolves "auto"
    again and records its choice), ``args.choice`` the choice."""
    from .auto import resolve

    def local():
        original = load(args.scene)
        scene, choice = resolve(original)
        return original, scene, choice, guard.preflight(scene, command, comm.size)

    args.original, scene, args.choice, est = agree(comm, local)
    if command in ("run", "check"):
        agree(comm, lambda: guard.check_petsc_options(scene, None if isinstance(comm, Serial) else comm))
    return scene, est


def _on_root(comm, func):
    """``func`` on rank 0 only; its SceneError ends every rank."""
    return agree(comm, lambda: func() if comm.rank == 0 else None)


# ---------------------------------------------------------------- run
def cmd_run(args, comm) -> int:
    from . import api

    scene, est = _start(args, comm, "run")
    original = args.original
    if args.resume and not _has_checkpoint(scene):
        raise SceneError(
            f"--resume: the {scene.model} model writes no checkpoints (it has no time steps "
            "to continue); run it again without --resume"
        )
    need = guard.output_bytes(scene, est)
    outfile.expect(need)
    od = _on_root(comm, lambda: outdir.prepare(args.out, resume=args.resume, need=0 if args.resume else need))
    if args.resume:
        from . import checkpoints

        try:
            _on_root(comm, lambda: checkpoints.check(Path(args.out), scene))
        except SceneError:
            if od is not None:
                od.release()
            raise
    out = Path(args.out)
    t0 = time.perf_counter()
    _print(f"gelfem: model {scene.model!r} from {args.scene} -> {out.resolve()}")
    if est is not None:
        _print(est.line())
    from .theory.donnan import bath_line

    _print(
        f"gelfem: bath ions before t = 0: {bath_line(scene.species, scene.bath.salt_initial)}; "
        f"after: {bath_line(scene.species, scene.bath.salt)}"
    )
    stop.install()
    code, summary = 0, None
    try:
        summary = api.compute(original, out, resume=args.resume, checked=True)
        summary.setdefault("status", "complete")
        end = scene.time.end
        reached = summary.get("final_time")
        if reached is not None and reached < end * (1 - 1e-12):
            summary["status"] = "incomplete"
            summary["reason"] = next(
                (w for w in summary.get("warnings", ()) if "stopped" in w),
                f"stopped at t = {reached:g} s before time.end = {end:g} s",
            )
            _print(f"gelfem: run stopped: {summary['reason']}", file=sys.stderr)
            code = 3
    except stop.Interrupted as err:
        summary = {
            "model": scene.model,
            "status": "interrupted",
            "final_time": err.t,
            "steps": err.steps,
            "reason": str(err),
            "checkpoint": str(out / "checkpoint.npz") if _has_checkpoint(scene) else None,
        }
        how = (
            f"resume with gelfem run {args.scene} --out {args.out} --resume"
            if _has_checkpoint(scene)
            else "run it again to redo it"
        )
        _print(f"gelfem: interrupted at t = {err.t:.6g} s; {how}", file=sys.stderr)
        code = err.exit_code
    except RunFailure as err:
        summary = {"model": scene.model, "status": "incomplete", "reason": str(err)}
        _print(f"gelfem: run stopped: {err}", file=sys.stderr)
        code = 3
    except SceneError:
        raise
    except Exception as err:  # a bug: the summary says so, the traceback follows (main)
        summary = {
            "model": scene.model,
            "status": "incomplete",
            "reason": f"internal error: {type(err).__name__}: {err}",
        }
        raise
    finally:
        stop.uninstall()
        if comm.rank == 0 and summary is not None:
            summary.setdefault("dolfinx_version", dolfinx_version())
            summary.setdefault("wall_time", time.perf_counter() - t0)
            try:
                outdir.write_summary(out / "summary.json", summary)
                if summary.get("status") == "complete":
                    (out / "checkpoint.npz").unlink(missing_ok=True)  # nothing left to resume
            except (OSError, RunFailure) as err:  # checked at the start; gone since (disk full)
                if code == 0:  # (a run that stopped has said why in its one line)
                    print(
                        f"gelfem: run stopped: {outfile.describe(out / 'summary.json', err)}", file=sys.stderr
                    )
                code = code or 3
        if od is not None:
            od.release()
    if code == 0:
        _print(f"gelfem: wrote {out.resolve() / 'summary.json'}")
        for k in ("gel_center", "donnan_potential", "interface_potential", "swelling_ratio"):
            _print(f"  {k}: {summary.get(k)}")
    return code


def _has_checkpoint(scene) -> bool:
    from . import levels

    return levels.get(scene.model).resumable


# ---------------------------------------------------------------- mesh, curves, check
def cmd_mesh(args, comm) -> int:
    from .geometry.build import write_msh

    scene, est = _start(args, comm, "mesh")
    path = _on_root(comm, lambda: outdir.check_file_target(args.out, ".msh"))
    if est is not None:
        _print(est.line())
    if comm.rank == 0:
        rep = write_msh(scene, path)
        _print(f"gelfem: wrote {path.resolve()}")
        _print(rep.line())
    return 0


def cmd_curves(args, comm) -> int:
    from .theory.statistical import curves

    scene, _ = _start(args, comm, "curves")
    od = _on_root(comm, lambda: outdir.prepare(args.out))
    try:
        if comm.rank == 0:
            png = curves(scene, Path(args.out))
            _print(f"gelfem: wrote {png.resolve()} and CSV files beside it")
    finally:
        if od is not None:
            od.release()
    return 0


def cmd_check(args, comm) -> int:
    scene, est = _start(args, comm, "check")
    if est is not None:
        _print(est.line())
        guard.refuse_if_too_big(est, "run")
    choice = getattr(args, "choice", None)
    _print(f"{args.scene}: valid {scene.model} scene" + (f" (auto: {choice['reason']})" if choice else ""))
    return 0


def _stoppable(comm, out: str, work):
    """``work()`` in a locked, usable ``out`` directory (exit 2 at the start otherwise), with
    SIGINT/SIGTERM stopping it between runs/settings (``stop.Interrupted``, see ``main``)."""
    od = _on_root(comm, lambda: outdir.prepare(out))
    stop.install()
    try:
        return work()
    finally:
        stop.uninstall()
        if od is not None:
            od.release()


def cmd_bench(args, comm) -> int:
    from .bench import bench

    scene = load(args.scene)
    if comm.size > 1:
        raise SceneError("gelfem bench: runs serially (wall times of one process); allowed: without mpirun")
    _start(args, comm, "check")  # what a run of the scene would reject, before any work
    written = _stoppable(
        comm,
        args.out,
        lambda: bench(scene, Path(args.out), quick=args.quick, stability=args.stability, log=_print),
    )
    for path in written.values():
        _print(f"gelfem: wrote {Path(path).resolve()}")
    return 0


def cmd_view(args, comm) -> int:
    from .api import on_rank0
    from .view import check_time, render

    check_time(args.time)
    _on_root(comm, lambda: usable_path("RUN_DIR", args.scene))
    _on_root(comm, lambda: outdir.check_file_target(args.out, ".png", also=".json"))
    png = on_rank0(lambda: render(Path(args.scene), Path(args.out), field=args.field, time=args.time))
    _print(f"gelfem: wrote {png.resolve()}")
    return 0


def cmd_compare(args: argparse.Namespace, comm=None) -> int:
    from .compare import compare, parse_levels

    names = parse_levels(args.levels)
    scene = load(args.scene)
    _start(args, comm, "check")
    _stoppable(comm, args.out, lambda: compare(scene, Path(args.out), names, quick=args.quick, log=_print))
    return 0


EXTRA_ARGS = {
    "compare": [
        ("--levels", {"default": None, "help": "comma-separated levels (default: all that apply)"}),
        ("--quick", {"action": "store_true", "help": "coarse cells and slabs (demo, tests)"}),
    ],
    "bench": [
        ("--quick", {"action": "store_true", "help": "few settings (1D: ~1 minute)"}),
        ("--stability", {"action": "store_true", "help": "also the stability map"}),
    ],
    "view": [
        ("--field", {"default": None, "help": "point field (default: the cation)"}),
        ("--time", {"type": float, "default": None, "help": "time (default: the last)"}),
    ],
}


def main(argv: list[str] | None = None) -> int:
    """The command line: exit status 0, 2 (bad input), 3 (the run cannot go on), 130/143
    (SIGINT/SIGTERM); a signal before or after the time loop ends it at once (one line)."""
    saved = stop.early()
    try:
        faults.reset()  # (a test's injected faults count from this command's start)
    except ValueError as err:  # a malformed GELFEM_FAULTS
        stop.restore(saved)
        print(f"gelfem: error: {err}", file=sys.stderr, flush=True)
        return 2
    try:
        return _main(argv)
    finally:
        stop.restore(saved)


def _main(argv: list[str] | None) -> int:
    from . import levels

    p = argparse.ArgumentParser(
        prog="gelfem", description=__doc__.splitlines()[0], epilog=f"models: {', '.join(levels.names())}"
    )
    sub = p.add_subparsers(dest="command", required=True)
    commands = [
        ("run", cmd_run, True, "run a scene, write DIR/summary.json and fields"),
        ("mesh", cmd_mesh, True, "write the scene's Gmsh gel-in-bath mesh (.msh)"),
        ("curves", cmd_curves, True, "statistical theory: swelling/Donnan curves (CSV + PNG)"),
        ("check", cmd_check, False, "validate a scene file (and estimate its size)"),
        ("bench", cmd_bench, True, "work-precision chart (and --stability map) of a scene"),
        ("view", cmd_view, True, "render a run directory off-screen (pyvista) to a PNG"),
        ("compare", cmd_compare, True, "every level on one geometry: compare.csv, figure7.png"),
    ]
    for name, func, has_out, text in commands:
        c = sub.add_parser(name, help=text)
        c.add_argument("scene")
        if has_out:
            c.add_argument("--out", required=True)
        if name == "run":
            c.add_argument(
                "--resume", action="store_true", help="continue from DIR/checkpoint.npz (same scene)"
            )
        for flag, kw in EXTRA_ARGS.get(name, ()):
            c.add_argument(flag, **kw)
        c.add_argument(
            "--verbose", action="store_true", help="also the form compiler's build logs (FFCx/cffi)"
        )
        c.set_defaults(func=func)
    from .reference import cmd_reference

    ref = sub.add_parser(
        "scene-reference", help="print every scene key (default, unit, allowed values) as Markdown"
    )
    ref.set_defaults(func=cmd_reference, verbose=True)
    args = p.parse_args(argv)
    if not args.verbose:
        from .api import hide_compiler_logs

        hide_compiler_logs()
    comm = _world()
    ending = comm.Dup() if comm.size > 1 else None  # (for leave: its own, unmatched barrier)
    code = 1
    try:
        code = _command(args, comm)
        return code
    finally:
        if ending is not None:
            leave(ending, code, _UNSAID.pop("line", None))


_UNSAID: dict = {}  # the line of a failure on a rank that does not print (said if it ends all)


def _command(args, comm) -> int:
    """``args.func``, its errors turned into exit status and one line (rank 0)."""
    try:
        return args.func(args, comm)
    except SceneError as err:
        if comm.rank == 0:
            print(f"gelfem: error: {err}", file=sys.stderr, flush=True)
        return 2
    except stop.Interrupted as err:  # bench, compare (a run writes its own summary)
        if comm.rank == 0:
            print(
                f"gelfem: {args.command} interrupted by {signal_name(err.signum)}; the files "
                f"written so far are in {args.out}",
                file=sys.stderr,
                flush=True,
            )
        return err.exit_code
    except KeyboardInterrupt:
        if comm.rank == 0:
            print(
                "gelfem: interrupted (stopped at once, files may be incomplete)", file=sys.stderr, flush=True
            )
        return 130
    except Exception as err:  # solver failures: clear message, files so far stay readable
        if is_run_failure(err):
            if comm.rank == 0:
                print(f"gelfem: run stopped: {err}", file=sys.stderr, flush=True)
            else:
                _UNSAID["line"] = f"gelfem: run stopped on rank {comm.rank}: {err}"
            return 3
        if comm.size > 1:
            # a fault on one rank only: end every rank rather than leave them at a barrier
            print(
                f"gelfem: internal error on rank {comm.rank}: {type(err).__name__}: {err}",
                file=sys.stderr,
                flush=True,
            )
            traceback.print_exc()
            comm.Abort(1)
        raise


if __name__ == "__main__":
    sys.exit(main())
