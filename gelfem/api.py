"""Python API: ``gelfem.run(path_or_scene, out=None, overrides=None) -> dict``.

    import gelfem
    for salt in (0.25, 0.5, 1.0):
        s = gelfem.run("demos/fixed_domain_1d.toml", overrides={"bath.salt": salt})
        print(salt, s["gel_center"], s["timings"])

``overrides`` maps dotted scene keys to values and is checked like the file (SceneError
naming the key). ``out = None`` writes no files. Runs in one process share a workspace:
an unchanged mesh is not rebuilt, and a scene that differs only in ``bath.salt``, the time
stepping (besides the scheme) or ``[output]`` reuses the compiled forms and solvers; the
last ``fem.runner.KEEP_PROBLEMS`` problems are kept.
"""

from __future__ import annotations

import logging
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from . import levels, outfile, threads
from . import summary as summaries
from .scene import Scene, SceneError, load, override, validate

_WORKSPACE = None


def _workspace():
    global _WORKSPACE
    if _WORKSPACE is None:
        from .fem.runner import Workspace

        _WORKSPACE = Workspace()
    return _WORKSPACE


def _comm():
    try:
        from mpi4py import MPI

        return MPI.COMM_WORLD
    except ImportError:  # pragma: no cover
        return None


def on_rank0(compute: Callable[[], dict]) -> dict:
    """A serial (numpy-only) model under mpirun: rank 0 computes, prints and writes; the
    other ranks wait for its result (or its error), so files are written once."""
    comm = _comm()
    if comm is None or comm.size == 1:
        return compute()
    result = error = None
    if comm.rank == 0:
        try:
            result = compute()
        except Exception as err:  # re-raised on every rank below
            error = err
    result, error = comm.bcast((result, error), root=0)
    if error is not None:
        raise error
    return result


def scene_of(path_or_scene: str | Path | Scene, overrides: dict | None = None) -> Scene:
    """The validated scene of a file path or a ``Scene`` (checked again: one built by hand
    has had no parser), with ``overrides``; SceneError naming what is wrong."""
    if isinstance(path_or_scene, Scene):
        scene = _checked(path_or_scene)
    elif isinstance(path_or_scene, (str, Path)):
        scene = load(path_or_scene)
    else:
        raise SceneError(
            "scene: must be a scene file path (str or pathlib.Path) or a gelfem.scene.Scene, "
            f"got {type(path_or_scene).__name__}"
        )
    return override(scene, overrides)


def _checked(scene: Scene) -> Scene:
    try:
        return validate(scene)
    except SceneError:
        raise
    except (TypeError, ValueError, AttributeError, KeyError) as err:  # a field of the wrong type
        raise SceneError(
            f"scene: not a valid Scene ({type(err).__name__}: {err}); build it with "
            "gelfem.scene.load or gelfem.scene.parse, or change it with overrides"
        ) from None


def _preflight(scene: Scene, out, resume: bool = False):
    """What `gelfem run` checks and takes at its start (the mesh file, the swelling
    equilibrium, the size, PETSc's verdict on [numerics.petsc]; ``out`` usable, room for
    the output, locked against other runs as the command line locks it), on every rank
    together. Returns the locked ``outdir.OutDir`` (rank 0; None elsewhere or without out)."""
    from . import guard, outdir
    from .collective import Serial, agree

    comm = _comm() or Serial()
    est = agree(comm, lambda: guard.preflight(scene, "run", comm.size))
    agree(comm, lambda: guard.check_petsc_options(scene, None if isinstance(comm, Serial) else comm))
    if out is None:
        return None
    if not isinstance(out, (str, Path)):
        kind = type(out).__name__
        raise SceneError(f"out: must be a directory path (str or pathlib.Path) or None, got {kind}")
    need = 0.0 if resume else guard.output_bytes(scene, est)
    outfile.expect(need)
    return agree(comm, lambda: outdir.prepare(out, resume, key="out", need=need) if comm.rank == 0 else None)


def run(
    path_or_scene: str | Path | Scene, out: str | Path | None = None, overrides: dict | None = None
) -> dict:
    """Run a scene (a TOML path or a ``Scene``) with ``overrides`` ({"bath.salt": 0.5, ...});
    write ``out/summary.json`` (strict JSON) and the level's files when ``out`` is given
    (locked against other runs, as `gelfem run` locks it, until summary.json is written).
    Returns the summary (fixed keys: ``gelfem.summary.FIXED_KEYS``)."""
    return compute(path_or_scene, out, overrides, summary_file=True)


def compute(
    path_or_scene: str | Path | Scene,
    out: str | Path | None = None,
    overrides: dict | None = None,
    resume: bool = False,
    checked: bool = False,
    summary_file: bool = False,
) -> dict:
    """``run`` without writing summary.json (the command line adds the run's status);
    ``resume``: continue from ``out/checkpoint.npz`` (the levels with ``resumable``);
    ``checked``: the start-up checks were made and ``out`` is locked (the command line does
    that itself); ``summary_file``: write ``out/summary.json`` (``run``)."""
    from .auto import resolve
    from .outdir import write_summary

    t0 = time.perf_counter()
    scene, choice = resolve(scene_of(path_or_scene, overrides))
    held = None if checked else _preflight(scene, out, resume)
    try:
        summary = _compute(scene, choice, out, resume, t0)
        comm = _comm()
        if summary_file and out is not None and (comm is None or comm.rank == 0):
            write_summary(Path(out) / "summary.json", summary)
    finally:
        if held is not None:
            held.release()
    return summary


def _compute(scene: Scene, choice, out, resume: bool, t0: float) -> dict:
    if choice and (_comm() is None or _comm().rank == 0):
        print(
            f"gelfem: auto chose {choice['chosen']!r}: {choice['reason']} "
            f"(estimated error {choice['estimated_error']:.2g})",
            flush=True,
        )
    level = levels.get(scene.model)
    threads.one_per_rank(_comm())
    out = None if out is None else Path(out)
    runner = level.load_runner()
    kw = {"resume": True} if resume else {}
    outfile.clear_pending()
    if level.finite_element:
        summary = runner(scene, out, comm=_comm(), workspace=_workspace(), **kw)
    elif not level.serial:  # a parallel runner of its own (the gel-only levels)
        summary = runner(scene, out, comm=_comm(), **kw)
    else:
        summary = on_rank0(lambda: _numpy_run(runner, scene, out, **kw))
    outfile.raise_pending(_comm())  # a picture that could not be written (full disk)
    if choice:
        summary["model_choice"] = choice
    if summary.get("memory_peak") is None:  # a level whose runner does not measure it
        summary["memory_peak"] = summaries.memory_peak(_comm())
    summaries.finish(summary, t0)
    return summary


def _numpy_run(runner: Callable, scene: Scene, out: Path | None, **kw) -> dict:
    if out is not None:
        return runner(scene, out, **kw)
    with tempfile.TemporaryDirectory(prefix="gelfem_") as tmp:  # the runner's files, dropped
        return runner(scene, Path(tmp), **kw)


class _BelowWarning(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING


def hide_compiler_logs() -> None:
    """Keep FFCx/cffi's build logs (``INFO:root:running build_ext``, gcc command lines,
    logged to the root logger while forms are compiled) out of the output."""
    root = logging.getLogger()
    if not any(isinstance(f, _BelowWarning) for f in root.filters):
        root.addFilter(_BelowWarning())
