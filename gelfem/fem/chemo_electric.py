"""Chemo-electric multi-field model: monolithic Nernst-Planck-Poisson on gel + bath with
space-time dG(q) slabs. Set-up (spaces, boundary conditions, forms) and the slab stepper.

Data flow: Scene -> ChemoElectric (spaces, forms, solver; scene untouched) -> stepper
generator yielding SlabResult -> hooks (output, progress) in ``fem.runner``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from ..errors import RunFailure
from ..geometry.box import GROUPS
from ..theory.donnan import bath_concentrations, donnan_state
from ..units import Scales, VACUUM_PERMITTIVITY
from . import mechanics, npp_forms
from .dg_time import scheme_degree, slab
from .newton import NewtonSolver


class SolverFailure(RunFailure):
    """The run cannot go on (Newton failed at the smallest allowed step)."""


def scales_of(scene) -> Scales:
    p = scene.physics
    return Scales(length=min(scene.geometry.gel) / 2, concentration=scene.bath.salt_initial,
                  diffusivity=max(sp.D for sp in scene.species), temperature=p.temperature,
                  permittivity=p.relative_permittivity * p.permittivity_scaling * VACUUM_PERMITTIVITY)


@dataclass
class SlabResult:
    t: float                 # s, slab end
    dt: float                # s
    iterations: int
    linear_solves: int
    retries: int
    min_concentration: float  # mol/m^3, smallest nodal concentration at the slab end
    slab: int
    next_dt: float = 0.0      # s, the length the next slab will try (checkpoints)


@dataclass
class ChemoElectric:
    scene: object
    smesh: object
    scales: Scales
    data: npp_forms.NPPData
    W1: object                  # one copy: [u_1..u_n, phi]
    W: object                   # slab: (q+1) copies
    w: object                   # slab unknown
    w1: object                  # steady / slab-start state (one copy)
    fixed: object               # DG0 nondimensional fixed charge
    D_field: object             # DG0 diffusivity multiplier (bath mixing)
    bc_values: list             # Constants: log/conc value per species on `outer`
    q: int
    info: dict = field(default_factory=dict)
    nd: int = 0                 # displacement components (chemo-electro-mechanical model)
    mech: object = None         # mechanics.MechData when nd > 0

    @property
    def ns(self) -> int:
        return len(self.data.z)

    @property
    def nf(self) -> int:
        return self.ns + 1 + self.nd


def _dg0(mesh, cell_tags, gel_value: float, bath_value: float):
    V0 = compat.function_space(mesh, compat.element("DG", compat.cell_name(mesh), 0))
    f = fem.Function(V0)
    f.x.array[:] = bath_value
    gel_cells = cell_tags.find(GROUPS["gel"])
    f.x.array[gel_cells] = gel_value
    f.x.scatter_forward()
    return f


def build(scene, smesh, bath_mixing: float = 1.0, closed: bool = False) -> ChemoElectric:
    """Spaces, fixed charge, boundary conditions for a scene on a loaded mesh."""
    sc = scales_of(scene)
    mesh = smesh.mesh
    ns = len(scene.species)
    data = npp_forms.NPPData(
        z=tuple(sp.z for sp in scene.species), D=tuple(sp.D / sc.diffusivity for sp in scene.species),
        ell2=sc.ell2, length=sc.length, dim=scene.geometry.dim, variable=scene.numerics.variable)
    q = scheme_degree(scene.time.scheme)
    cell = compat.cell_name(mesh)
    deg = scene.numerics.degree
    nd = scene.geometry.dim if scene.model == "chemo-electro-mechanical" else 0
    nf = ns + 1 + nd
    W1 = compat.function_space(mesh, compat.element("Lagrange", cell, deg, (nf,)))
    W = compat.function_space(mesh, compat.element("Lagrange", cell, deg, (nf * (q + 1),)))
    fixed = _dg0(mesh, smesh.cell_tags, scene.gel.fixed_charge / sc.concentration, 0.0)
    D_field = _dg0(mesh, smesh.cell_tags, 1.0, bath_mixing)
    cb = bath_concentrations(scene.species, scene.bath.salt_initial)
    bc_values = [fem.Constant(mesh, PETSc.ScalarType(_var(c / sc.concentration, data.variable)))
                 for c in cb]
    prob = ChemoElectric(scene, smesh, sc, data, W1, W, fem.Function(W), fem.Function(W1), fixed,
                         D_field, bc_values, q, nd=nd,
                         mech=mechanics.setup(scene, mesh, sc) if nd else None)
    prob.info["closed"] = closed
    return prob


def _var(c: float, variable: str) -> float:
    return math.log(c) if variable == "log" else c


def dirichlet(prob: ChemoElectric, space, copies: int):
    """Bath values (species) and zero potential on `outer`, for every temporal copy; the
    displacement's conditions from ``mechanics``."""
    mesh = prob.smesh.mesh
    fdim = mesh.topology.dim - 1
    facets = prob.smesh.facet_tags.find(GROUPS["outer"])
    bcs = mechanics.dirichlet(prob, space, copies) if prob.nd else []
    for j in range(copies):
        for k in range(prob.ns + 1):
            sub = space.sub(j * prob.nf + k)
            dofs = compat.locate_dofs_topological(sub, fdim, facets)
            if k < prob.ns:
                if prob.info["closed"]:
                    continue
                bcs.append(fem.dirichletbc(prob.bc_values[k], dofs, sub))
            else:
                bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))
    return bcs


