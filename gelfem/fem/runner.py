"""`gelfem run` for every finite element level (``gelfem.levels``): equilibrium at the
initial bath, bath exchange at t = 0, the stepper of ``numerics.coupling`` to the end time,
outputs through hooks (``fem.outputs``), one summary (``gelfem.summary``).

A ``Workspace`` keeps meshes, problems and their compiled solvers across runs in one process
(the Python API passes one); without it every run builds afresh.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

import numpy as np
from mpi4py import MPI

from .. import stop
from .. import summary as summaries
from . import checkpoint
from . import chemo_electric as ce
from . import probes, solvent, staggered
from .mesh import SceneMesh, load_mesh
from .newton import krylov_summary
from .outputs import RunContext, outputs_for

if TYPE_CHECKING:
    from ..scene import Scene

# numerics.coupling -> stepper generator (same arguments as chemo_electric.march)
STEPPERS = {"monolithic": ce.march, "staggered": staggered.march}


def say(comm: MPI.Comm, *args: object, file: TextIO = sys.stdout) -> None:
    if comm.rank == 0:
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
    """Slabs far below 1 ms with the default Newton stops: measured to stop far from the
    solution (1-ns slabs: interface potential -19.3 mV instead of -8.49 mV)."""
    n = scene.numerics
    if scene.time.dt_initial < 1e-6 and (n.newton_atol > 1e-13 or n.newton_stol > 1e-11):
        return (
            "WARNING: time.dt_initial < 1e-6 s with numerics.newton_atol/newton_stol of "
            f"{n.newton_atol:g}/{n.newton_stol:g}: the residual stop is loose in the "
            "Debye-layer rows for such slabs; use newton_atol = 1e-14, newton_rtol = 1e-12, "
            "newton_stol = 1e-12, newton_max_it = 40"
        )
    return None


def points(scene: Scene, domain: str = "gel+bath") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Probe points: gel centre, gel face (x axis), far field (the bath corner; the gel
    face on a gel-only domain)."""
    g = scene.geometry
    d = g.dim
    centre = np.zeros(d)
    face = np.zeros(d)
    face[0] = g.gel[0] / 2
    far = np.array(g.bath) / 2 if domain == "gel+bath" else face.copy()
    return centre, face, far


# problems one process keeps (each with its solvers: ~18 entries in PETSc's options
# database, which holds 512 at most on Debian 12's PETSc: the test suite's process overflowed it)
KEEP_PROBLEMS = 8


def _release(memo: dict) -> None:
    """Destroy a problem's kept solvers (their PETSc objects and options)."""
    for v in memo.values():
        obj = v[0] if isinstance(v, tuple) else v
        if hasattr(obj, "destroy"):
            obj.destroy()
    memo.clear()


class Workspace:
    """What runs in one process can share: meshes by their spec, problems by the scene
    values their forms depend on (everything but bath.salt, the time stepping besides the
    scheme, and the outputs), and each problem's compiled solvers and forms. The last
    ``KEEP_PROBLEMS`` problems used are kept (and the meshes they stand on)."""

    def __init__(self) -> None:
        self.meshes: dict = {}
        self.problems: dict = {}

    @staticmethod
    def _mesh_key(scene, comm):
        from ..geometry.box import mesh_spec

        g = scene.geometry
        return (comm.size, g.mesh if g.mesh is not None else mesh_spec(scene))

    def mesh(self, scene: Scene, comm: MPI.Comm) -> SceneMesh:
        key = self._mesh_key(scene, comm)
        if key not in self.meshes:
            self.meshes[key] = load_mesh(scene, comm)
        return self.meshes[key]

    @staticmethod
    def _form_key(scene):
        from ..scene import Output, Time

        return replace(
            scene,
            bath=replace(scene.bath, salt=scene.bath.salt_initial),
            time=Time(scheme=scene.time.scheme),
            output=Output(),
            source="",
        )

    def _evict(self, key, keep_mesh: int) -> None:
        """Drop a problem (destroying its solvers) and its mesh if nothing else uses it."""
        _, memo = self.problems.pop(key)
        _release(memo)
        mesh_id = key[0]
        if mesh_id != keep_mesh and all(k[0] != mesh_id for k in self.problems):
            self.meshes = {mk: m for mk, m in self.meshes.items() if id(m) != mesh_id}

    def problem(self, scene: Scene, smesh: SceneMesh) -> tuple[ce.Problem, dict]:
        """(problem, memo): memo holds its kept solvers and compiled forms."""
        key = (id(smesh), self._form_key(scene))
        if key in self.problems:
            self.problems[key] = self.problems.pop(key)  # the most recent last
        else:
            while len(self.problems) >= KEEP_PROBLEMS:
                self._evict(next(iter(self.problems)), id(smesh))
            self.problems[key] = (ce.build(scene, smesh), {})
        prob, memo = self.problems[key]
        if prob.scene is not scene:  # same forms, other salt/time/output: a new record
            prob = replace(prob, scene=scene)
        return prob, memo


