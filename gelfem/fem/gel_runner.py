"""`gelfem run` for the gel-only levels, model = "electroneutral" and "porous-media": the
gel equilibrated in the initial bath (exact Donnan reference), bath exchange at t = 0, dG(q)
slabs to the end time; history.csv, fields.xdmf and summary.json with the chemo-electric
level's columns and keys (plus the swelling ratio for the porous medium).

Runs that survive (as the field levels, ``fem.checkpoint``): a checkpoint (the nodal state,
time, next slab length, counters, history rows) every ``output.checkpoint_every`` slabs and
when a signal (``gelfem.stop``) stops the run at a slab boundary; ``resume`` continues from
it, the history and the field series going on without duplicated or missing rows."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .. import summary as summaries
from ..theory.donnan import bath_concentrations, donnan_state
from ..theory.poisson_boltzmann import interface_potential
from ..theory.swelling import BathIons, Material, swelling_ratio
from .. import checkpoints, stop
from . import checkpoint
from . import electroneutral as en
from . import gel_output, probes
from .gel_mesh import load_gel_mesh
from .newton import krylov_summary
from .runner import say

INTERFACE_NOTE = (
    "estimated: Donnan potential of the surface state minus the Poisson-Boltzmann "
    "first-integral correction (the double layer is not resolved at this level)"
)


class GelIntegrals:
    """Gel-mean concentrations (of the current gel volume) and the swelling ratio."""

    def __init__(self, prob):
        from dolfinx import fem
        from .. import compat
        from . import en_forms, porous_media

        self.prob, self.comm = prob, prob.smesh.mesh.comm
        dx, dxl, _ = en.measures(prob)
        if prob.mech is not None:
            self.forms = porous_media.gel_forms(prob, dxl)
        else:
            U = prob.copy(prob.w1)
            cs = [en_forms.concentration(U[f"mu_{sp.name}"], U["phi"], sp.z) for sp in prob.scene.species]
            one = fem.Constant(prob.smesh.mesh, 1.0)
            vol = compat.form(one * dx)
            self.forms = {"volume": vol, "volume0": vol, "amounts": [compat.form(c * dxl) for c in cs]}
        self.volume0 = probes.integrate(self.forms["volume0"], self.comm)

    def amounts(self) -> list[float]:
        return [probes.integrate(f, self.comm) for f in self.forms["amounts"]]

    def volume(self) -> float:
        return probes.integrate(self.forms["volume"], self.comm)

    def means(self) -> list[float]:
        v = self.volume()
        return [a / v * self.prob.scales.concentration for a in self.amounts()]

    def swelling_ratio(self) -> float:
        return self.volume() / self.volume0


def _face_point(scene):
    face = np.zeros(scene.geometry.dim)
    face[0] = scene.geometry.gel[0] / 2
    return face


def statistical_reference(scene) -> dict:
    s = scene
    dim = s.geometry.dim - (1 if s.mechanics.boundary == "walls" else 0)
    Q = swelling_ratio(Material.from_scene(s), s.gel.fixed_charge, BathIons.from_scene(s), dim)
    cb = bath_concentrations(s.species, s.bath.salt)
    st = donnan_state(
        [sp.z for sp in s.species], cb, s.gel.fixed_charge / Q, temperature=s.physics.temperature
    )
    return {
        "swelling_ratio": Q,
        "swollen": dict(
            zip([sp.name for sp in s.species], map(float, st.c_gel)), fixed=s.gel.fixed_charge / Q
        ),
    }


KIND = "gel-only"


def _save(out, comm, prob, st, counters, history) -> None:
    """Checkpoint after slab ``st`` (collective)."""
    arrays = checkpoint.gather_nodes(prob, comm)
    meta = None
    if comm.rank == 0:
        meta = checkpoints.header(prob.scene, KIND, comm.size)
        meta.update(counters, t=st.t, dt=st.next_dt, steps=st.slab, rows=checkpoints.plain_rows(history.rows))
    checkpoint.write_collective(out, comm, meta, arrays)


def _stabilisation_note(prob, comm) -> float:
    """The pressure stabilisation's time (``porous_media.stabilisation_time``), said once."""
    from . import porous_media

    t = porous_media.stabilisation_time(prob)
    if t > 0:
        say(
            comm,
            f"note: numerics.pressure_stabilisation = {prob.scene.numerics.pressure_stabilisation:g} lets "
            f"the solvent in as if {t:.3g} s had passed (c h_max^2 / (k M)): the swelling before a "
            "few times that is not accurate; refine the mesh or lower c to shorten it",
        )
    return t