def set_bath(prob: ChemoElectric, salt: float) -> None:
    for const, c in zip(prob.bc_values, bath_concentrations(prob.scene.species, salt)):
        const.value = _var(c / prob.scales.concentration, prob.data.variable)
    if prob.nd:
        mechanics.set_bath(prob.mech, prob.scene.species, salt, prob.scales.concentration)


def gel_mask(prob: ChemoElectric, space) -> np.ndarray:
    """Dofs (nodes) inside the closed gel box."""
    x = space.tabulate_dof_coordinates()
    half = np.array(prob.scene.geometry.gel) / 2
    tol = 1e-9 * half.min()
    return np.all(np.abs(x[:, :len(half)]) <= half + tol, axis=1)


def donnan_guess(prob: ChemoElectric, salt: float, stretch: float = 1.0) -> None:
    """Piecewise Donnan state into w1: the flat start of the equilibrium solve. On a
    deforming domain the gel is given the homogeneous ``stretch`` (statistical theory) and
    the Donnan state of its diluted fixed charge."""
    sc = prob.scales
    cb = bath_concentrations(prob.scene.species, salt)
    if prob.nd:
        mechanics.homogeneous_guess(prob, stretch)
    st = donnan_state(prob.data.z, cb, prob.scene.gel.fixed_charge / stretch**prob.nd,
                      temperature=prob.scene.physics.temperature)
    inside = gel_mask(prob, prob.W1)
    arr = prob.w1.x.array.reshape(-1, prob.nf)
    for a in range(prob.ns):
        arr[:, a] = np.where(inside, _var(st.c_gel[a] / sc.concentration, prob.data.variable),
                             _var(cb[a] / sc.concentration, prob.data.variable))
    arr[:, prob.ns] = np.where(inside, st.y, 0.0)
    prob.w1.x.scatter_forward()


def equilibrium_solver(prob: ChemoElectric) -> NewtonSolver:
    mesh = prob.smesh.mesh
    dx, dxl, scale = npp_forms.measures(mesh, prob.smesh.cell_tags, prob.data,
                                        prob.scene.numerics.lumped, prob.scene.numerics.degree)
    U = [prob.w1[k] for k in range(prob.nf)]
    V = ufl.TestFunction(prob.W1)
    Vs = [V[k] for k in range(prob.nf)]
    r = npp_forms.steady_residual(U, Vs, prob.fixed, prob.data, dx, dxl, scale, prob.D_field,
                                  pb=mechanics.pullback(U, prob))
    if prob.nd:
        r += scale * mechanics.residual(U, Vs, prob, dx)
    n = prob.scene.numerics
    return NewtonSolver(r, prob.w1, dirichlet(prob, prob.W1, 1), n.solver, n.newton_rtol,
                        n.newton_atol, max(n.newton_max_it, 50), dict(n.petsc), stol=n.newton_stol)


