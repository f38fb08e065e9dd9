"""Python API: ``gelfem.run(path_or_scene, out=None, overrides=None) -> dict``.

    import gelfem
    for salt in (0.25, 0.5, 1.0):
        s = gelfem.run("demos/fixed_domain_1d.toml", overrides={"bath.salt": salt})
        print(salt, s["gel_center"], s["timings"])

``overrides`` maps dotted scene keys to values and is checked like the file (SceneError
naming the key). ``out = None`` writes no files. A run shows its progress
(``gelfem.progress``) and the finite-element levels' mesh and equilibrium lines only with
``progress=True``; warnings go to stderr, the form compiler's build logs nowhere. Runs in
one process share a workspace: an unchanged mesh is not rebuilt, and a scene that differs
only in ``bath.salt``, the time stepping (besides the scheme) or ``[output]`` reuses the
compiled forms and solvers; the last ``fem.workspace.KEEP_PROBLEMS`` problems are kept.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from . import levels, outfile, progress, threads
from . import summary as summaries
from .scene import Scene, SceneError, load, override, validate

_WORKSPACE = None


def _workspace():
    global _WORKSPACE
    if _WORKSPACE is None:
        from .fem.workspace import Workspace

        _WORKSPACE = Workspace()
    return _WORKSPACE


def _comm():
    try:
        from mpi4py import MPI

        return MPI.COMM_WORLD
    except ImportError:  # pragma: no cover
        return None


def on_rank0(compute: Callable[[], dict]) -> dict:
    """A serial (numpy-only) computation under mpirun: rank 0 computes, the others receive
    its result or its error (``collective.on_rank0``)."""
    from .collective import on_rank0 as rank0

    return rank0(_comm(), compute)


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
    path_or_scene: str | Path | Scene,
    out: str | Path | None = None,
    overrides: dict | None = None,
    progress: bool | None = False,
) -> dict:
    """Run a scene (a TOML path or a ``Scene``) with ``overrides`` ({"bath.salt": 0.5, ...});
    write ``out/summary.json`` (strict JSON) and the level's files when ``out`` is given
    (locked against other runs, as `gelfem run` locks it, until summary.json is written).
    ``progress=True`` shows the run's progress (``gelfem.progress``; None: as the caller set
    it with ``gelfem.progress.shown``). Returns the summary (fixed keys:
    ``gelfem.summary.FIXED_KEYS``)."""
    return compute(path_or_scene, out, overrides, progress=progress, summary_file=True)


def compute(
    path_or_scene: str | Path | Scene,
    out: str | Path | None = None,
    overrides: dict | None = None,
    resume: bool = False,
    checked: bool = False,
    progress: bool | None = False,
    summary_file: bool = False,
) -> dict:
    """``run`` without writing summary.json (the command line adds the run's status);
    ``resume``: continue from ``out/checkpoint.npz`` (the levels with ``resumable``);
    ``checked``: the start-up checks were made and ``out`` is locked (the command line does
    that itself); ``progress`` as in ``run``; ``summary_file``: write ``out/summary.json``
    (``run``). The form compiler's build logs never get through."""
    from .auto import resolve
    from .outdir import write_summary

    t0 = time.perf_counter()
    with _progress_shown(progress), compiler_logs_hidden():
        original = scene_of(path_or_scene, overrides)
        scene, choice = resolve(original)
        held = None if checked else _preflight(scene, out, resume)
        try:
            summary = _compute(scene, choice, out, resume, t0)
            if choice and original.auto.verify:
                _verified(original, choice, summary)
            comm = _comm()
            if summary_file and out is not None and (comm is None or comm.rank == 0):
                write_summary(Path(out) / "summary.json", summary)
        finally:
            if held is not None:
                held.release()
        return summary


def _verified(original: Scene, choice: dict, summary: dict) -> None:
    """``auto.verify``: the next level up, coarse, against the chosen run (``gelfem.verify``)."""
    from .verify import verify

    result = verify(original, choice, summary)
    choice["verify"] = result
    choice["verified_error"] = result["verified_error"]
    if "warning" in result:
        summary.setdefault("warnings", []).append(result["warning"])


def _progress_shown(flag: bool | None):
    """``gelfem.progress.shown`` (the module, which ``compute``'s argument hides)."""
    return progress.shown(flag)


def _compute(scene: Scene, choice, out, resume: bool, t0: float) -> dict:
    if choice and progress.is_shown() and (_comm() is None or _comm().rank == 0):
        print(
            f"gelfem: auto chose {choice['chosen']!r}: {choice['reason']} "
            f"(estimated error {choice['estimated_error']:.2g})",
            flush=True,
        )
    level = levels.get(scene.model)
    threads.one_per_rank(_comm())
    out = None if out is None else Path(out)
    runner = level.load_runner()
    outfile.clear_pending()
    workspace = _workspace()
    try:
        summary = runner(scene, out, comm=_comm(), workspace=workspace, resume=resume)
    except BaseException:
        if hasattr(workspace, "set_aside_last"):
            workspace.set_aside_last()
        raise
    outfile.raise_pending(_comm())  # a picture that could not be written (full disk)
    if choice:
        summary["model_choice"] = choice
    if summary.get("memory_peak") is None:  # a level whose runner does not measure it
        summary["memory_peak"] = summaries.memory_peak(_comm())
    summaries.finish(summary, t0)
    return summary


class _BelowWarning(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno >= logging.WARNING


_COMPILER_LOGS = [False]  # True: let them through (``gelfem ... --verbose``)


@contextmanager
def compiler_logs(shown: bool):
    """Inside, the form compiler's build logs are shown (``gelfem ... --verbose``, also in the
    runs' ``compiler_logs_hidden``) or hidden."""
    before = _COMPILER_LOGS[0]
    _COMPILER_LOGS[0] = shown
    try:
        if shown:
            yield
        else:
            with compiler_logs_hidden():
                yield
    finally:
        _COMPILER_LOGS[0] = before


@contextmanager
def compiler_logs_hidden():
    """``hide_compiler_logs`` for the duration of a run (as it was before, after it)."""
    root = logging.getLogger()
    added = _BelowWarning()
    if _COMPILER_LOGS[0] or any(isinstance(f, _BelowWarning) for f in root.filters):
        added = None
    else:
        root.addFilter(added)
    try:
        yield
    finally:
        if added is not None:
            root.removeFilter(added)


def hide_compiler_logs() -> None:
    """Keep FFCx/cffi's build logs (``INFO:root:running build_ext``, gcc command lines,
    logged to the root logger while forms are compiled) out of the output."""
    root = logging.getLogger()
    if not any(isinstance(f, _BelowWarning) for f in root.filters):
        root.addFilter(_BelowWarning())