def run(scene, out: Path | None, comm=MPI.COMM_WORLD, hooks=(), resume: bool = False, **_) -> dict:
    """Run a gel-only level; ``out = None`` writes no files. Returns the summary. ``resume``:
    continue from ``out/checkpoint.npz``; a signal ends the run at the next slab boundary
    with a checkpoint and ``stop.Interrupted``."""
    t_wall = time.perf_counter()
    timings = {"mesh": 0.0, "setup": 0.0, "solve": 0.0, "output": 0.0}
    out = None if out is None else Path(out)
    if out is not None and comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    porous = scene.model == "porous-media"
    smesh = load_gel_mesh(scene, comm)
    timings["mesh"] = time.perf_counter() - t_wall
    t0 = time.perf_counter()
    say(
        comm,
        f"mesh (gel only): {smesh.cells} cells, h_min = {smesh.h_min:.3e} m; electroneutral: "
        f"Debye length {smesh.debye:.3e} m = {smesh.debye / min(scene.geometry.gel):.2e} of the gel",
    )
    n = scene.numerics
    if porous and n.solver == "iterative" and n.pressure_stabilisation == 0:
        say(
            comm,
            "note: the iterative solver's Krylov iterations double per mesh refinement on the "
            "unstabilised P1-P1 porous medium; numerics.pressure_stabilisation = 0.25 bounds "
            "them (at an O(h) error of the early swelling, README)",
        )
    prob = en.build(scene, smesh, porous=porous)
    en.reference_state(prob)
    t_stab = _stabilisation_note(prob, comm) if porous else 0.0
    integ = GelIntegrals(prob)
    p_centre = probes.NodeProbe(prob.W1, np.zeros(scene.geometry.dim))
    p_face = probes.NodeProbe(prob.W1, _face_point(scene))
    names = [sp.name for sp in scene.species]
    saved = checkpoint.read(out, scene, comm) if resume else None
    if saved is not None and saved.meta.get("kind") != KIND:
        raise checkpoints.SceneError(f"--resume: {out / checkpoints.NAME} is not of a gel-only level")
    history = gel_output.History(
        None if out is None else out / "history.csv",
        gel_output.history_header(names, ["swelling_ratio"] if porous else []),
        comm,
    )
    writer = None
    if scene.output.xdmf and out is not None:
        writer = gel_output.GelFields(
            prob,
            out / "fields.xdmf",
            gel_output.pore_pressure,
            append=saved is not None,
            pvd_name=None if saved is None else f"fields_from_{saved.meta['steps']}.pvd",
        )
    timings["setup"] = time.perf_counter() - t0

    def record(t, dt, its, jac, cmin):
        t1 = time.perf_counter()
        c, psi = gel_output.centre_values(prob, p_centre)
        history.add(
            [t, dt, its, jac, *integ.means(), *c, psi, cmin] + ([integ.swelling_ratio()] if porous else [])
        )
        timings["output"] += time.perf_counter() - t1

    def write(t):
        t1 = time.perf_counter()
        writer.write(t)
        timings["output"] += time.perf_counter() - t1

    if saved is None:
        record(0.0, 0.0, 0, 0, en.min_concentration(prob))
        if writer:
            write(0.0)
    amounts0 = integ.amounts()  # of the reference state (also when resuming)
    en.set_bath(prob, scene.bath.salt)
    if porous and not scene.mechanics.couple_ions:
        from . import porous_media

        porous_media.switch_load(prob)
    tm = scene.time
    steps, lin, newton, cmin, t, krylov = 0, 0, 0, np.inf, 0.0, []
    start = None
    if saved is not None:
        m = saved.meta
        checkpoint.restore_nodes(prob, comm, saved.arrays, prob.data.length)
        for row in m["rows"]:
            history.add(row)
        steps, lin, newton, t = m["steps"], m["linear_solves"], m["newton"], m["t"]
        cmin = m["min_concentration"]
        start = (m["t"], m["dt"], m["steps"])
        say(
            comm,
            f"resuming from {out / checkpoints.NAME}: t = {t:.6g} s after {steps} slabs "
            f"(saved on {m['ranks']} ranks)",
        )
    schedule = checkpoint.Schedule(scene) if out is not None else None
    t_solve, out_before = time.perf_counter(), timings["output"]
    try:
        for st in en.march(
            prob,
            tm.end,
            tm.dt_initial,
            tm.dt_max,
            tm.tolerance,
            tm.max_slabs,
            fixed_dt=not tm.adaptive,
            reuse=scene.numerics.reuse_factorisation,
            start=start,
            fresh_every=scene.output.checkpoint_every if out is not None else 0,
        ):
            steps, t = st.slab, st.t
            newton += st.iterations
            lin += st.linear_solves
            krylov += st.krylov
            cmin = min(cmin, st.min_concentration)
            record(st.t, st.dt, st.iterations, st.linear_solves, st.min_concentration)
            if writer and scene.output.every and st.slab % scene.output.every == 0:
                write(st.t)
            if comm.rank == 0 and (st.slab % 10 == 0 or st.t >= tm.end):
                print(
                    f"  slab {st.slab:4d}  t = {st.t:10.4g} s  dt = {st.dt:9.3g} s  "
                    f"Newton {st.iterations}  min c = {st.min_concentration:.4g} mM"
                    + (f"  V/V0 = {history.rows[-1][-1]:.6f}" if porous else ""),
                    flush=True,
                )
            for hook in hooks:
                hook(prob, st)
            sig = stop.requested(comm, st.t)
            if schedule is not None and (sig or schedule.due(comm, st.slab, st.t)):
                counters = {"newton": newton, "linear_solves": lin, "min_concentration": cmin}
                t1 = time.perf_counter()
                _save(out, comm, prob, st, counters, history)
                schedule.saved()
                timings["output"] += time.perf_counter() - t1
            if sig:
                raise stop.Interrupted(sig, t, steps)
    finally:
        timings["solve"] = time.perf_counter() - t_solve - (timings["output"] - out_before)
        if writer:
            if not (scene.output.every and steps % max(scene.output.every, 1) == 0):
                write(t)
            writer.close()
        history.close()

    warnings = []
    if t < tm.end * (1 - 1e-12):
        w = (
            f"WARNING: stopped at time.max_slabs = {tm.max_slabs} at t = {t:.4g} s, before "
            f"time.end = {tm.end:g} s; raise time.max_slabs or time.tolerance"
        )
        say(comm, w, file=sys.stderr)
        warnings.append(w)
    c_centre, psi_centre = gel_output.centre_values(prob, p_centre)
    c_face, psi_face = gel_output.centre_values(prob, p_face)
    z = [sp.z for sp in scene.species]
    local_fixed = float(np.dot(z, c_face))  # electroneutrality at the surface node: c_A0/J
    cb = bath_concentrations(scene.species, scene.bath.salt)
    _, y0 = interface_potential(z, cb, max(local_fixed, 0.0))
    summary = {
        "model": scene.model,
        "dolfinx_version": None,
        "timings": timings,
        "final_time": t,
        "gel_center": {n: float(c) for n, c in zip(names, c_centre)},
        "donnan_potential": psi_centre,
        "interface_potential": float(y0 * prob.scales.potential),
        "interface_potential_estimated": True,
        "interface_potential_note": INTERFACE_NOTE,
        "surface_donnan_potential": psi_face,
        "swelling_ratio": integ.swelling_ratio() if porous else None,
        "mesh": {
            "cells": smesh.cells,
            "dofs": prob.W1.dofmap.index_map.size_global * prob.W1.dofmap.index_map_bs,
            "slab_dofs": prob.info.get("slab_dofs"),
            "h_min": smesh.h_min,
            "h_min_over_debye": smesh.h_min_over_debye,
            "debye_length": smesh.debye,
        },
        "steps": steps,
        "newton_iterations": newton,
        "linear_solves": lin,
        **krylov_summary(krylov),
        "memory_peak": summaries.memory_peak(comm),
        "min_concentration": cmin,
        "scheme": scene.time.scheme,
        "variable": "electrochemical potential",
        "coupling": "monolithic",
        "permittivity_scaling": scene.physics.permittivity_scaling,
        "gel_mean": dict(zip(names, integ.means())),
        "species_totals_change": [
            abs(a - b) / max(abs(b), 1e-300) for a, b in zip(integ.amounts(), amounts0)
        ],
        "warnings": warnings,
        "wall_time": time.perf_counter() - t_wall,
    }
    if porous:
        q = history.column("swelling_ratio")
        summary.update(
            {
                "swelling_ratio_max": float(q.max()),
                # monotone up to the slabs' time error, measured to scale with time.tolerance
                # (1D: dips of 1.4e-5 of the swelling at tolerance 1e-2, 7e-7 at 1e-3)
                "swelling_monotone": bool(
                    np.all(np.diff(q) >= -1e-2 * scene.time.tolerance * max(np.abs(q - 1).max(), 1e-300))
                ),
                "statistical": statistical_reference(scene),
                "permeability": scene.gel.permeability,
                "stabilisation_time": t_stab,
                "mechanics": {
                    "boundary": scene.mechanics.boundary,
                    "couple_ions": scene.mechanics.couple_ions,
                    "eigen_pressure": scene.mechanics.eigen_pressure,
                    "prestretch": prob.mech.prestretch,
                    "pore_pressure": "Pa, relative to the bath",
                },
            }
        )
    if scene.output.png and out is not None:
        gel_output.final_fields_png(prob, out / "fields.png")
        if comm.rank == 0:
            gel_output.history_png(history, names, out / "history.png", porous)
    return summary