def slab_solver(prob: ChemoElectric, dt_const, sources=None) -> NewtonSolver:
    mesh = prob.smesh.mesh
    dx, dxl, scale = npp_forms.measures(mesh, prob.smesh.cell_tags, prob.data,
                                        prob.scene.numerics.lumped, prob.scene.numerics.degree)
    q, nf, ns = prob.q, prob.nf, prob.ns
    U = [[prob.w[j * nf + k] for k in range(nf)] for j in range(q + 1)]
    V = ufl.TestFunction(prob.W)
    Vs = [[V[j * nf + k] for k in range(nf)] for j in range(q + 1)]
    c_old = [npp_forms.concentration(prob.w1[a], prob.data.variable) for a in range(ns)]
    pbs = [mechanics.pullback(U[j], prob) for j in range(q + 1)]
    r = npp_forms.slab_residual(U, Vs, c_old, prob.fixed, prob.data, slab(q), dt_const, dx, dxl,
                                scale, sources, prob.D_field, pbs,
                                mechanics.pullback(prob.w1, prob))
    if prob.nd:     # quasi-static balance at every temporal node, like Poisson
        r += scale * sum(mechanics.residual(U[j], Vs[j], prob, dx) for j in range(q + 1))
    n = prob.scene.numerics
    return NewtonSolver(r, prob.w, dirichlet(prob, prob.W, q + 1), n.solver, n.newton_rtol,
                        n.newton_atol, n.newton_max_it, dict(n.petsc), stol=n.newton_stol)


def spread_start(prob: ChemoElectric) -> None:
    """Every temporal copy of the slab unknown := slab-start state (Newton's first guess)."""
    start = prob.w1.x.array.reshape(-1, prob.nf)
    arr = prob.w.x.array.reshape(-1, prob.nf * (prob.q + 1))
    for j in range(prob.q + 1):
        arr[:, j * prob.nf:(j + 1) * prob.nf] = start
    prob.w.x.scatter_forward()


def take_end(prob: ChemoElectric) -> None:
    arr = prob.w.x.array.reshape(-1, prob.nf * (prob.q + 1))
    prob.w1.x.array.reshape(-1, prob.nf)[:] = arr[:, prob.q * prob.nf:(prob.q + 1) * prob.nf]
    prob.w1.x.scatter_forward()


def min_concentration(prob: ChemoElectric, arr=None) -> float:
    arr = prob.w1.x.array.reshape(-1, prob.nf) if arr is None else arr
    n_own = prob.W1.dofmap.index_map.size_local
    vals = arr[:n_own, :prob.ns]
    c = np.exp(vals) if prob.data.variable == "log" else vals
    local = float(c.min()) if c.size else np.inf
    return prob.smesh.mesh.comm.allreduce(local, op=MPI.MIN) * prob.scales.concentration


def replace_bath(prob: ChemoElectric, salt_old: float, salt_new: float) -> None:
    """t = 0: the bath is exchanged, its ion concentrations scale by salt_new/salt_old."""
    ratio = salt_new / salt_old
    outside = ~gel_mask(prob, prob.W1)
    arr = prob.w1.x.array.reshape(-1, prob.nf)
    for a in range(prob.ns):
        if prob.data.variable == "log":
            arr[outside, a] += math.log(ratio)
        else:
            arr[outside, a] *= ratio
    prob.w1.x.scatter_forward()


def slab_jump(prob: ChemoElectric, sl) -> float:
    """max |U(t_{n-1}^+) - U(t_{n-1}^-)| over owned nodes and species: the jump that dG(q)
    penalises at the slab start, a local error indicator of order dt^(q+1)."""
    nf, q = prob.nf, prob.q
    n_own = prob.W1.dofmap.index_map.size_local
    arr = prob.w.x.array.reshape(-1, nf * (q + 1))[:n_own]
    start = sum(sl.start_values[j] * arr[:, j * nf:j * nf + prob.ns] for j in range(q + 1))
    old = prob.w1.x.array.reshape(-1, nf)[:n_own, :prob.ns]
    local = float(np.abs(start - old).max()) if n_own else 0.0
    return prob.smesh.mesh.comm.allreduce(local, op=MPI.MAX)


