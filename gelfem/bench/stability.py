"""Stability map: where each method converges, diverges or converges to something wrong.

Field methods (monolithic / staggered coupling x log / concentration variable): from the
equilibrium with the initial bath, the bath is exchanged and ``STEPS`` backward-Euler steps
of dt are taken, for dt over the charge-relaxation time tau = lambda_D^2/D from 1e-2 to 1e6
and meshes with h_min/Debye from 0.1 to 10. Outcome: "diverged" when a step fails (Newton,
non-finite values, or the staggered space charge growing 20-fold), else "wrong" when the
error exceeds 1e-2, else "converged". Error: the larger relative error of the gel-centre
cation and the Donnan potential (gel centre against the bath) at t = STEPS dt, against
monolithic dG(2) slabs of the log variable on the same mesh, adaptive from tau/100 with
tolerance 1e-7 (the log variable is exact in equilibrium on any mesh).

Why the same mesh: the bath exchange at t = 0 is a jump at the interface, and its nodal
representation puts a mesh-dependent charge into the double layer; for t < ~100 tau the
potential (up to kV in that instant) differs by ~2% between meshes of h/Debye 0.1 and 0.05
(measured), so a reference on another mesh would call every method wrong there.

Discrete elements: the lattice's mechanical step over its critical step 2/omega_max against
the damping (fraction of critical for the lowest mode). "gelfem" is the integrator as the
runs use it, which refuses a step above the critical one (outcome "refused"); "unguarded"
is the same velocity Verlet with the guard lifted, to show what the refusal prevents.
Error: the final swelling ratio against the statistical theory."""

from __future__ import annotations

import dataclasses
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import levels, stop
from . import measure
from . import methods as mt

COLUMNS = ("method", "dt_over_tau", "h_over_debye", "outcome", "error", "axes")
WRONG = 1e-2
STEPS = 10


@dataclass(frozen=True)
class Grid:
    dt_over_tau: tuple
    h_over_debye: tuple
    de_dt_over_critical: tuple
    de_damping: tuple


def grid(quick: bool) -> Grid:
    if quick:
        return Grid(
            (1e-2, 1e-1, 0.5, 1.0, 10.0, 1e2, 1e4, 1e6), (0.1, 1.0, 10.0), (0.5, 0.9, 1.1, 2.0), (0.3, 0.9)
        )
    return Grid(
        (1e-2, 1e-1, 0.5, 1.0, 2.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6),
        (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 10.0),
        (0.25, 0.5, 0.9, 1.1, 1.5, 2.0),
        (0.1, 0.3, 0.9, 2.0),
    )


def outcome(ok: bool, error: float) -> str:
    if not ok or not math.isfinite(error):
        return "diverged"
    return "wrong" if error > WRONG else "converged"


def field_map(scene, g: Grid, log=print) -> list[dict]:
    from ..geometry.box import smallest_debye
    from . import stepping

    s0 = mt.base(scene).with_(time={"scheme": "dG0"})
    debye = smallest_debye(s0)
    rows = []
    for r in g.h_over_debye:
        mesh = {"interface_size": r * debye}
        with measure.quiet():
            ref_d = stepping.disturbed(s0.with_(geometry=mesh, time={"scheme": "dG2"}))
            refs = {f: stepping.reference(ref_d, STEPS * f * ref_d.tau) for f in g.dt_over_tau}
        for var in ("log", "concentration"):
            with measure.quiet():
                d = stepping.disturbed(s0.with_(geometry=mesh, numerics={"variable": var}))
            for coupling in ("monolithic", "staggered"):
                line = []
                for f in g.dt_over_tau:
                    stop.check(None, 0.0, len(rows))  # a signal ends `gelfem bench` here
                    with measure.quiet():
                        w = stepping.window(d, coupling, f * d.tau, STEPS)
                    err = (
                        max(
                            float(measure.relative(w.values[k], refs[f][k]))
                            for k in ("cation", "donnan_potential")
                        )
                        if w.outcome_ok
                        else math.nan
                    )
                    res = outcome(w.outcome_ok, err)
                    rows.append(
                        {
                            "method": f"{coupling}, {var}",
                            "dt_over_tau": f,
                            "h_over_debye": float(f"{d.h_over_debye:.3g}"),
                            "outcome": res,
                            "error": err,
                            "axes": "dt/tau, h_min/Debye",
                        }
                    )
                    line.append(res[0])
                log(
                    f"  {coupling:>10s} {var:>13s} h/Debye {r:5g}: {''.join(line)}  "
                    f"(dt/tau {', '.join(f'{f:g}' for f in g.dt_over_tau)})"
                )
    return rows


