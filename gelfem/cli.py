"""Command line: ``gelfem COMMAND ...`` (``gelfem --help`` lists the commands).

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

PROGRAM = __name__ == "__main__" or Path(sys.argv[0]).name == "gelfem"  # not an import
if PROGRAM:
    stop.early()  # a signal while the rest imports: exit 130/143 and one line

import argparse  # noqa: E402
import difflib  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402

from . import faults, guard, outdir, outfile  # noqa: E402
from .collective import Serial, agree, leave  # noqa: E402
from .errors import RunFailure, is_run_failure, one_line  # noqa: E402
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
    scene, est = _start(args, comm, "run")
    od = _run_directory(args, comm, scene, est)
    out, t0 = Path(args.out), time.perf_counter()
    _announce(args, scene, est, out)
    stop.install()
    code, summary = 0, None
    try:
        code, summary = _outcome(args, scene, out)
    except SceneError:
        raise
    except Exception as err:  # a bug: the summary says so, the traceback follows (main)
        summary = _failed(scene, f"internal error: {type(err).__name__}: {err}")
        raise
    finally:
        stop.uninstall()
        code = _write_summary(comm, out, summary, code, t0)
        if od is not None:
            od.release()
    if code == 0:
        _print(f"gelfem: wrote {out.resolve() / 'summary.json'}")
        for k in ("gel_center", "donnan_potential", "interface_potential", "swelling_ratio"):
            _print(f"  {k}: {summary.get(k)}")
    return code


def _run_directory(args, comm, scene, est):
    """The locked output directory (rank 0), checked for --resume and for room on its disk."""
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
    return od


def _announce(args, scene, est, out: Path) -> None:
    from .theory.donnan import bath_line

    _print(f"gelfem: model {scene.model!r} from {args.scene} -> {out.resolve()}")
    if est is not None:
        _print(est.line())
    _print(
        f"gelfem: bath ions before t = 0: {bath_line(scene.species, scene.bath.salt_initial)}; "
        f"after: {bath_line(scene.species, scene.bath.salt)}"
    )


def _failed(scene, reason: str, status: str = "incomplete", **more) -> dict:
    return {"model": scene.model, "status": status, "reason": reason, **more}


def _outcome(args, scene, out: Path) -> tuple[int, dict]:
    """(exit status, summary) of the run: 0 complete, 3 stopped early or failed, 130/143
    interrupted (a checkpoint to resume from where the level writes them)."""
    from . import api

    try:
        summary = api.compute(args.original, out, resume=args.resume, checked=True, progress=True)
    except stop.Interrupted as err:
        resumable = _has_checkpoint(scene)
        how = (
            f"resume with gelfem run {args.scene} --out {args.out} --resume"
            if resumable
            else "run it again to redo it"
        )
        _print(f"gelfem: interrupted at t = {err.t:.6g} s; {how}", file=sys.stderr)
        checkpoint = str(out / "checkpoint.npz") if resumable else None
        summary = _failed(
            scene, str(err), "interrupted", final_time=err.t, steps=err.steps, checkpoint=checkpoint
        )
        return err.exit_code, summary
    except RunFailure as err:
        _print(f"gelfem: run stopped: {err}", file=sys.stderr)
        return 3, _failed(scene, str(err))
    summary.setdefault("status", "complete")
    end, reached = scene.time.end, summary.get("final_time")
    if reached is None or reached >= end * (1 - 1e-12) or summary.get("steady_state"):
        return 0, summary
    summary["status"] = "incomplete"
    summary["reason"] = next(
        (w for w in summary.get("warnings", ()) if "stopped" in w),
        f"stopped at t = {reached:g} s before time.end = {end:g} s",
    )
    _print(f"gelfem: run stopped: {summary['reason']}", file=sys.stderr)
    return 3, summary


def _write_summary(comm, out: Path, summary: dict | None, code: int, t0: float) -> int:
    """summary.json on rank 0 (also of a run that stopped); exit status 3 if it cannot be
    written. A complete run's checkpoint is removed (nothing left to resume)."""
    if comm.rank != 0 or summary is None:
        return code
    summary.setdefault("dolfinx_version", dolfinx_version())
    summary.setdefault("wall_time", time.perf_counter() - t0)
    try:
        outdir.write_summary(out / "summary.json", summary)
        if summary.get("status") == "complete":
            (out / "checkpoint.npz").unlink(missing_ok=True)  # nothing left to resume
    except (OSError, RunFailure) as err:  # checked at the start; gone since (disk full)
        if code == 0:  # (a run that stopped has said why in its one line)
            print(f"gelfem: run stopped: {outfile.describe(out / 'summary.json', err)}", file=sys.stderr)
        return code or 3
    return code


