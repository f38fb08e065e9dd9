"""`gelfem run` for model = "discrete-element": mesh -> lattice -> chemical steps, each
followed by damped relaxation of the lattice; particle fields through meshio for ParaView.

Runs that survive: a signal (``gelfem.stop``) stops the run between chemistry steps; a
checkpoint (particle state: positions, rotations, velocities, forces; chemistry: ions,
potential, fixed charge, volumes; the history rows and the kept snapshots) is written then and
every ``output.checkpoint_every`` chemistry steps; ``resume`` continues from it and repeats
the uninterrupted run exactly (the model is rebuilt from the scene, the state taken back)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from .. import checkpoints, outfile, stop
from ..errors import RunFailure
from ..geometry.build import write_msh
from ..theory.donnan import donnan_state
from ..theory.poisson_boltzmann import interface_potential
from ..units import thermal_voltage
from . import model as dem
from .lattice import from_msh


def _times(end: float, n: int) -> np.ndarray:
    """t = 0 and ``n`` chemical steps log-spaced from end/1e4 to ``end`` (one step: end)."""
    return np.concatenate([[0.0], np.geomspace(end * 1e-4, end, n) if n > 1 else [end]])


MAX_RELAX_STEPS = 200000
KIND = "discrete-element"
CHEM = ("c", "phi", "c_fixed", "volume")  # dem.ChemState
MOTION = ("x", "theta", "v", "w", "F", "M")  # dynamics.State (and its energy)


def _save(out: Path, scene, k: int, t: float, ch, st, rows, snaps, counters: dict) -> None:
    arrays = {f"chem_{n}": getattr(ch, n) for n in CHEM}
    arrays.update({f"state_{n}": getattr(st, n) for n in MOTION})
    snap_times = {}
    for j, (ts, x, c, cA) in snaps.items():
        arrays.update({f"snap{j}_x": x, f"snap{j}_c": c, f"snap{j}_cA": cA})
        snap_times[str(j)] = ts
    meta = checkpoints.header(scene, KIND)
    meta.update(
        counters,
        t=t,
        steps=k,
        energy=float(st.energy),
        rows=checkpoints.plain_rows(rows),
        snaps=snap_times,
    )
    checkpoints.write(out, meta, arrays)


def _restore(saved, ch, st):
    """(chemistry, lattice state, rows, snapshots, counters) of a checkpoint, into the
    model's freshly built states (their shapes are checked)."""
    a, m = saved.arrays, saved.meta
    for obj, prefix, names in ((ch, "chem_", CHEM), (st, "state_", MOTION)):
        for n in names:
            now, kept = getattr(obj, n), a[prefix + n]
            if np.shape(now) != kept.shape:
                raise checkpoints.SceneError(
                    "--resume: the checkpoint's lattice does not match this scene's (geometry.mesh changed?)"
                )
            setattr(obj, n, kept.copy())
    st.energy = m["energy"]
    snaps = {int(j): (ts, a[f"snap{j}_x"], a[f"snap{j}_c"], a[f"snap{j}_cA"]) for j, ts in m["snaps"].items()}
    return ch, st, [tuple(r) for r in m["rows"]], snaps, m["mechanical_steps"], m["coupling_iterations"]


