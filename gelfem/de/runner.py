"""`gelfem run` for model = "discrete-element": mesh -> lattice -> chemical steps, each
followed by damped relaxation of the lattice; particle fields through meshio for ParaView.

On the one driver's pattern (``gelfem.drive``): ``Stepper.run()`` yields a ``Step`` per
chemical step (the t = 0 state first), the output hooks below write history.csv, keep the
snapshots (particles.xdmf and the pictures at the end), print progress and checkpoint.

Runs that survive: a signal (``gelfem.stop``) stops the run between chemistry steps; a
checkpoint (particle state: positions, rotations, velocities, forces; chemistry: ions,
potential, fixed charge, volumes; the history rows and the kept snapshots) is written then and
every ``output.checkpoint_every`` chemistry steps; ``resume`` continues from it and repeats
the uninterrupted run exactly (the model is rebuilt from the scene, the state taken back)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import checkpoints, drive, outfile, progress
from ..drive import Output
from ..errors import RunFailure
from ..geometry.build import write_msh
from ..theory.donnan import donnan_state
from ..theory.poisson_boltzmann import interface_potential
from ..units import thermal_voltage
from . import model as dem
from .lattice import from_msh

MAX_RELAX_STEPS = 200000
KIND = "discrete-element"
CHEM = ("c", "phi", "c_fixed", "volume")  # dem.ChemState
MOTION = ("x", "theta", "v", "w", "F", "M")  # dynamics.State (and its energy)


def chemical_times(end: float, n: int) -> np.ndarray:
    """t = 0 and ``n`` chemical steps growing geometrically from end * 1e-4 to ``end``
    (one step: the end itself)."""
    later = np.geomspace(end * 1e-4, end, n) if n > 1 else np.array([end])
    return np.concatenate([[0.0], later])


@dataclass
class Step:
    """One chemical step's result (k = 0: the state at t = 0)."""

    k: int
    t: float
    swelling_ratio: float
    chem: object  # dem.ChemState
    state: object  # dynamics.State
    passes: int = 0  # coupling passes of the step


@dataclass
class Run:
    """The DE run's context: the stepper, its hooks and counters (as ``fem`` RunContext)."""

    stepper: object
    out: Path
    log: object
    hooks: list = field(default_factory=list)
    t: float = 0.0
    steps: int = 0
    last: Step | None = None
    resumed: object = None
    comm = None  # serial: rank 0 computes (gelfem.collective.on_rank0)

    @property
    def scene(self):
        return self.stepper.scene

    def call(self, hook: str, *args) -> None:
        drive.call(self.hooks, hook, self, *args)

    def advance(self, st: Step) -> None:
        self.t, self.steps, self.last = float(st.t), st.k, st


class Stepper:
    """The lattice and its chemistry, built from the scene; ``run()`` yields the steps."""

    def __init__(self, scene, out: Path, log=print):
        t0 = time.perf_counter()
        self.scene, self.log = scene, log
        msh = Path(scene.geometry.mesh) if scene.geometry.mesh else out / "mesh.msh"
        self.mesh_report = None if scene.geometry.mesh else write_msh(scene, msh)
        self.lat = lat = from_msh(msh)
        t1 = time.perf_counter()
        self.m = m = dem.build(scene, lat)
        self.timings = {"mesh": t1 - t0, "setup": time.perf_counter() - t1, "solve": 0.0, "output": 0.0}
        log(
            f"lattice: {lat.n} particles, {len(lat.beams)} beams; E = {m.youngs:.4g} Pa, nu = {m.poisson}; "
            f"critical step {m.integrator.dt_crit:.3e} s, step {m.integrator.dt:.3e} s"
        )
        self.chem = dem.initial_chemistry(m)
        self.state = m.integrator.start(dem.start_state(m), lat.L0.copy())
        self.times = chemical_times(scene.time.end, scene.discrete.chem_steps)
        self.f_scale = float(np.abs(m.beams.ka).max() * lat.L0.min() * 1e-7)
        self.V0 = lat.volume0.sum()
        self.mechanical_steps = self.coupling_iterations = 0
        self.first = 0
        self.centre = int(np.argmin(np.linalg.norm(lat.x0, axis=1)))
        face = np.zeros(lat.dim)
        face[0] = scene.geometry.gel[0] / 2
        self.face = int(np.argmin(np.linalg.norm(lat.x0 - face, axis=1)))

    def swelling_ratio(self) -> float:
        lat = self.lat
        return float(dem.dual_volumes(self.state.x, lat.cells, lat.n).sum() / self.V0)

    def run(self):
        c_bath = self.m.ions.final
        for k in range(self.first, len(self.times)):
            t = self.times[k]
            if k > 0:
                t0 = time.perf_counter()
                dt = t - self.times[k - 1]
                step = coupled_step(self.m, self.chem, self.state, c_bath, dt, self.f_scale)
                self.chem, self.state, n, it = step
                self.mechanical_steps += n
                self.coupling_iterations += it
                self.timings["solve"] += time.perf_counter() - t0
            yield Step(k, float(t), self.swelling_ratio(), self.chem, self.state, it if k > 0 else 0)

    def restore(self, saved) -> None:
        """The state of a checkpoint into the freshly built model (shapes checked)."""
        a, meta = saved.arrays, saved.meta
        for obj, prefix, names in ((self.chem, "chem_", CHEM), (self.state, "state_", MOTION)):
            for n in names:
                now, kept = getattr(obj, n), a.get(prefix + n)
                if kept is None or np.shape(now) != np.shape(kept):
                    raise checkpoints.SceneError(
                        "--resume: the checkpoint's lattice does not match this scene's "
                        "(geometry.mesh changed?)"
                    )
                setattr(obj, n, kept.copy())
        self.state.energy = meta["energy"]
        self.mechanical_steps = meta["mechanical_steps"]
        self.coupling_iterations = meta["coupling_iterations"]
        self.first = meta["steps"] + 1


