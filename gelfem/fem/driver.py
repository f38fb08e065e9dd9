"""`gelfem run` for every finite element level (``gelfem.levels``): the level's mesh (its
domain), equilibrium at the initial bath, the bath exchange at t = 0, the stepper of
``numerics.coupling`` to the end time, outputs through hooks (``output.hooks``), one summary
(``gelfem.summary``).

A ``workspace.Workspace`` keeps meshes, problems and their compiled solvers across runs in one
process (the Python API passes one); without it every run builds afresh.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
from mpi4py import MPI

from .. import drive, progress
from .. import summary as summaries
from . import problem as pr
from .mesh import SceneMesh, load_mesh
from .output import checkpoint
from .output.hooks import RunContext, outputs_for
from .output.probes import FieldProbe
from .solvers.build import equilibrium_solver, slab_solver_kept
from .solvers.newton import krylov_summary
from .stepping import march, staggered
from .workspace import Workspace  # noqa: F401 (gelfem.fem.driver.Workspace)

if TYPE_CHECKING:
    from ..scene import Scene

# numerics.coupling -> stepper generator (same arguments as stepping.march.march)
STEPPERS = {"monolithic": march.march, "staggered": staggered.march}


def say(comm: MPI.Comm, *args: object, file: TextIO = sys.stdout) -> None:
    """Rank 0 prints: warnings (stderr) always, other lines while progress is shown."""
    if comm.rank == 0 and (file is sys.stderr or progress.is_shown()):
        print(*args, file=file, flush=True)


def resolution_warning(smesh: SceneMesh, scene: Scene) -> str | None:
    r = smesh.h_min_over_debye
    if r > 1.0:
        return (
            f"WARNING: the mesh does not resolve the Debye layer: h_min/Debye = {r:.3g} > 1 "
            f"(Debye length {smesh.debye:.3e} m). The concentration variable gets the Donnan "
            "jump wrong on such meshes; use numerics.variable = \"log\", refine "
            "geometry.interface_size, or declare physics.permittivity_scaling."
        )
    return None


def tolerance_warning(scene: Scene) -> str | None:
    """Slabs far below 1 ms with the default Newton stops on a level that resolves the double
    layer: measured to stop far from the solution (1-ns slabs: interface potential -19.3 mV
    instead of -8.49 mV). A level without it has no Debye-layer rows: the tight stops are below
    its residual's round-off floor there (the 2 um porous gel in a stirred bath: ~1e-11, so
    Newton never met newton_atol = 1e-14 at 3e-7 s and the run stopped), the defaults hold."""
    from .. import levels

    n = scene.numerics
    tight = n.newton_atol <= 1e-13 and n.newton_stol <= 1e-11
    if scene.time.dt_initial < 1e-6 and levels.compose(scene).resolves_debye and not tight:
        return (
            "WARNING: time.dt_initial < 1e-6 s with numerics.newton_atol/newton_stol of "
            f"{n.newton_atol:g}/{n.newton_stol:g}: the residual stop is loose in the "
            "Debye-layer rows for such slabs; use newton_atol = 1e-14, newton_rtol = 1e-12, "
            "newton_stol = 1e-12, newton_max_it = 40"
        )
    if not levels.compose(scene).resolves_debye and n.newton_atol < 1e-12:
        return (
            f"WARNING: numerics.newton_atol = {n.newton_atol:g} on the {scene.model} level, "
            "which has no Debye-layer rows: below ~1e-11 the residual's round-off floor may "
            "keep Newton from meeting it; the defaults (1e-11) suffice there"
        )
    return None


def points(scene: Scene, domain: str = "gel+bath") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Probe points: gel centre, gel face (x axis), far field (the bath corner; the gel
    face on a gel-only domain; with a second bath, the first bath's corner opposite its
    face, where psi = 0)."""
    from .problem import FACES

    g = scene.geometry
    d = g.dim
    centre = np.zeros(d)
    face = np.zeros(d)
    face[0] = g.gel[0] / 2
    far = np.array(g.bath) / 2 if domain == "gel+bath" else face.copy()
    if scene.bath.other_face is not None and domain == "gel+bath":
        axis, side = FACES[scene.bath.other_face]
        far[axis] = -side * g.bath[axis] / 2
    return centre, face, far