def run(scene, out: Path, log=print, resume: bool = False) -> dict:
    from .. import summary as summaries

    t_wall = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    msh = Path(scene.geometry.mesh) if scene.geometry.mesh else out / "mesh.msh"
    rep = write_msh(scene, msh) if not scene.geometry.mesh else None
    lat = from_msh(msh)
    t_mesh = time.perf_counter()
    m = dem.build(scene, lat)
    t_setup = time.perf_counter()
    log(
        f"lattice: {lat.n} particles, {len(lat.beams)} beams; E = {m.youngs:.4g} Pa, nu = {m.poisson}; "
        f"critical step {m.integrator.dt_crit:.3e} s, step {m.integrator.dt:.3e} s"
    )
    ch = dem.initial_chemistry(m)
    st = m.integrator.start(dem.start_state(m), lat.L0.copy())
    c_bath = m.ions.final
    names = m.names
    co = int(np.argmin([sp.z for sp in scene.species]))  # the most negative: a co-ion shown
    times = _times(scene.time.end, scene.discrete.chem_steps)
    f_scale = float(np.abs(m.beams.ka).max() * lat.L0.min() * 1e-7)
    rows, snaps, mech_steps, coupling_its = [], {}, 0, 0
    keep = {0, len(times) // 2, len(times) - 1}
    V0 = lat.volume0.sum()
    centre = int(np.argmin(np.linalg.norm(lat.x0, axis=1)))
    face_pt = np.zeros(lat.dim)
    face_pt[0] = scene.geometry.gel[0] / 2
    face = int(np.argmin(np.linalg.norm(lat.x0 - face_pt, axis=1)))
    first = 0
    if resume:
        saved = checkpoints.verify(checkpoints.load(out), scene)
        if saved.meta.get("kind") != KIND:
            raise checkpoints.SceneError(f"--resume: {out / checkpoints.NAME} is not of the DE level")
        ch, st, rows, snaps, mech_steps, coupling_its = _restore(saved, ch, st)
        first = saved.meta["steps"] + 1
        log(f"resuming from {out / checkpoints.NAME}: t = {saved.meta['t']:.6g} s after {first - 1} steps")
    schedule = checkpoints.Schedule(scene)
    history = outfile.CsvLog(
        out / "history.csv",
        ["t [s]", "swelling_ratio"]
        + [f"gel_centre_{a} [mol/m^3]" for a in names]
        + ["gel_centre_fixed [mol/m^3]", "mechanical_steps"],
        fmt=lambda v: f"{v:.10g}",
    )
    history.rows(rows)  # resumed: the rows up to the checkpoint
    try:
        for k in range(first, len(times)):
            t = times[k]
            if k > 0:
                ch, st, n, it = _coupled_step(m, ch, st, c_bath, t - times[k - 1], f_scale)
                mech_steps += n
                coupling_its += it
            Q = float(dem.dual_volumes(st.x, lat.cells, lat.n).sum() / V0)
            rows.append((t, Q, *ch.c[:, centre], ch.c_fixed[centre], mech_steps))
            history.add(rows[-1])
            if k in keep:
                snaps[k] = (t, st.x.copy(), ch.c.copy(), ch.c_fixed.copy())
            if k % 10 == 0 or k == len(times) - 1:
                log(
                    f"  step {k:3d}  t = {t:9.4g} s  V/V0 = {Q:.5f}  c_{names[co]}(centre) = "
                    f"{ch.c[co, centre]:.5f} mM"
                )
            sig = stop.requested(None, float(t))
            if sig or (k > 0 and schedule.due(None, k, float(t))):
                counters = {"mechanical_steps": mech_steps, "coupling_iterations": coupling_its}
                _save(out, scene, k, float(t), ch, st, rows, snaps, counters)
                schedule.saved()
            if sig:
                raise stop.Interrupted(sig, float(t), k)
    finally:
        history.close()
    t_solve = time.perf_counter()
    _write_fields(out, lat, snaps, names)
    if scene.output.png:
        from .pictures import de_pictures

        de_pictures(out, scene, lat, snaps, rows, names[co], co)
    t_out = time.perf_counter()
    T = scene.physics.temperature
    cc, cA = ch.c[:, centre], float(ch.c_fixed[centre])
    z = m.ions.z
    st_c = donnan_state(z, c_bath, cA, temperature=T)
    _, y0 = interface_potential(z, c_bath, float(ch.c_fixed[face]))
    h_min = float(lat.L0.min())
    timings = {
        "mesh": t_mesh - t_wall,
        "setup": t_setup - t_mesh,
        "solve": t_solve - t_setup,
        "output": t_out - t_solve,
    }
    return summaries.build(
        scene.model,
        timings,
        final_time=float(times[-1]),
        gel_center=dict(zip(names, map(float, cc))),
        fixed_charge_center=cA,
        # from the centre's counter-ion: c = c_bath exp(-z y)
        donnan_potential=thermal_voltage(T) * math.log(c_bath[0] / cc[0]) / z[0],
        diffusion_potential_center=thermal_voltage(T) * float(ch.phi[centre]),
        donnan_potential_check=st_c.potential,
        interface_potential=y0 * thermal_voltage(T),
        swelling_ratio=rows[-1][1],
        mesh={
            "cells": int(len(lat.cells)),
            "dofs": (3 if lat.dim == 2 else 6) * lat.n,
            "particles": lat.n,
            "beams": int(len(lat.beams)),
            "h_min": h_min,
            "h_min_over_debye": h_min / st_c.debye_gel,
        },
        steps=len(times) - 1,
        newton_iterations=None,
        mechanical_steps=mech_steps,
        coupling_iterations=coupling_its,
        critical_step=m.integrator.dt_crit,
        mechanical_step=m.integrator.dt,
        force_kernel=m.integrator.kernel,
        youngs_modulus=m.youngs,
        poisson_ratio=m.poisson,
        fixed_charge_moles_change=abs(float((ch.c_fixed * ch.volume).sum() - m.n_fixed.sum()))
        / (float(m.n_fixed.sum()) or 1.0),  # (an uncharged gel: the absolute change, 0)
        electroneutrality=float(np.abs(np.asarray(z, float) @ ch.c - ch.c_fixed).max())
        / (float(ch.c_fixed.max()) or float(np.abs(ch.c).max())),
        wall_time=time.perf_counter() - t_wall,
        mesh_report=None if rep is None else rep.line(),
    )


def _coupled_step(m, ch, st, c_bath, dt: float, f_scale: float):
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