def _has_checkpoint(scene) -> bool:
    from . import levels

    return levels.get(scene.model).resumable


# ---------------------------------------------------------------- mesh, curves, check
def cmd_mesh(args, comm) -> int:
    from .geometry.build import write_msh

    scene, est = _start(args, comm, "mesh")
    target = args.out or f"out/{Path(args.scene).stem}.msh"  # not into the repository's meshes/
    path = _on_root(comm, lambda: outdir.check_file_target(target, ".msh"))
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
    surface = guard.surface_resolution(scene)
    if surface:
        _print(surface)
    line = _time_line(scene)
    if line:
        _print(line)
    choice = getattr(args, "choice", None)
    _print(f"{args.scene}: valid {scene.model} scene" + (f" (auto: {choice['reason']})" if choice else ""))
    return 0


def _time_line(scene) -> str | None:
    """The slabs a finite element run takes at least, against its guard time.max_slabs."""
    from . import levels
    from .scene import minimum_slabs

    if not levels.get(scene.model).finite_element:
        return None
    t = scene.time
    fewest = minimum_slabs(t, scene.numerics.coupling == "staggered")
    until = f"the steady state (at most t = {t.end:g} s)" if t.steady else f"t = {t.end:g} s"
    return (
        f"time: slabs from {t.dt_initial:g} s up to {t.longest:g} s until {until}: at least "
        f"{fewest} (time.max_slabs = {t.max_slabs})"
    )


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
    from .view import check_time, picked_line, render

    check_time(args.time)
    _on_root(comm, lambda: usable_path("RUN_DIR", args.run_dir))
    if args.animate or args.times is not None:
        return _view_times(args, comm)
    _on_root(comm, lambda: outdir.check_file_target(args.out, ".png", also=".json"))
    png = on_rank0(lambda: render(Path(args.run_dir), Path(args.out), field=args.field, time=args.time))
    _print(f"gelfem: wrote {png.resolve()}")
    _print(picked_line(png, args.time))
    return 0


def _view_times(args, comm) -> int:
    """``view --animate`` (a GIF of every saved time) or ``view --times`` (a panel PNG)."""
    import json

    from .animate import parse_times, write
    from .api import on_rank0

    if args.animate and args.times is not None:
        raise SceneError("--times: a panel picture (--out FILE.png); --animate draws every saved time")
    if args.time is not None:
        raise SceneError("--time: one picture only; --animate and --times draw several times")
    times = parse_times(args.times)
    suffix = ".gif" if args.animate else ".png"
    _on_root(comm, lambda: outdir.check_file_target(args.out, suffix, also=".json"))
    out = on_rank0(lambda: write(Path(args.run_dir), Path(args.out), args.field, times, args.animate))
    info = json.loads(out.with_suffix(".json").read_text())
    n = len(info["times"])
    _print(f"gelfem: wrote {out.resolve()} ({n} times of {info['field']})")
    if args.animate:
        _print(f"gelfem: wrote {info['mp4']}" if info["mp4"] else f"gelfem: {info['mp4_note']}")
    return 0


def cmd_compare(args: argparse.Namespace, comm=None) -> int:
    from .compare import compare, parse_levels, result_table

    names = parse_levels(args.levels)
    scene = load(args.scene)
    _start(args, comm, "check")
    table = _stoppable(
        comm, args.out, lambda: compare(scene, Path(args.out), names, quick=args.quick, log=_print)
    )
    _print(result_table(table, tuple(sp.name for sp in scene.species)))
    return 0


EXAMPLES = {  # one per command, run by tests/test_cli_help.py (outputs under out/)
    "run": "gelfem run demos/electroneutral.toml --out out/electroneutral",
    "mesh": "gelfem mesh demos/fixed_domain.toml --out out/fixed_domain.msh",
    "curves": "gelfem curves demos/statistical.toml --out out/curves",
    "check": "gelfem check demos/swelling.toml",
    "bench": "gelfem bench demos/bench_1d.toml --out out/bench --quick",
    "view": "gelfem view out/electroneutral --out out/electroneutral.png --field c_Cl",
    "compare": (
        "gelfem compare demos/swelling.toml --out out/compare --quick --levels statistical,electroneutral"
    ),
}