def _mesh_report(comm, smesh: SceneMesh, scene: Scene, level) -> list:
    """Print the mesh and its Debye resolution; the warnings that go into the summary."""
    say(
        comm,
        f"mesh ({smesh.domain}): {smesh.cells} cells, h_min = {smesh.h_min:.3e} m, "
        f"h_min/Debye = {smesh.h_min_over_debye:.3g} (Debye length {smesh.debye:.3e} m)",
    )
    if not level.resolves_debye:
        say(comm, "  electroneutral: the double layer is a jump here (not resolved, none needed)")
        return []
    if scene.physics.permittivity_scaling != 1.0:
        say(
            comm,
            f"NOTE: permittivity scaled by {scene.physics.permittivity_scaling:g} "
            "(Debye layer widened on purpose)",
        )
    warn = resolution_warning(smesh, scene)
    if warn:
        say(comm, warn, file=sys.stderr)
    tight = tolerance_warning(scene)
    if tight:
        say(comm, tight, file=sys.stderr)
    return [warn] if warn else []


def _equilibrium(run: RunContext) -> tuple[int, tuple]:
    """t < 0: equilibrium with the initial bath (from the Donnan start: exact for the
    electroneutral levels, Poisson-Boltzmann where the double layer is resolved). Returns its
    Newton iterations and the Krylov iterations of each Newton step."""
    prob, scene = run.prob, run.scene
    pr.set_bath(prob, scene.bath.salt_initial)
    pr.donnan_guess(prob, scene.bath.salt_initial)
    t0 = time.perf_counter()
    eq = run.cached("equilibrium", lambda: equilibrium_solver(prob))
    run.timings["setup"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    res = _solve_equilibrium(eq, prob, scene)
    run.timings["solve"] += time.perf_counter() - t0
    if run.memo.get("_owned"):
        eq.destroy()
        del run.memo["equilibrium"]
    if not res.converged:
        raise pr.SolverFailure(f"initial equilibrium did not converge (SNES reason {res.reason})")
    run.say(f"t < 0: equilibrium with the initial bath in {res.iterations} Newton iterations")
    return res.iterations, res.krylov


def _solve_equilibrium(eq, prob, scene: Scene):
    """With ``numerics.reuse_factorisation``: modified Newton on the first Jacobian and its
    factors (in 3D the factorisations are the cost: on the 3D paper mesh, 2 ranks, the
    chemo-electro-mechanical equilibrium 192 -> 69 s, 5 -> 11 iterations; the chemo-electric
    equilibrium 23 -> 7 s, 4 -> 7 iterations), and full Newton from the same start if that
    fails. The result counts both attempts."""
    reuse = scene.numerics.reuse_factorisation
    eq.reuse = reuse
    eq.refresh()  # a kept solver (Workspace) holds an earlier run's Jacobian
    start = prob.w1.x.array.copy()
    res = eq.solve()
    if res.converged or not reuse:
        return res
    prob.w1.x.array[:] = start  # every field back at the start, whatever the level
    prob.w1.x.scatter_forward()
    eq.reuse = False
    full = eq.solve()
    eq.reuse = reuse
    return replace(
        full,
        iterations=res.iterations + full.iterations,
        linear_solves=res.linear_solves + full.linear_solves,
        krylov=res.krylov + full.krylov,
    )


def _context(scene, out, comm, workspace) -> RunContext:
    """Mesh, problem, probes and the run's context (nothing solved yet)."""
    from .. import levels

    domain = levels.compose(scene).domain
    t0 = time.perf_counter()
    smesh = workspace.mesh(scene, comm, domain) if workspace else load_mesh(scene, comm, domain)
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    if workspace:
        prob, memo = workspace.problem(scene, smesh)
    else:
        prob, memo = pr.build(scene, smesh), {"_owned": True}
    warnings = _mesh_report(comm, smesh, scene, prob.level)
    if "probes" not in memo:
        pts = points(scene, prob.level.domain)
        memo["probes"] = dict(zip(("centre", "face", "far"), (FieldProbe(prob, p) for p in pts)))
    run = RunContext(prob, comm, out, memo, memo["probes"], warnings=warnings)
    run.timings["mesh"] = t_mesh
    run.timings["setup"] = time.perf_counter() - t0
    return run


def _start(run: RunContext, resume: bool):
    """The hooks' start, the bath exchange (or the checkpoint's state): the stepper's start."""
    prob, scene, out = run.prob, run.scene, run.out
    run.hooks = outputs_for(prob, out)
    saved = checkpoint.read(out, scene, run.comm) if resume else None
    run.resumed = saved
    run.call("start")  # from the equilibrium (initial totals, d0); resumed: rows, appending
    pr.exchange_bath(prob, scene.bath.salt_initial, scene.bath.salt)
    if saved is None:
        return None
    start = checkpoint.apply(run, saved)
    run.say(
        f"resuming from {out / checkpoint.NAME}: t = {run.t:.6g} s after {run.steps} "
        f"slabs (saved on {saved.meta['ranks']} ranks)"
    )
    return start


def _stepper(run: RunContext, start):
    """The generator of slabs of ``numerics.coupling`` (monolithic: the kept slab solver)."""
    prob, scene, tm = run.prob, run.scene, run.scene.time
    coupling = scene.numerics.coupling
    extra = {"start": start}
    if coupling == "monolithic":
        if run.out is not None:  # no files: no checkpoints to repeat
            extra["fresh_every"] = scene.output.checkpoint_every
        t0 = time.perf_counter()
        extra["solver"] = run.cached("slab_solver", lambda: slab_solver_kept(prob))
        run.timings["setup"] += time.perf_counter() - t0
    steps = STEPPERS[coupling](
        prob,
        tm.end,
        tm.dt_initial,
        tm.longest,
        tm.tolerance,
        tm.max_slabs,
        fixed_dt=not tm.adaptive,
        reuse=scene.numerics.reuse_factorisation,
        **extra,
    )
    return steps, extra.get("solver")


def _march(run: RunContext, start) -> None:
    """Every slab to the output hooks (``gelfem.drive``); a failure names the blocks' hints."""
    prob = run.prob
    steps, kept = _stepper(run, start)
    t_solve, out_before = time.perf_counter(), run.timings["output"]
    try:
        drive.drive(run, steps)
    except pr.SolverFailure as e:
        hints = [h for h in (b.failure_hint(prob) for b in prob.level.blocks) if h]
        if hints:
            raise pr.SolverFailure(f"{e}. {' '.join(hints)}") from e
        raise
    finally:
        run.timings["solve"] += time.perf_counter() - t_solve - (run.timings["output"] - out_before)
        if kept is not None and run.memo.get("_owned"):
            kept[0].destroy()


def _summary(run: RunContext, t_wall: float) -> dict:
    prob, scene, smesh, tm = run.prob, run.scene, run.prob.smesh, run.scene.time
    if run.finished:
        run.say(f"gelfem: {run.finished}")
    elif tm.steady and run.t >= tm.end * (1 - 1e-12):
        w = f"WARNING: no steady state by t = {tm.end:g} s (time.steady_limit); the run ends there"
        run.say(w, file=sys.stderr)
        run.warnings.append(w)
    elif run.t < tm.end * (1 - 1e-12):
        w = (
            f"WARNING: stopped at time.max_slabs = {tm.max_slabs} at t = {run.t:.4g} s, before "
            f"time.end = {tm.end:g} s; raise time.max_slabs or time.tolerance"
        )
        run.say(w, file=sys.stderr)
        run.warnings.append(w)
    t0 = time.perf_counter()
    values = drive.summaries(run)
    run.timings["output"] += time.perf_counter() - t0
    summary = summaries.build(
        scene.model,
        dict(run.timings),
        final_time=run.t,
        mesh={
            "cells": smesh.cells,
            "dofs": prob.one.global_size,
            "slab_dofs": prob.slab_dofs,
            "h_min": smesh.h_min,
            "h_min_over_debye": smesh.h_min_over_debye,
            "debye_length": smesh.debye,
        },
        steps=run.steps,
        newton_iterations=run.newton,
        linear_solves=run.linear_solves,
        **krylov_summary(run.krylov),
        memory_peak=summaries.memory_peak(run.comm),
        scheme=scene.time.scheme,
        variable=scene.numerics.variable,
        coupling=scene.numerics.coupling,
        permittivity_scaling=scene.physics.permittivity_scaling,
        steady_state=run.finished,
    )
    summary.update(values)
    summary["warnings"] = run.warnings
    summary["wall_time"] = time.perf_counter() - t_wall
    return summary


def run(
    scene: Scene,
    out: Path | None,
    comm: MPI.Comm = MPI.COMM_WORLD,
    workspace: Workspace | None = None,
    resume: bool = False,
) -> dict:
    """Run an FE level; ``out = None`` writes no files. Returns the summary (without
    ``dolfinx_version`` and ``wall_time``, which ``gelfem.api`` adds). ``resume``: continue
    from ``out/checkpoint.npz`` (``output.checkpoint``). A signal (``gelfem.stop``) ends the
    run at the next slab boundary with a checkpoint and ``stop.Interrupted``."""
    t_wall = time.perf_counter()
    out = None if out is None else Path(out)
    if out is not None and comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    run_ = _context(scene, out, comm, workspace)
    run_.newton, krylov = _equilibrium(run_)
    run_.krylov = list(krylov)
    start = _start(run_, resume)
    _march(run_, start)
    return _summary(run_, t_wall)