def coupled_step(m, ch, st, c_bath, dt: float, f_scale: float):
    """One chemical step coupled to the lattice: diffusion on the current geometry, the
    eigenstretch, relaxation; repeated from the same old amounts on the new geometry until the
    volume changes by less than discrete.coupling_tolerance (a staggered fixed point that
    contracts by ~0.4 per pass; one pass lags the geometry by a step).
    Returns (chemistry, lattice state, mechanical steps, passes)."""
    lat = m.lattice
    tol, most = m.scene.discrete.coupling_tolerance, m.scene.discrete.coupling_passes
    q_prev, steps = float(dem.dual_volumes(st.x, lat.cells, lat.n).sum()), 0
    for it in range(1, most + 1):
        new = dem.chem_step(m, ch, st.x, c_bath, dt)
        lam = dem.eigen_stretch(m, new, c_bath)
        st, n = m.integrator.relax(st, dem.rest_lengths(m, lam), f_scale, MAX_RELAX_STEPS)
        steps += n
        if n >= MAX_RELAX_STEPS:
            raise RunFailure(
                f"the lattice did not settle within {MAX_RELAX_STEPS} steps (coupling pass {it}); "
                f"discrete.damping = {m.scene.discrete.damping:g} is too far from critical (1), "
                "or discrete.dt_factor too small"
            )
        q = float(dem.dual_volumes(st.x, lat.cells, lat.n).sum())
        if abs(q - q_prev) <= tol * q:
            break
        q_prev = q
    return new, st, steps, it


# ---------------------------------------------------------------- output hooks
class History(Output):
    """history.csv: V/V0, the centre particle's ions and fixed charge, mechanical steps."""

    def start(self, run):
        sp = run.stepper
        self.rows = [tuple(r) for r in run.resumed.meta["rows"]] if run.resumed else []
        self.log = outfile.CsvLog(
            run.out / "history.csv",
            ["t [s]", "swelling_ratio"]
            + [f"gel_centre_{a} [mol/m^3]" for a in sp.m.names]
            + ["gel_centre_fixed [mol/m^3]", "mechanical_steps"],
            fmt=lambda v: f"{v:.10g}",
        )
        self.log.rows(self.rows)  # resumed: the rows up to the checkpoint

    def slab(self, run, st):
        sp, c = run.stepper, st.chem
        row = (st.t, st.swelling_ratio, *c.c[:, sp.centre], c.c_fixed[sp.centre], sp.mechanical_steps)
        self.rows.append(row)
        self.log.add(row)

    def finish(self, run):
        self.log.close()