def march(prob: ChemoElectric, t_end: float, dt0: float, dt_max: float, tol: float,
          max_slabs: int, sources_factory=None, fixed_dt: bool = False, reuse: bool = True,
          start: tuple[float, float, int] | None = None, fresh_every: int = 0):
    """Generator of accepted slabs from the state in w1 at t = 0 to t_end (s).

    Slab length control: the jump at the slab start (max norm of the species variables) is
    an O(dt^(q+1)) local error indicator; the ideal next length dt (tol/jump)^(1/(q+1)) is
    rounded down to dt0 * 2^k, so that runs of equal slabs reuse the LU factorisation of the
    slab Jacobian (modified Newton; a fresh Jacobian when the reused one converges slowly or
    fails, then full Newton). A slab whose jump exceeds 4 tol is redone at half length. A
    failure of full Newton retries the slab at a quarter of the length; below 1e-9 of the first length
    the run stops with SolverFailure.

    ``start = (t, dt, n)`` continues a checkpointed run (time, next slab length, slabs done);
    ``fresh_every = k`` takes a fresh Jacobian after every k-th slab, where checkpoints are
    written, so that a resumed run repeats the uninterrupted one exactly."""
    sc = prob.scales
    sl = slab(prob.q)
    dt_const = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(dt0 / sc.time))
    t_const = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(0.0))
    sources = sources_factory(t_const, dt_const) if sources_factory else None
    solver = slab_solver(prob, dt_const, sources)
    solver.reuse = reuse
    prob.info["slab_dofs"] = prob.W.dofmap.index_map.size_global * prob.W.dofmap.index_map_bs
    t, dt, n = start if start is not None else (0.0, dt0, 0)
    dt_floor = dt0 * 1e-9
    last_dt = None
    order = prob.q + 1
    try:
        while t < t_end * (1 - 1e-12) and n < max_slabs:
            step = min(dt, t_end - t)
            retries, lin = 0, 0
            if fresh_every and n % fresh_every == 0:
                last_dt = None           # a checkpoint was written here: fresh Jacobian
            while True:
                if step != last_dt:
                    solver.refresh()
                    last_dt = step
                dt_const.value = step / sc.time
                t_const.value = t / sc.time
                spread_start(prob)
                res = solver.solve()
                lin += res.linear_solves
                fresh = res.linear_solves > 0      # this solve started from a new Jacobian
                if res.converged and (fresh or not reuse or res.iterations <= 12):
                    jump = slab_jump(prob, sl)
                    if fixed_dt or jump <= 4 * tol or step <= dt0:
                        break
                    step *= 0.5          # too large a jump: redo at half length
                    dt = step
                    retries += 1
                    continue
                if solver.reuse and res.linear_solves == 0:
                    solver.refresh()      # stale Jacobian: try once more with a fresh one
                    continue
                if solver.reuse:          # modified Newton failed: full Newton, same slab
                    solver.reuse = False
                    solver.refresh()
                    continue
                solver.reuse = reuse
                retries += 1
                if fixed_dt or step * 0.25 < dt_floor:
                    raise SolverFailure(
                        f"Newton failed at t = {t:.6g} s with dt = {step:.3g} s "
                        f"(SNES reason {res.reason}); cannot go on")
                step *= 0.25
                dt = step
            solver.reuse = reuse
            take_end(prob)
            t += step
            n += 1
            if not fixed_dt:
                ideal = step * (tol / max(jump, 1e-300)) ** (1.0 / order)
                ideal = min(ideal, 2.0 * step, dt_max)
                k = math.floor(math.log2(max(ideal, dt0) / dt0) + 1e-9)
                dt = min(dt0 * 2.0**k, dt_max)
            yield SlabResult(t, step, res.iterations, lin, retries, min_concentration(prob), n, dt)
    finally:
        solver.destroy()
