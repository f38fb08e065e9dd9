"""`gelfem run` for model = "chemo-electric" and "chemo-electro-mechanical": equilibrium at
the initial bath, bath exchange at t = 0, dG(q) slabs to the end time, outputs through hooks,
summary values."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .. import stop
from . import checkpoint
from . import chemo_electric as ce
from . import probes, swelling
from .mesh import load_mesh
from .output import FieldWriter, History


def say(comm, *args, file=sys.stdout) -> None:
    if comm.rank == 0:
        print(*args, file=file, flush=True)


def resolution_warning(smesh, scene) -> str | None:
    r = smesh.h_min_over_debye
    if r > 1.0:
        return (f"WARNING: the mesh does not resolve the Debye layer: h_min/Debye = {r:.3g} > 1 "
                f"(Debye length {smesh.debye:.3e} m). The concentration variable gets the Donnan "
                "jump wrong on such meshes; use numerics.variable = \"log\", refine "
                "geometry.interface_size, or declare physics.permittivity_scaling.")
    return None


def tolerance_warning(scene) -> str | None:
    """Slabs far below 1 ms with the default Newton stops: measured to stop far from the
    solution (1-ns slabs: interface potential -19.3 mV instead of -8.49 mV)."""
    n = scene.numerics
    if scene.time.dt_initial < 1e-6 and (n.newton_atol > 1e-13 or n.newton_stol > 1e-11):
        return ("WARNING: time.dt_initial < 1e-6 s with numerics.newton_atol/newton_stol of "
                f"{n.newton_atol:g}/{n.newton_stol:g}: the residual stop is loose in the "
                "Debye-layer rows for such slabs; use newton_atol = 1e-14, newton_rtol = 1e-12, "
                "newton_stol = 1e-12, newton_max_it = 40")
    return None


def points(scene):
    g = scene.geometry
    d = g.dim
    centre = np.zeros(d)
    face = np.zeros(d)
    face[0] = g.gel[0] / 2
    far = np.array(g.bath) / 2
    return centre, face, far


def _plain(v):
    """A history value as a JSON number (checkpoints)."""
    return int(v) if isinstance(v, (int, np.integer)) else float(v)


def run(scene, out: Path, comm=MPI.COMM_WORLD, hooks=(), resume: bool = False) -> dict:
    t_wall = time.perf_counter()
    out = Path(out)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    smesh = load_mesh(scene, comm)
    say(comm, f"mesh: {smesh.cells} cells, h_min = {smesh.h_min:.3e} m, "
              f"h_min/Debye = {smesh.h_min_over_debye:.3g} (Debye length {smesh.debye:.3e} m)")
    if scene.physics.permittivity_scaling != 1.0:
        say(comm, f"NOTE: permittivity scaled by {scene.physics.permittivity_scaling:g} "
                  "(Debye layer widened on purpose)")
    warn = resolution_warning(smesh, scene)
    if warn:
        say(comm, warn, file=sys.stderr)
    tight = tolerance_warning(scene)
    if tight:
        say(comm, tight, file=sys.stderr)
    prob = ce.build(scene, smesh)
    nf = prob.nf
    centre, face, far = points(scene)
    p_centre, p_face, p_far = (probes.NodeProbe(prob.W1, p) for p in (centre, face, far))
    forms = probes.gel_forms(prob)
    sc = prob.scales

    # t < 0: equilibrium with the initial bath (Poisson-Boltzmann, from the Donnan start)
    ce.donnan_guess(prob, scene.bath.salt_initial)
    eq = ce.equilibrium_solver(prob)
    res = eq.solve()
    eq.destroy()
    if not res.converged:
        raise ce.SolverFailure(f"initial equilibrium did not converge (SNES reason {res.reason})")
    newton_total = res.iterations
    say(comm, f"t < 0: equilibrium with the initial bath in {res.iterations} Newton iterations")

    names = [sp.name for sp in scene.species]
    mech = swelling.Recorder(prob, out, comm) if prob.nd else None
    initial_totals = probes.totals(prob, forms)
    saved, snaps = ({}, [])
    if resume:   # the state at the last checkpoint replaces the t = 0 start
        saved, snaps = checkpoint.restore(out, prob, comm)
        newton_total = saved["newton_total"]
        say(comm, f"resuming from {out / checkpoint.NAME}: t = {saved['t']:.6g} s after "
                  f"{saved['steps']} slabs (saved on {saved['ranks']} ranks)")
    writer = None
    if scene.output.xdmf or mech:
        writer = FieldWriter(prob, out / "fields.xdmf" if scene.output.xdmf else None,
                             append=resume,
                             pvd_name=f"fields_from_{saved['steps']}.pvd" if resume else None)
    history = History(out / "history.csv", names, comm, mech.columns if mech else (),
                      rows=saved.get("rows", ()))
    if mech and snaps:
        mech.restore_profiles(writer, snaps)

    def record(t, dt, its, cmin):
        vals = p_centre.values(prob.w1, nf)
        conc = np.exp(vals[:prob.ns]) if prob.data.variable == "log" else vals[:prob.ns]
        history.add(t, dt, its, probes.gel_average(prob, forms), list(conc * sc.concentration),
                    float(vals[prob.ns] * sc.potential), cmin, mech.values() if mech else ())

    def snapshot(t):
        writer.write(t)
        if mech:
            mech.profile(writer, t)

    def save_checkpoint(t, dt_next):
        state = {"t": t, "dt": dt_next, "steps": steps, "newton_total": newton_total,
                 "linear_solves": lin, "min_concentration": cmin,
                 "rows": [[_plain(v) for v in row] for row in history.rows]}
        axis = mech.axis if mech else None
        checkpoint.save(out, prob, state, axis.snapshots if axis else None, comm)

    tm = scene.time
    ce.set_bath(prob, scene.bath.salt)
    if resume:
        steps, lin, cmin, t = (saved["steps"], saved["linear_solves"],
                               saved["min_concentration"], saved["t"])
        start = (t, saved["dt"], steps)
    else:
        record(0.0, 0.0, 0, ce.min_concentration(prob))
        if writer:
            snapshot(0.0)
        ce.replace_bath(prob, scene.bath.salt_initial, scene.bath.salt)
        steps, lin, cmin, t = 0, 0, np.inf, 0.0
        start = None
    every_ck, every_s = scene.output.checkpoint_every, scene.output.checkpoint_seconds
    last_ck = [time.perf_counter()]
    try:
        for st in ce.march(prob, tm.end, tm.dt_initial, tm.dt_max, tm.tolerance, tm.max_slabs,
                           fixed_dt=not tm.adaptive, reuse=scene.numerics.reuse_factorisation,
                           start=start, fresh_every=every_ck):
            steps, t = st.slab, st.t
            newton_total += st.iterations
            lin += st.linear_solves
            cmin = min(cmin, st.min_concentration)
            record(st.t, st.dt, st.iterations, st.min_concentration)
            if writer and scene.output.every and st.slab % scene.output.every == 0:
                snapshot(st.t)
            if comm.rank == 0 and (st.slab % 10 == 0 or st.t >= tm.end):
                print(f"  slab {st.slab:4d}  t = {st.t:10.4g} s  dt = {st.dt:9.3g} s  "
                      f"Newton {st.iterations}  min c = {st.min_concentration:.4g} mM", flush=True)
            for hook in hooks:
                hook(prob, st)
            sig = stop.requested(comm)
            going_on = t < tm.end * (1 - 1e-12)
            # by wall time too (rank 0's clock decides; not exactly repeatable on resume:
            # the uninterrupted run kept its Jacobian there)
            late = bool(every_s) and comm.bcast(time.perf_counter() - last_ck[0] > every_s, root=0)
            if sig or (going_on and ((every_ck and st.slab % every_ck == 0) or late)):
                save_checkpoint(t, st.next_dt)
                last_ck[0] = time.perf_counter()
            if sig:
                raise stop.Interrupted(sig, t, steps)
    except ce.SolverFailure as e:
        if prob.nd and scene.mechanics.boundary == "clamped" and scene.geometry.dim > 1:
            raise ce.SolverFailure(
                f"{e}. mechanics.boundary = \"clamped\" glues the gel's x-faces: where a glued "
                "face meets a free one the strain is unbounded, and on a mesh graded to the Debye "
                "length there Newton cannot follow the gel's instant swelling at t = 0+ "
                "(J <= 0 in the corner cells); use \"walls\" (normal displacement fixed)") from e
        raise
    finally:
        if writer:
            if not (scene.output.every and steps % max(scene.output.every, 1) == 0):
                snapshot(t)
            writer.close()
        history.close()
        if mech:
            mech.close()

    warnings = [warn] if warn else []
    if t < tm.end * (1 - 1e-12):
        w = (f"WARNING: stopped at time.max_slabs = {tm.max_slabs} at t = {t:.4g} s, before "
             f"time.end = {tm.end:g} s; raise time.max_slabs or time.tolerance")
        say(comm, w, file=sys.stderr)
        warnings.append(w)
    vals = p_centre.values(prob.w1, nf)
    conc = np.exp(vals[:prob.ns]) if prob.data.variable == "log" else vals[:prob.ns]
    psi = lambda p: float(p.values(prob.w1, nf)[prob.ns] * sc.potential)  # noqa: E731
    summary = {
        "model": scene.model,
        "final_time": t,
        "gel_center": {n: float(c * sc.concentration) for n, c in zip(names, conc)},
        "donnan_potential": psi(p_centre) - psi(p_far),
        "interface_potential": psi(p_face) - psi(p_far),
        "swelling_ratio": None,
        "mesh": {"cells": smesh.cells,
                 "dofs": prob.W1.dofmap.index_map.size_global * prob.W1.dofmap.index_map_bs,
                 "slab_dofs": prob.info.get("slab_dofs"),
                 "h_min": smesh.h_min, "h_min_over_debye": smesh.h_min_over_debye,
                 "debye_length": smesh.debye},
        "steps": steps,
        "newton_iterations": newton_total,
        "linear_solves": lin,
        "min_concentration": cmin,
        "scheme": scene.time.scheme,
        "variable": scene.numerics.variable,
        "permittivity_scaling": scene.physics.permittivity_scaling,
        "gel_mean": dict(zip(names, probes.gel_average(prob, forms))),
        "species_totals_change": [abs(a - b) / max(abs(b), 1e-300) for a, b in
                                  zip(probes.totals(prob, forms), initial_totals)],
        "warnings": warnings,
        "wall_time": time.perf_counter() - t_wall,
    }
    if mech:
        summary.update(mech.summary(history.rows))
    if scene.output.png:
        from .pictures import final_fields_png, history_png
        final_fields_png(prob, out / "fields.png")
        if comm.rank == 0:
            history_png(history.rows, names, out / "history.png")
        if mech:
            mech.pictures(history.rows)
    return summary