class Snapshots(Output):
    """The particle fields at t = 0, half-way and the end: particles.xdmf (and the pictures)
    when the run completes."""

    def start(self, run):
        a = run.resumed.arrays if run.resumed else {}
        times = run.resumed.meta["snaps"] if run.resumed else {}
        self.snaps = {
            int(j): (ts, a[f"snap{j}_x"], a[f"snap{j}_c"], a[f"snap{j}_cA"]) for j, ts in times.items()
        }
        n = len(run.stepper.times)
        self.keep = {0, n // 2, n - 1}

    def slab(self, run, st):
        if st.k in self.keep:
            self.snaps[st.k] = (st.t, st.state.x.copy(), st.chem.c.copy(), st.chem.c_fixed.copy())

    def checkpoint(self, run):
        arrays = {}
        for j, (_, x, c, cA) in self.snaps.items():
            arrays.update({f"snap{j}_x": x, f"snap{j}_c": c, f"snap{j}_cA": cA})
        return arrays

    def summary(self, run):
        t0 = time.perf_counter()
        sp = run.stepper
        _write_fields(run.out, sp.lat, self.snaps, sp.m.names)
        if run.scene.output.png:
            from .pictures import de_pictures

            co = int(np.argmin([s.z for s in run.scene.species]))  # the most negative: a co-ion shown
            rows = next(h for h in run.hooks if isinstance(h, History)).rows
            de_pictures(run.out, run.scene, sp.lat, self.snaps, rows, sp.m.names[co], co)
        sp.timings["output"] += time.perf_counter() - t0
        return {}


class Progress(Output):
    """The run's progress (``gelfem.progress``): per chemical step, its coupling passes."""

    def start(self, run):
        times = run.stepper.times
        self.bar = progress.bar(step="step", iterations="passes")
        self.bar.start(run.scene.time.end, times[1] if len(times) > 1 else None)

    def slab(self, run, st):
        if st.k == 0:
            return
        sp = run.stepper
        co = int(np.argmin([s.z for s in run.scene.species]))  # the most negative: a co-ion shown
        swell = (
            f"V/V0 = {st.swelling_ratio:.5f}  c_{sp.m.names[co]}(centre) = {st.chem.c[co, sp.centre]:.5f} mM"
        )
        self.bar.update(st.t, st.k, st.passes, st.t - sp.times[st.k - 1], swell)

    def finish(self, run):
        self.bar.close()


class Checkpoint(Output):
    """checkpoint.npz every ``output.checkpoint_every`` steps and when a signal stops the run."""

    def start(self, run):
        self.schedule = checkpoints.Schedule(run.scene)

    def slab(self, run, st):
        if st.k > 0 and self.schedule.due(None, st.k, st.t):
            self.save(run, st)

    def interrupted(self, run, st):
        self.save(run, st)

    def save(self, run, st) -> None:
        sp = run.stepper
        arrays = {f"chem_{n}": getattr(sp.chem, n) for n in CHEM}
        arrays.update({f"state_{n}": getattr(sp.state, n) for n in MOTION})
        snaps = next(h for h in run.hooks if isinstance(h, Snapshots))
        arrays.update(snaps.checkpoint(run))
        meta = checkpoints.header(run.scene, KIND)
        meta.update(
            mechanical_steps=sp.mechanical_steps,
            coupling_iterations=sp.coupling_iterations,
            t=st.t,
            steps=st.k,
            energy=float(sp.state.energy),
            rows=checkpoints.plain_rows(next(h for h in run.hooks if isinstance(h, History)).rows),
            snaps={str(j): s[0] for j, s in snaps.snaps.items()},
        )
        checkpoints.write(run.out, meta, arrays)
        self.schedule.saved()


def run(scene, out: Path, comm=None, workspace=None, resume: bool = False, log=print) -> dict:
    """Run the discrete elements into ``out`` (serial: under mpirun rank 0 computes, the
    others receive its summary; ``out = None``: a temporary directory)."""
    from ..collective import serial_run

    return serial_run(comm, out, lambda o: _run(scene, o, resume, log))


def _run(scene, out: Path, resume: bool, log) -> dict:
    t_wall = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sp = Stepper(scene, out, log)
    ctx = Run(sp, out, log, hooks=[History(), Snapshots(), Progress(), Checkpoint()])
    if resume:
        saved = checkpoints.verify(checkpoints.load(out), scene)
        if saved.meta.get("kind") != KIND:
            raise checkpoints.SceneError(f"--resume: {out / checkpoints.NAME} is not of the DE level")
        sp.restore(saved)
        ctx.resumed = saved
        log(f"resuming from {out / checkpoints.NAME}: t = {saved.meta['t']:.6g} s after {sp.first - 1} steps")
    ctx.call("start")
    drive.drive(ctx, sp.run())
    values = drive.summaries(ctx)
    summary = _summary(sp, ctx)
    summary.update(values)
    summary["wall_time"] = time.perf_counter() - t_wall
    return summary


def _summary(sp: Stepper, ctx: Run) -> dict:
    from .. import summary as summaries

    scene, m, lat, ch = sp.scene, sp.m, sp.lat, sp.chem
    T = scene.physics.temperature
    c_bath = m.ions.final
    cc, cA = ch.c[:, sp.centre], float(ch.c_fixed[sp.centre])
    z = m.ions.z
    st_c = donnan_state(z, c_bath, cA, temperature=T)
    _, y0 = interface_potential(z, c_bath, float(ch.c_fixed[sp.face]))
    h_min = float(lat.L0.min())
    n_fixed = float(m.n_fixed.sum())
    moles_change = abs(float((ch.c_fixed * ch.volume).sum()) - n_fixed)
    return summaries.build(
        scene.model,
        dict(sp.timings),
        final_time=float(sp.times[-1]),
        gel_center=dict(zip(m.names, map(float, cc))),
        fixed_charge_center=cA,
        # from the centre's counter-ion: c = c_bath exp(-z y)
        donnan_potential=thermal_voltage(T) * math.log(c_bath[0] / cc[0]) / z[0],
        diffusion_potential_center=thermal_voltage(T) * float(ch.phi[sp.centre]),
        donnan_potential_check=st_c.potential,
        interface_potential=y0 * thermal_voltage(T),
        swelling_ratio=ctx.last.swelling_ratio,
        mesh={
            "cells": int(len(lat.cells)),
            "dofs": (3 if lat.dim == 2 else 6) * lat.n,
            "particles": lat.n,
            "beams": int(len(lat.beams)),
            "h_min": h_min,
            "h_min_over_debye": h_min / st_c.debye_gel,
        },
        steps=len(sp.times) - 1,
        newton_iterations=None,
        mechanical_steps=sp.mechanical_steps,
        coupling_iterations=sp.coupling_iterations,
        critical_step=m.integrator.dt_crit,
        mechanical_step=m.integrator.dt,
        force_kernel=m.integrator.kernel,
        youngs_modulus=m.youngs,
        poisson_ratio=m.poisson,
        # relative to the bound charge's moles (absolute for an uncharged gel)
        fixed_charge_moles_change=moles_change / n_fixed if n_fixed > 0 else moles_change,
        electroneutrality=float(np.abs(np.asarray(z, float) @ ch.c - ch.c_fixed).max())
        / (float(ch.c_fixed.max()) or float(np.abs(ch.c).max())),  # (an uncharged gel: of c)
        mesh_report=None if sp.mesh_report is None else sp.mesh_report.line(),
    )


def _write_fields(out: Path, lat, snaps, names) -> None:
    """Particle fields at t <= 0, an intermediate time and the end, as an XDMF time series
    (meshio) with the displacement for ParaView's Warp By Vector."""
    import os

    pts = _pad3(lat.x0)
    kind = {3: "triangle", 4: "quad", 8: "hexahedron"}[lat.cells.shape[1]]
    cells = [(kind, lat.cells)]
    here, target = os.getcwd(), Path(out).resolve() / "particles.xdmf"
    os.chdir(out)  # meshio writes the .h5 beside the working directory, not the .xdmf
    try:
        with outfile.writing(target):
            _write_series(lat, snaps, pts, cells, names)
    finally:
        os.chdir(here)


def _write_series(lat, snaps, pts, cells, names) -> None:
    import meshio

    with meshio.xdmf.TimeSeriesWriter("particles.xdmf") as w:
        w.write_points_cells(pts, cells)
        for k in sorted(snaps):
            t, x, c, cA = snaps[k]
            data = {f"c_{a} [mol/m^3]": c[i] for i, a in enumerate(names)}
            data.update({"c_fixed [mol/m^3]": cA, "displacement [m]": _pad3(x - lat.x0)})
            w.write_data(t, point_data=data)


def _pad3(a: np.ndarray) -> np.ndarray:
    return a if a.shape[1] == 3 else np.column_stack([a, np.zeros(len(a))])