def _warnings(comm, smesh, scene) -> list:
    say(
        comm,
        f"mesh: {smesh.cells} cells, h_min = {smesh.h_min:.3e} m, "
        f"h_min/Debye = {smesh.h_min_over_debye:.3g} (Debye length {smesh.debye:.3e} m)",
    )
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
    """t < 0: equilibrium with the initial bath (Poisson-Boltzmann, from the Donnan start).
    Returns its Newton iterations and the Krylov iterations of each Newton step."""
    prob, scene = run.prob, run.scene
    ce.set_bath(prob, scene.bath.salt_initial)
    ce.donnan_guess(prob, scene.bath.salt_initial)
    t0 = time.perf_counter()
    eq = run.cached("equilibrium", lambda: ce.equilibrium_solver(prob))
    run.timings["setup"] += time.perf_counter() - t0
    t0 = time.perf_counter()
    res = _solve_equilibrium(eq, prob, scene)
    run.timings["solve"] += time.perf_counter() - t0
    if run.memo.get("_owned"):
        eq.destroy()
        del run.memo["equilibrium"]
    if not res.converged:
        raise ce.SolverFailure(f"initial equilibrium did not converge (SNES reason {res.reason})")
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


def run(
    scene: Scene,
    out: Path | None,
    comm: MPI.Comm = MPI.COMM_WORLD,
    workspace: Workspace | None = None,
    resume: bool = False,
) -> dict:
    """Run an FE level; ``out = None`` writes no files. Returns the summary (without
    ``dolfinx_version`` and ``wall_time``, which ``gelfem.api`` adds). ``resume``: continue
    from ``out/checkpoint.npz`` (``fem.checkpoint``). A signal (``gelfem.stop``) ends the run
    at the next slab boundary with a checkpoint and ``stop.Interrupted``."""
    t_wall = time.perf_counter()
    out = None if out is None else Path(out)
    if out is not None and comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    t0 = time.perf_counter()
    smesh = workspace.mesh(scene, comm) if workspace else load_mesh(scene, comm)
    t_mesh = time.perf_counter() - t0
    warnings = _warnings(comm, smesh, scene)
    t0 = time.perf_counter()
    if workspace:
        prob, memo = workspace.problem(scene, smesh)
    else:
        prob, memo = ce.build(scene, smesh), {"_owned": True}
    level = prob.level
    pts = points(scene, level.domain)
    nodes = memo.get("probes") or dict(
        zip(("centre", "face", "far"), (probes.NodeProbe(prob.W1, p) for p in pts))
    )
    memo["probes"] = nodes
    run_ = RunContext(prob, comm, out, memo, nodes, warnings=warnings)
    run_.timings["mesh"] = t_mesh
    run_.timings["setup"] = time.perf_counter() - t0
    run_.newton, krylov = _equilibrium(run_)
    krylov = list(krylov)

    run_.hooks = outputs_for(prob, out)
    saved = checkpoint.read(out, scene, comm) if resume else None
    run_.resumed = saved
    run_.call("start")  # from the equilibrium (initial totals, d0); resumed: rows, appending
    ce.set_bath(prob, scene.bath.salt)
    start = None
    if saved is None:
        ce.replace_bath(prob, scene.bath.salt_initial, scene.bath.salt)
    else:
        start = checkpoint.apply(run_, saved)
        run_.say(
            f"resuming from {out / checkpoint.NAME}: t = {run_.t:.6g} s after {run_.steps} "
            f"slabs (saved on {saved.meta['ranks']} ranks)"
        )
    tm = scene.time
    coupling = scene.numerics.coupling
    ckpt = next((h for h in run_.hooks if isinstance(h, checkpoint.Checkpoint)), None)
    extra = {"start": start}
    if coupling == "monolithic" and out is not None:  # no files: no checkpoints to repeat
        extra["fresh_every"] = scene.output.checkpoint_every
    kept = None
    if coupling == "monolithic":
        t0 = time.perf_counter()
        kept = run_.cached("slab_solver", lambda: ce.slab_solver_kept(prob))
        run_.timings["setup"] += time.perf_counter() - t0
    t_solve = time.perf_counter()
    out_before = run_.timings["output"]
    try:
        for st in STEPPERS[coupling](
            prob,
            tm.end,
            tm.dt_initial,
            tm.dt_max,
            tm.tolerance,
            tm.max_slabs,
            fixed_dt=not tm.adaptive,
            reuse=scene.numerics.reuse_factorisation,
            solver=kept,
            **extra,
        ):
            run_.steps, run_.t, run_.last = st.slab, st.t, st
            run_.newton += st.iterations
            run_.linear_solves += st.linear_solves
            krylov += st.krylov
            run_.min_concentration = min(run_.min_concentration, st.min_concentration)
            run_.call("slab", st)
            sig = stop.requested(comm, st.t)
            if sig:
                if ckpt is not None:
                    ckpt.save(run_, st)
                raise stop.Interrupted(sig, run_.t, run_.steps)
    except ce.SolverFailure as e:
        if prob.nd and scene.mechanics.boundary == "clamped" and scene.geometry.dim > 1:
            raise ce.SolverFailure(
                f"{e}. mechanics.boundary = \"clamped\" glues the gel's x-faces: where a glued "
                "face meets a free one the strain is unbounded, and on a mesh graded to the Debye "
                "length there Newton cannot follow the gel's instant swelling at t = 0+ "
                "(J <= 0 in the corner cells); use \"walls\" (normal displacement fixed)"
            ) from e
        hint = solvent.failure_hint(scene)
        if hint:
            raise ce.SolverFailure(f"{e}. {hint}") from e
        raise
    finally:
        run_.timings["solve"] += time.perf_counter() - t_solve - (run_.timings["output"] - out_before)
        run_.call("finish")
        if kept is not None and memo.get("_owned"):
            kept[0].destroy()
    if run_.t < tm.end * (1 - 1e-12):
        w = (
            f"WARNING: stopped at time.max_slabs = {tm.max_slabs} at t = {run_.t:.4g} s, before "
            f"time.end = {tm.end:g} s; raise time.max_slabs or time.tolerance"
        )
        run_.say(w, file=sys.stderr)
        run_.warnings.append(w)
    values = {}
    t0 = time.perf_counter()
    for h in run_.hooks:
        values.update(h.summary(run_))
    run_.timings["output"] += time.perf_counter() - t0
    summary = summaries.build(
        scene.model,
        dict(run_.timings),
        final_time=run_.t,
        mesh={
            "cells": smesh.cells,
            "dofs": prob.W1.dofmap.index_map.size_global * prob.W1.dofmap.index_map_bs,
            "slab_dofs": prob.slab_dofs,
            "h_min": smesh.h_min,
            "h_min_over_debye": smesh.h_min_over_debye,
            "debye_length": smesh.debye,
        },
        steps=run_.steps,
        newton_iterations=run_.newton,
        linear_solves=run_.linear_solves,
        **krylov_summary(krylov),
        memory_peak=summaries.memory_peak(comm),
        scheme=scene.time.scheme,
        variable=scene.numerics.variable,
        coupling=coupling,
        permittivity_scaling=scene.physics.permittivity_scaling,
    )
    summary.update(values)
    summary["warnings"] = run_.warnings
    summary["wall_time"] = time.perf_counter() - t_wall
    return summary
