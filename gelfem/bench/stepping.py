"""Fixed steps right after the bath exchange (t = 0), monolithic or staggered: the regime
where the double layer relaxes (charge-relaxation time tau = lambda_D^2 / D). Used by the
stability map and by the staggered/monolithic work-precision window.

The chemo-electric problem is built and equilibrated once per scene (``Disturbed``); every
window restarts from that equilibrium. Newton stops are the tight ones the runner asks for
below 1 us steps."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

TIGHT_NEWTON = {"newton_atol": 1e-14, "newton_rtol": 1e-12, "newton_stol": 1e-12, "newton_max_it": 40}
BLOW_UP = 20.0  # staggered: the space charge grew this much above its start: diverged


@dataclass
class Disturbed:
    prob: object
    start: np.ndarray  # w1 in equilibrium with the initial bath
    tau: float  # charge-relaxation time, s
    probes: tuple  # NodeProbes: gel centre, gel face (x-axis), far bath boundary

    @property
    def h_over_debye(self) -> float:
        return self.prob.smesh.h_min_over_debye


@dataclass(frozen=True)
class Window:
    outcome_ok: bool  # every step converged and finite (staggered: no blow-up)
    wall: float  # s, the steps only
    values: dict  # cation (mol/m^3), donnan_potential, interface_potential (V)
    steps: int


def disturbed(scene) -> Disturbed:
    """Mesh, problem and the equilibrium with the initial bath of a chemo-electric scene."""
    from ..fem import problem as ce
    from ..fem.driver import points
    from ..fem.mesh import load_mesh
    from ..fem.output.probes import FieldProbe
    from ..fem.solvers.build import equilibrium_solver
    from ..fem.stepping.staggered import charge_relaxation_time

    scene = scene.with_(numerics=TIGHT_NEWTON)
    prob = ce.build(scene, load_mesh(scene))
    ce.donnan_guess(prob, scene.bath.salt_initial)
    eq = equilibrium_solver(prob)
    res = eq.solve()
    eq.destroy()
    if not res.converged:
        raise ce.SolverFailure(f"initial equilibrium did not converge (SNES reason {res.reason})")
    probes = tuple(FieldProbe(prob, p) for p in points(scene))
    return Disturbed(prob, prob.w1.x.array.copy(), charge_relaxation_time(prob), probes)


def _restart(d: Disturbed) -> None:
    from ..fem import problem as ce

    s = d.prob.scene
    d.prob.w1.x.array[:] = d.start
    ce.exchange_bath(d.prob, s.bath.salt_initial, s.bath.salt)


def values(d: Disturbed) -> dict:
    p = d.prob
    centre, face, far = (pr.values() for pr in d.probes)
    k = next(a for a, z in enumerate(p.data.z) if z > 0)  # the first cation
    c = np.exp(p.log_concentrations(centre)[k])
    psi = p.scales.potential
    return {
        "cation": float(c * p.scales.concentration),
        "donnan_potential": float((centre["phi"] - far["phi"]) * psi),
        "interface_potential": float((face["phi"] - far["phi"]) * psi),
    }


def window(d: Disturbed, coupling: str, dt: float, steps: int) -> Window:
    """``steps`` steps of ``dt`` seconds from the bath exchange."""
    from ..fem import problem as ce
    from ..fem.stepping.march import march
    from ..fem.stepping.staggered import max_space_charge, staggered_run

    _restart(d)
    ok, n = True, 0
    t0 = time.perf_counter()
    try:
        if coupling == "staggered":
            rho0 = max_space_charge(d.prob)
            for n, rho, conv in staggered_run(d.prob, dt, steps):
                if not conv or not np.isfinite(rho) or rho > BLOW_UP * rho0:
                    ok = False
                    break
        else:
            for st in march(d.prob, steps * dt, dt, dt, 1.0, steps, fixed_dt=True):
                n = st.slab
    except ce.SolverFailure:
        ok = False
    wall = time.perf_counter() - t0
    vals = values(d)
    ok = ok and n == steps and all(np.isfinite(v) for v in vals.values())
    return Window(ok, wall, vals, n)


def reference(d: Disturbed, t_end: float, tol: float = 1e-7) -> dict:
    """The state at t_end from adaptive monolithic slabs starting at tau/100 (the problem's
    own scheme; use dG2 for a reference)."""
    from ..fem.stepping.march import march

    _restart(d)
    dt0 = min(d.tau / 100, t_end / 100)
    for _ in march(d.prob, t_end, dt0, t_end, tol, 10**5):
        pass
    return values(d)
