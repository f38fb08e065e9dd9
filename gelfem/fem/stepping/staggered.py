"""A staggered (Poisson, then Nernst-Planck) step: a demonstration of why gelfem couples
monolithically. Each step solves Poisson with the old concentrations, then backward-Euler
Nernst-Planck with that potential. Above the charge-relaxation time lambda_D^2/D the lagged
potential over-corrects the space charge and the iteration diverges."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from ... import compat
from ..blocks.base import BATH
from ..forms import npp as npp_forms
from ..problem import Problem as ChemoElectric
from ..solvers.newton import NewtonSolver


def charge_relaxation_time(prob: ChemoElectric) -> float:
    """lambda_D^2 / D_max (s) for the smallest Debye length of the scene."""
    return prob.smesh.debye**2 / max(sp.D for sp in prob.scene.species)


def max_space_charge(prob: ChemoElectric) -> float:
    """max |sum z c + z_fix c_fix| / c_ref over owned nodes (charge of the nodal state)."""
    values = prob.values(owned=True)
    c = np.exp(prob.log_concentrations(values))
    # the open gel: its nodes off the interface (where the fixed charge is half the cells')
    field = prob.transport_fields[0]
    inside = (prob.inside(field) & ~prob.nodes_of(field, BATH))[: len(c)]
    rho = c @ np.array(prob.data.z, float) - np.where(inside, prob.fixed.x.array.max(), 0.0)
    local = float(np.abs(rho).max()) if len(rho) else 0.0
    return prob.smesh.mesh.comm.allreduce(local, op=MPI.MAX)


def staggered_run(prob: ChemoElectric, dt: float, steps: int) -> Iterator[tuple]:
    """Yield (step, max space charge, converged) for ``steps`` staggered steps of length dt (s)."""
    for k, rho, ok, *_ in _steps(prob, dt, steps):
        yield k, rho, ok


def march(
    prob: ChemoElectric,
    t_end: float,
    dt0: float,
    dt_max: float,
    tol: float,
    max_slabs: int,
    fixed_dt: bool = True,
    reuse: bool = True,
    solver: tuple | None = None,
    start: tuple[float, float, int] | None = None,
) -> Iterator:
    """The staggered scheme as a stepper of the FE runner (``numerics.coupling =
    "staggered"``): equal backward-Euler steps of ``time.dt_initial`` (round(end/dt) of them,
    at most max_slabs); a failed or non-finite step stops the run with SolverFailure.
    ``start = (t, dt, n)``: continue a checkpointed run after its step n (the state in w1;
    every step starts Newton afresh, so the continuation repeats the uninterrupted run)."""
    from ..problem import SlabResult, SolverFailure, min_concentration

    steps = max(1, min(max_slabs, int(round(t_end / dt0))))
    first = 1 if start is None else start[2] + 1
    for k, rho, ok, its, krylov in _steps(prob, dt0, steps, first):
        if not ok:
            raise SolverFailure(
                f"staggered step {k} (t = {k * dt0:.6g} s, dt = {dt0:.3g} s) failed or overflowed "
                f"(space charge {rho:.3g}): the lagged potential is unstable above the "
                f"charge-relaxation time {charge_relaxation_time(prob):.3g} s; use a smaller "
                "time.dt_initial or numerics.coupling = \"monolithic\""
            )
        yield SlabResult(k * dt0, dt0, its, its, 0, min_concentration(prob), k, dt0, krylov)


def _solvers(prob: ChemoElectric, dt: float):
    """(Poisson solver, Nernst-Planck solver, c, c_old, phi): Poisson with the old
    concentrations, then backward-Euler Nernst-Planck with that potential, each a Newton
    solver of its own on its own space."""
    mesh = prob.smesh.mesh
    cell = compat.cell_name(mesh)
    deg = prob.scene.numerics.degree
    ns = prob.ns
    Vc = compat.function_space(mesh, compat.fields_element(cell, deg, ns))
    Vp = compat.function_space(mesh, compat.element("Lagrange", cell, deg))
    c, c_old, phi = fem.Function(Vc), fem.Function(Vc), fem.Function(Vp)
    dx, dxl, scale = npp_forms.measures(
        mesh, prob.smesh.cell_tags, prob.data, prob.scene.numerics.lumped, deg
    )
    grad = lambda f: prob.data.length * ufl.grad(f)  # noqa: E731
    var = prob.data.variable
    dtc = fem.Constant(mesh, PETSc.ScalarType(dt / prob.scales.time))
    vc, vp = compat.components(ufl.TestFunction(Vc)), ufl.TestFunction(Vp)
    cu, cu_old = compat.components(c), compat.components(c_old)
    cs_old = [npp_forms.concentration(cu_old[a], var) for a in range(ns)]
    r_p = scale * npp_forms.poisson(phi, cs_old, prob.fixed, vp, prob.data, dx, dxl)
    r_c = 0
    for a in range(ns):
        flux = npp_forms.flux(cu[a], phi, prob.data.z[a], var, grad)
        r_c += (npp_forms.concentration(cu[a], var) - cs_old[a]) * vc[a] * dxl
        r_c += dtc * prob.data.D[a] * ufl.inner(flux, grad(vc[a])) * dx
    fdim = mesh.topology.dim - 1
    facets = prob.smesh.facet_tags.find(prob.smesh.groups["outer"])
    bc_p = [fem.dirichletbc(PETSc.ScalarType(0.0), compat.locate_dofs_topological(Vp, fdim, facets), Vp)]
    subs = [compat.sub(Vc, a) for a in range(ns)]
    bc_c = [
        fem.dirichletbc(prob.bc_values[a], compat.locate_dofs_topological(sub, fdim, facets), sub)
        for a, sub in enumerate(subs)
    ]
    n = prob.scene.numerics
    sp = NewtonSolver(r_p, phi, bc_p, n.solver, n.newton_rtol, n.newton_atol, 10)
    sc = NewtonSolver(scale * r_c, c, bc_c, n.solver, n.newton_rtol, n.newton_atol, n.newton_max_it)
    return sp, sc, c, c_old, phi


def _steps(prob: ChemoElectric, dt: float, steps: int, first: int = 1):
    sp, sc, c, c_old, phi = _solvers(prob, dt)
    ns, fields = prob.ns, prob.transport_fields
    for a, f in enumerate(fields):  # the staggered spaces: the state's nodes, in order
        c.x.array.reshape(-1, ns)[:, a] = prob.one.values(prob.w1, f)
    phi.x.array[:] = prob.one.values(prob.w1, "phi")
    try:
        for k in range(first, steps + 1):
            c_old.x.array[:] = c.x.array
            rp = sp.solve()
            rc = sc.solve()
            ok = rp.converged and rc.converged
            for a, f in enumerate(fields):
                prob.one.assign(prob.w1, f, c.x.array.reshape(-1, ns)[:, a])
            prob.one.assign(prob.w1, "phi", phi.x.array)
            finite = bool(np.all(np.isfinite(prob.w1.x.array)))
            rho = max_space_charge(prob) if finite else np.inf
            yield k, rho, ok and finite, rp.iterations + rc.iterations, rp.krylov + rc.krylov
            if not (ok and finite):
                return
    finally:
        sp.destroy()
        sc.destroy()