COMMANDS = {  # name: (function, one-line help, description, (--out metavar, help) or None)
    "run": (
        cmd_run,
        "run a scene: fields, history and summary.json in a directory",
        "Run the scene's model. Writes DIR/summary.json, history.csv, the fields (fields.xdmf\n"
        "for ParaView), PNG pictures and a checkpoint to resume from; shows its progress.",
        ("DIR", "the run directory (created; one run at a time)"),
    ),
    "mesh": (
        cmd_mesh,
        "write the scene's Gmsh mesh (.msh)",
        "Build the scene's gel-in-bath (or gel-only) mesh and write it as a Gmsh .msh file.",
        ("FILE.msh", "the mesh file (default: out/<scene file name>.msh)"),
    ),
    "curves": (
        cmd_curves,
        "statistical theory: swelling and Donnan curves (CSV + PNG)",
        "Equilibrium swelling ratio, Donnan potential and osmotic pressure of the scene's gel\n"
        "against bath salt and fixed charge: DIR/statistical_curves.png and two CSV files.",
        ("DIR", "the directory for the PNG and CSV files"),
    ),
    "check": (
        cmd_check,
        "validate a scene file and estimate its size",
        "Check a scene file as a run would (every key, the mesh size, the memory) without\n"
        "running it, and print the size estimate. Exit 0: valid; 2: the line names what is wrong.",
        None,
    ),
    "bench": (
        cmd_bench,
        "work-precision chart (and --stability map) of a scene",
        "Run the scene with several methods and settings: error against wall time in\n"
        "DIR/work_precision.png and .csv; with --stability also where each method converges.",
        ("DIR", "the directory for the charts and CSV files"),
    ),
    "view": (
        cmd_view,
        "draw a run directory's fields off-screen to a PNG",
        "Draw one field of a run directory with pyvista, off-screen: 2D/3D with axes in mm\n"
        "and the gel warped by its displacement, 1D as a line plot. FILE.json says what was drawn.",
        ("FILE.png", "the picture (FILE.json is written beside it)"),
    ),
    "compare": (
        cmd_compare,
        "every level on one scene: compare.csv, figure7.png, a result table",
        "Run every level that applies (or --levels) on the scene's geometry into DIR/<level>/,\n"
        "then compare them: compare.csv (also printed as a table), figure7.png, swelling.png\n"
        "(when a level deforms) and compare.pvd for ParaView.",
        ("DIR", "the directory for the levels' runs and the comparison"),
    ),
}

EXTRA_ARGS = {
    "run": [("--resume", {"action": "store_true", "help": "continue from DIR/checkpoint.npz (same scene)"})],
    "compare": [
        ("--levels", {"metavar": "L1,L2", "help": "comma-separated levels (default: all that apply)"}),
        ("--quick", {"action": "store_true", "help": "coarse cells and slabs (demo, tests)"}),
    ],
    "bench": [
        ("--quick", {"action": "store_true", "help": "few settings (1D: ~1 minute)"}),
        ("--stability", {"action": "store_true", "help": "also the stability map"}),
    ],
    "view": [
        ("--field", {"metavar": "NAME", "help": "the field, e.g. c_Cl or psi (default: the cation)"}),
        ("--time", {"type": float, "metavar": "T", "help": "time in s (default: the last saved)"}),
        (
            "--times",
            {"metavar": "T1,T2", "help": "a panel PNG of the saved times nearest these (s)"},
        ),
        (
            "--animate",
            {"action": "store_true", "help": "every saved time as a GIF (--out FILE.gif)"},
        ),
    ],
}

DESCRIPTION = """Chemically stimulated polyelectrolyte gels, from the statistical theory to finite
elements and discrete elements. Every command reads a scene file (TOML; demos/ has
examples), except view, which reads the directory a run wrote."""

EPILOG = """examples:
  gelfem check demos/swelling.toml
  gelfem run demos/electroneutral.toml --out out/electroneutral
  gelfem view out/electroneutral --out out/electroneutral.png --field c_Cl

models: {models}
exit status: 0 done; 2 bad input (one line names the key); 3 the run stopped early (the
files so far stay readable); 130/143 interrupted (gelfem run ... --resume continues).
"gelfem COMMAND --help" describes a command."""