def de_relaxation(scene, dt_factor: float, damping: float, guarded: bool) -> tuple[str, float]:
    """(outcome, error) of a DE run with the mechanical step dt_factor x critical."""
    from ..de import model as dem
    from ..de.dynamics import UnstableStep
    from ..de.lattice import from_msh
    from ..geometry.build import write_msh
    from ..theory.statistical import equilibrium

    with tempfile.TemporaryDirectory(prefix="gelfem-bench-") as tmp:
        write_msh(scene, Path(tmp) / "gel.msh")
        lat = from_msh(Path(tmp) / "gel.msh")
    m = dem.build(scene.with_(discrete={"damping": damping}), lat)
    crit = m.integrator.dt_crit
    try:
        integ = dataclasses.replace(m.integrator, dt=dt_factor * crit, dt_crit=crit if guarded else math.inf)
    except UnstableStep:
        return "refused", math.nan
    m = dataclasses.replace(m, integrator=integ)
    ch = dem.initial_chemistry(m)
    st = integ.start(dem.start_state(m), lat.L0.copy())
    times = np.concatenate(
        [[0.0], np.geomspace(scene.time.end * 1e-4, scene.time.end, scene.discrete.chem_steps)]
    )
    f_tol = float(np.abs(m.beams.ka).max() * lat.L0.min() * 1e-7)
    c_bath = m.ions.final  # every species of the bath after t = 0 (mol/m^3)
    try:
        for k in range(1, len(times)):
            ch = dem.chem_step(m, ch, st.x, c_bath, times[k] - times[k - 1])
            lam = dem.eigen_stretch(m, ch, c_bath)
            st, _ = integ.relax(st, dem.rest_lengths(m, lam), f_tol, 20000)
    except UnstableStep:
        return "diverged", math.nan
    Q = float(dem.dual_volumes(st.x, lat.cells, lat.n).sum() / lat.volume0.sum())
    if not math.isfinite(Q):
        return "diverged", math.nan
    Q_stat = equilibrium(scene)["swelling_ratio"]
    err = abs(Q - Q_stat) / Q_stat
    return outcome(True, err), err


def de_map(scene, g: Grid, log=print) -> list[dict]:
    """DE stability on the coarsest lattice of the work-precision chart, to the steady state."""
    lattice = next(lv.name for lv in levels.by_cost(lambda lv: lv.lattice))
    s = mt.apply(mt.base(scene), mt.Setting("de", mt.lattice_overrides(5, scene)), lattice, True)
    s = s.with_(discrete={"chem_steps": 10})
    rows = []
    for guarded in (True, False):
        name = "DE, gelfem integrator" if guarded else "DE, unguarded Verlet"
        for damp in g.de_damping:
            line = []
            for f in g.de_dt_over_critical:
                stop.check(None, 0.0, len(rows))
                res, err = de_relaxation(s, f, damp, guarded)
                rows.append(
                    {
                        "method": name,
                        "dt_over_tau": f,
                        "h_over_debye": damp,
                        "outcome": res,
                        "error": err,
                        "axes": "dt/critical step, damping (fraction of critical)",
                    }
                )
                line.append(res[0])
            log(
                f"  {name:>24s} damping {damp:4g}: {''.join(line)}  "
                f"(dt/critical {', '.join(f'{f:g}' for f in g.de_dt_over_critical)})"
            )
    return rows


def stability(scene, quick: bool, log=print, g: Grid | None = None) -> list[dict]:
    g = g or grid(quick)
    rows = []
    if "staggered" in levels.compose(scene).couplings:
        rows += field_map(scene, g, log)
    else:
        staggered = ", ".join(lv.name for lv in levels.by_cost(lambda lv: "staggered" in lv.couplings))
        log(
            f"stability: field map skipped (the staggered coupling exists for the {staggered} "
            f"model only; scene is {scene.model!r})"
        )
    rows += de_map(scene, g, log)
    return rows