class Parser(argparse.ArgumentParser):
    """argparse with "did you mean ...?" for a mistyped option (difflib)."""

    options: tuple = ()

    def error(self, message: str):
        bad = message.split("unrecognized arguments: ", 1)
        if len(bad) == 2:
            hint = did_you_mean(bad[1].split()[0].split("=")[0], self.options)
            message += f"; {hint.strip()}" if hint else ""
        super().error(message)


def did_you_mean(word: str, allowed) -> str:
    """ "did you mean 'x'? " for the nearest of ``allowed`` (difflib), or ""."""
    near = difflib.get_close_matches(word, list(allowed), n=1, cutoff=0.6)
    return f"did you mean {near[0]!r}? " if near else ""


def _subcommand(sub, name: str):
    func, text, description, out = COMMANDS[name]
    fmt = argparse.RawDescriptionHelpFormatter
    example = f"example:\n  {EXAMPLES[name]}"
    c = sub.add_parser(name, help=text, description=description, epilog=example, formatter_class=fmt)
    if name == "view":
        c.add_argument("run_dir", metavar="RUN_DIR", help="a directory that gelfem run wrote")
    else:
        c.add_argument("scene", metavar="SCENE", help="scene file (TOML), e.g. demos/swelling.toml")
    if out is not None:
        c.add_argument("--out", required=name != "mesh", metavar=out[0], help=out[1])
    for flag, kw in EXTRA_ARGS.get(name, ()):
        c.add_argument(flag, **kw)
    c.add_argument("--verbose", action="store_true", help="also the form compiler's build logs (FFCx/cffi)")
    c.set_defaults(func=func)
    return c


def parser() -> Parser:
    from . import __version__, levels

    p = Parser(
        prog="gelfem",
        description=DESCRIPTION,
        epilog=EPILOG.format(models=", ".join(levels.names())),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"gelfem {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    options = {"--help", "--version"}
    for name in COMMANDS:
        c = _subcommand(sub, name)
        options |= {o for a in c._actions for o in a.option_strings}
    from .reference import cmd_reference

    ref = sub.add_parser(
        "scene-reference",
        help="print every scene key (default, unit, allowed values) as Markdown",
        description="Print the scene reference (demos/scene-reference.md) as Markdown: every key\n"
        "of a scene file with its default, unit and allowed values, the models, the mesh groups.",
        epilog="example:\n  gelfem scene-reference > scene-reference.md",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ref.set_defaults(func=cmd_reference, verbose=True)
    p.options = tuple(sorted(options))
    return p


def _command_typo(argv: list[str]) -> None:
    """A first word that is no command: one line with the nearest command (SceneError)."""
    names = [*COMMANDS, "scene-reference"]
    if argv and not argv[0].startswith("-") and argv[0] not in names:
        word = argv[0]
        raise SceneError(
            f"command: {word!r} is not a gelfem command; {did_you_mean(word, names)}"
            f"allowed: {', '.join(names)}"
        )


def main(argv: list[str] | None = None) -> int:
    """The command line: exit status 0, 2 (bad input), 3 (the run cannot go on), 130/143
    (SIGINT/SIGTERM); a signal before or after the time loop ends it at once (one line)."""
    saved = stop.early() if PROGRAM else {}  # (a test's process keeps its own Ctrl-C)
    try:
        faults.reset()  # (a test's injected faults count from this command's start)
    except ValueError as err:  # a malformed GELFEM_FAULTS
        stop.restore(saved)
        print(f"gelfem: error: {err}", file=sys.stderr, flush=True)
        return 2
    code = 1
    try:
        code = _main(argv)
        return code
    finally:
        stop.restore(saved)
        if PROGRAM:
            stop.quiet_exit(code)


def _main(argv: list[str] | None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    try:
        _command_typo(argv)
    except SceneError as err:
        if _rank() == 0:
            print(f"gelfem: error: {err}", file=sys.stderr, flush=True)
        return 2
    p = parser()
    args = p.parse_args(argv)
    from . import api, progress

    # runs started by a command show their progress (rank 0); the compiler's logs with --verbose
    with progress.shown(True), api.compiler_logs(shown=args.verbose):
        return _dispatch(args, _world())


def _dispatch(args, comm) -> int:
    """The command under ``leave``: every rank ends together."""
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
    """The command, its errors as exit statuses (see the module docstring)."""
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
                print(f"gelfem: run stopped: {one_line(err)}", file=sys.stderr, flush=True)
            else:
                _UNSAID["line"] = f"gelfem: run stopped on rank {comm.rank}: {one_line(err)}"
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
