"""Chemo-electric multi-field model: monolithic Nernst-Planck-Poisson on gel + bath with
space-time dG(q) slabs. Set-up (spaces, boundary conditions, forms) and the slab stepper.

Data flow: Scene -> Problem (the level's blocks laid out in one mixed space; scene untouched)
-> solvers (residual = sum of the blocks' terms) -> stepper generator yielding SlabResult ->
output hooks in ``fem.runner``. Fields are found by name (``prob.layout``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from .. import compat
from ..geometry.box import GROUPS
from ..theory.donnan import bath_concentrations, donnan_state
from ..units import Scales, VACUUM_PERMITTIVITY
from . import fieldsplit, npp_forms, npp_schur, slab_kronecker
from .dg_time import extrapolation, next_length, scheme_degree, slab
from .layout import Layout
from .newton import NewtonSolver
from .slab_retry import SolverFailure as SolverFailure  # raised here, caught as ce.SolverFailure
from .slab_retry import Rules, solve_slab

if TYPE_CHECKING:
    from ..levels import Level
    from ..scene import Scene
    from .dg_time import Slab
    from .mechanics import MechData
    from .mesh import SceneMesh
    from .slab_retry import Solved


def scales_of(scene: Scene) -> Scales:
    p = scene.physics
    return Scales(
        length=min(scene.geometry.gel) / 2,
        concentration=scene.bath.salt_initial,
        diffusivity=max(sp.D for sp in scene.species),
        temperature=p.temperature,
        permittivity=p.relative_permittivity * p.permittivity_scaling * VACUUM_PERMITTIVITY,
    )


@dataclass
class SlabResult:
    t: float  # s, slab end
    dt: float  # s
    iterations: int
    linear_solves: int
    retries: int
    min_concentration: float  # mol/m^3, smallest nodal concentration at the slab end
    slab: int
    next_dt: float = 0.0  # s, the length the next slab will try (checkpoints)
    krylov: tuple = ()  # Krylov iterations per Newton step (every attempt of the slab)

    @classmethod
    def accepted(cls, t: float, done: Solved, c_min: float, n: int, next_dt: float) -> SlabResult:
        """The slab ending at t, solved as ``done`` says (``slab_retry``)."""
        its, lin, krylov = done.result.iterations, done.linear_solves, done.krylov
        return cls(t, done.step, its, lin, done.retries, c_min, n, next_dt, krylov)


@dataclass(frozen=True)
class Measures:
    dx: object  # gradient terms (quadrature degree 2p)
    dxl: object  # mass and charge terms (vertex quadrature when lumped)
    scale: float  # L^-d: the nondimensional measure


@dataclass(frozen=True)
class Start:
    """The flat start of the equilibrium solve, handed to every block's ``initial``."""

    inside: np.ndarray  # nodes of the mixed space inside the gel
    c_bath: tuple  # mol/m^3 per species
    c_gel: tuple  # mol/m^3 per species (Donnan when the level is charged)
    y: float  # Donnan potential (RT/F), 0 without a potential
    stretch: float  # homogeneous stretch of the gel (deforming levels)


@dataclass(frozen=True)
class Problem:
    """One FE level on one mesh: spaces, functions and the blocks' data. The record itself
    is never rebound (the Functions hold the state); the scene is never changed."""

    scene: object
    level: object  # gelfem.levels.Level
    smesh: object
    scales: Scales
    data: npp_forms.NPPData
    layout: Layout  # named fields of one copy
    W1: object  # one copy of the layout
    W: object  # slab: (q+1) copies
    w: object  # slab unknown
    w1: object  # steady / slab-start state (one copy)
    fixed: object  # DG0 nondimensional fixed charge
    D_field: object  # DG0 diffusivity multiplier (bath mixing)
    q: int
    closed: bool = False  # no bath values on `outer` (conservation tests)
    parts: dict = field(default_factory=dict)  # block name -> what its setup returned

    @property
    def ns(self) -> int:
        return len(self.data.z)

    @property
    def nf(self) -> int:
        return self.layout.size

    @property
    def nd(self) -> int:
        return self.layout.components("d") if "d" in self.layout else 0

    @property
    def bc_values(self) -> list:
        return self.parts["ions"]

    @property
    def mech(self) -> MechData | None:
        return self.parts.get("mechanics")

    @property
    def species_columns(self) -> list[int]:
        from .blocks import ion_fields

        return self.layout.indices(ion_fields(self.scene))

    @property
    def slab_dofs(self) -> int:
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    def split(self, w: fem.Function, copy: int = 0) -> dict:
        """Field name -> UFL component(s) of temporal copy ``copy`` of a Function."""
        return self.layout.split(compat.components(w)[copy * self.nf : (copy + 1) * self.nf])

    def pullback(self, U: dict) -> npp_forms.Pullback:
        """Pull-back of the transport terms (identity without a displacement field); made
        once per split copy (kept in ``U["pullback"]``), so that every block's terms share
        one J and J C^-1 in the form."""
        if "d" not in U:
            return npp_forms.FIXED
        if "pullback" not in U:
            from . import mech_forms

            F = mech_forms.deformation_gradient(U["d"], self.data.length, self.nd)
            U["pullback"] = mech_forms.pullback(F)
        return U["pullback"]

    def outer_dofs(self, sub: fem.FunctionSpace) -> np.ndarray:
        fdim = self.smesh.mesh.topology.dim - 1
        return compat.locate_dofs_topological(sub, fdim, self.smesh.facet_tags.find(GROUPS["outer"]))

    def measures(self) -> Measures:
        n = self.scene.numerics
        return Measures(
            *npp_forms.measures(self.smesh.mesh, self.smesh.cell_tags, self.data, n.lumped, n.degree)
        )


ChemoElectric = Problem  # the former name


def _dg0(mesh, cell_tags, gel_value: float, bath_value: float):
    V0 = compat.function_space(mesh, compat.element("DG", compat.cell_name(mesh), 0))
    f = fem.Function(V0)
    f.x.array[:] = bath_value
    gel_cells = cell_tags.find(GROUPS["gel"])
    f.x.array[gel_cells] = gel_value
    f.x.scatter_forward()
    return f


def build(
    scene: Scene, smesh: SceneMesh, bath_mixing: float = 1.0, closed: bool = False, level: Level | None = None
) -> Problem:
    """Spaces, fixed charge and the blocks' data of the scene's level on a loaded mesh."""
    from .. import levels

    level = levels.get(scene.model) if level is None else level
    sc = scales_of(scene)
    mesh = smesh.mesh
    data = npp_forms.NPPData(
        z=tuple(sp.z for sp in scene.species),
        D=tuple(sp.D / sc.diffusivity for sp in scene.species),
        ell2=sc.ell2,
        length=sc.length,
        dim=scene.geometry.dim,
        variable=scene.numerics.variable,
    )
    q = scheme_degree(scene.time.scheme)
    cell = compat.cell_name(mesh)
    deg = scene.numerics.degree
    layout = Layout(tuple(f for b in level.blocks for f in b.fields(scene)))
    nf = layout.size
    W1 = compat.function_space(mesh, compat.fields_element(cell, deg, nf))
    W = compat.function_space(mesh, compat.fields_element(cell, deg, nf * (q + 1)))
    fixed = _dg0(mesh, smesh.cell_tags, scene.gel.fixed_charge / sc.concentration, 0.0)
    D_field = _dg0(mesh, smesh.cell_tags, 1.0, bath_mixing)
    parts = {b.name: b.setup(scene, mesh, sc) for b in level.blocks}
    return Problem(
        scene,
        level,
        smesh,
        sc,
        data,
        layout,
        W1,
        W,
        fem.Function(W),
        fem.Function(W1),
        fixed,
        D_field,
        q,
        closed,
        parts,
    )


def _var(c: float, variable: str) -> float:
    return math.log(c) if variable == "log" else c


def dirichlet(prob: Problem, space: fem.FunctionSpace, copies: int) -> list:
    """Every block's Dirichlet conditions, for every temporal copy."""
    return [bc for b in prob.level.blocks for bc in b.dirichlet(prob, space, copies)]


def set_bath(prob: Problem, salt: float) -> None:
    for b in prob.level.blocks:
        b.set_bath(prob, salt)


def gel_mask(prob: Problem, space: fem.FunctionSpace) -> np.ndarray:
    """Dofs (nodes) inside the closed gel box."""
    x = compat.dof_coordinates(space)
    half = np.array(prob.scene.geometry.gel) / 2
    tol = 1e-9 * half.min()
    return np.all(np.abs(x[:, : len(half)]) <= half + tol, axis=1)


def donnan_guess(prob: Problem, salt: float, stretch: float = 1.0) -> None:
    """Piecewise start state into w1, written by every block: on a charged level the Donnan
    state (of the fixed charge diluted by a homogeneous ``stretch`` of the gel on a
    deforming level), otherwise the bath's concentrations everywhere."""
    cb = bath_concentrations(prob.scene.species, salt)
    inside = gel_mask(prob, prob.W1)
    if any(b.sets_potential for b in prob.level.blocks):
        st = donnan_state(
            prob.data.z,
            cb,
            prob.scene.gel.fixed_charge / stretch ** max(prob.nd, 0),
            temperature=prob.scene.physics.temperature,
        )
        start = Start(inside, cb, st.c_gel, st.y, stretch)
    else:
        start = Start(inside, cb, cb, 0.0, stretch)
    for b in prob.level.blocks:
        b.initial(prob, start)
    prob.w1.x.scatter_forward()


def steady_residual(prob: Problem) -> ufl.Form:
    m = prob.measures()
    U = prob.split(prob.w1)
    V = prob.layout.split(compat.components(ufl.TestFunction(prob.W1)))
    return m.scale * sum(b.steady(prob, U, V, m) for b in prob.level.blocks)


def slab_residual(prob: Problem, dt_const: fem.Constant, sources: Callable | None = None) -> ufl.Form:
    m = prob.measures()
    q = prob.q
    Us = [prob.split(prob.w, j) for j in range(q + 1)]
    Vt = compat.components(ufl.TestFunction(prob.W))
    Vs = [prob.layout.split(Vt[j * prob.nf : (j + 1) * prob.nf]) for j in range(q + 1)]
    old = prob.split(prob.w1)
    sl = slab(q)
    return m.scale * sum(b.slab(prob, Us, Vs, old, sl, dt_const, m, sources) for b in prob.level.blocks)


def block_preconditioner(prob: Problem, space, w, copies: int, sl: Slab | None = None, dt=None) -> dict:
    """Keywords of NewtonSolver for ``numerics.solver = "iterative"``: the field splits of
    ``space`` (``fieldsplit.split_components``, by field name) and the forms approximating the
    potential's Schur complement (``npp_schur``); empty with "lu" or without a potential."""
    splits = fieldsplit.split_components(prob.layout, copies)
    if prob.scene.numerics.solver != "iterative" or splits is None:
        return {}
    nf = prob.nf

    def by_copy(u):
        return [prob.layout.split([u[j * nf + k] for k in range(nf)]) for j in range(copies)]

    Us = [prob.split(w, j) for j in range(copies)]
    trial, test = by_copy(ufl.TrialFunction(space)), by_copy(ufl.TestFunction(space))
    weights = None if sl is None else sl.weights
    schur = npp_schur.potential_schur_forms(prob, Us, trial, test, prob.measures(), weights, dt)
    return {"splits": splits, "schur": schur}


def equilibrium_solver(prob: Problem) -> NewtonSolver:
    n = prob.scene.numerics
    return NewtonSolver(
        steady_residual(prob),
        prob.w1,
        dirichlet(prob, prob.W1, 1),
        "lu" if n.solver == "kronecker" else n.solver,  # one copy: no time structure
        n.newton_rtol,
        n.newton_atol,
        max(n.newton_max_it, 50),
        dict(n.petsc),
        stol=n.newton_stol,
        **block_preconditioner(prob, prob.W1, prob.w1, 1),
    )


def slab_solver(prob: Problem, dt_const: fem.Constant, sources: Callable | None = None) -> NewtonSolver:
    n = prob.scene.numerics
    kron = kronecker_pc(prob) if n.solver == "kronecker" else {}
    blr = n.solver == "kronecker" and prob.scene.model == "chemo-electric"
    return NewtonSolver(
        slab_residual(prob, dt_const, sources),
        prob.w,
        dirichlet(prob, prob.W, prob.q + 1),
        n.solver,
        n.newton_rtol,
        n.newton_atol,
        n.newton_max_it,
        {**(slab_kronecker.BLR_OPTIONS if blr else {}), **dict(n.petsc)},
        stol=n.newton_stol,
        **block_preconditioner(prob, prob.W, prob.w, prob.q + 1, slab(prob.q), dt_const),
        **kron,
    )


def kronecker_pc(prob: Problem) -> dict:
    """NewtonSolver keywords for numerics.solver = "kronecker": the dG(1) slab's python PC
    (``slab_kronecker``) over the index sets of the two temporal copies."""
    nf = prob.nf
    sets = fieldsplit.field_index_sets(prob.W, {"0": range(nf), "1": range(nf, 2 * nf)})
    package = prob.scene.numerics.factor_package
    return {"python_pc": slab_kronecker.KroneckerPC([s for _, s in sets], nf, slab(prob.q), package)}


def spread_start(prob: Problem) -> None:
    """Every temporal copy of the slab unknown := slab-start state (Newton's first guess)."""
    start = prob.w1.x.array.reshape(-1, prob.nf)
    arr = prob.w.x.array.reshape(-1, prob.nf * (prob.q + 1))
    for j in range(prob.q + 1):
        arr[:, j * prob.nf : (j + 1) * prob.nf] = start
    prob.w.x.scatter_forward()


def predict(prob: Problem, sl, last: np.ndarray, ratio: float) -> None:
    """Every temporal copy of the slab unknown := the last slab's polynomial (``last``: its
    copies, ghosts included) continued to this slab's nodes; ``ratio`` = this length / last."""
    E = extrapolation(sl, ratio)
    nf, n = prob.nf, prob.q + 1
    old = last.reshape(-1, nf * n)
    arr = prob.w.x.array.reshape(-1, nf * n)
    for j in range(n):
        arr[:, j * nf : (j + 1) * nf] = sum(E[j, i] * old[:, i * nf : (i + 1) * nf] for i in range(n))
    prob.w.x.scatter_forward()


def take_end(prob: Problem) -> None:
    arr = prob.w.x.array.reshape(-1, prob.nf * (prob.q + 1))
    prob.w1.x.array.reshape(-1, prob.nf)[:] = arr[:, prob.q * prob.nf : (prob.q + 1) * prob.nf]
    prob.w1.x.scatter_forward()


def min_concentration(prob: Problem, arr: np.ndarray | None = None) -> float:
    arr = prob.w1.x.array.reshape(-1, prob.nf) if arr is None else arr
    n_own = prob.W1.dofmap.index_map.size_local
    vals = arr[:n_own][:, prob.species_columns]
    c = np.exp(vals) if prob.data.variable == "log" else vals
    local = float(c.min()) if c.size else np.inf
    return prob.smesh.mesh.comm.allreduce(local, op=MPI.MIN) * prob.scales.concentration


def replace_bath(prob: Problem, salt_old: float, salt_new: float) -> None:
    """t = 0: the bath is exchanged, its ion concentrations scale by salt_new/salt_old."""
    ratio = salt_new / salt_old
    outside = ~gel_mask(prob, prob.W1)
    arr = prob.w1.x.array.reshape(-1, prob.nf)
    for a in prob.species_columns:
        if prob.data.variable == "log":
            arr[outside, a] += math.log(ratio)
        else:
            arr[outside, a] *= ratio
    prob.w1.x.scatter_forward()


def slab_jump(prob: Problem, sl: Slab) -> float:
    """max |U(t_{n-1}^+) - U(t_{n-1}^-)| over owned nodes and species: the jump that dG(q)
    penalises at the slab start, a local error indicator of order dt^(q+1)."""
    nf, q = prob.nf, prob.q
    n_own = prob.W1.dofmap.index_map.size_local
    arr = prob.w.x.array.reshape(-1, nf * (q + 1))[:n_own]
    cols = np.array(prob.species_columns)
    start = sum(sl.start_values[j] * arr[:, j * nf + cols] for j in range(q + 1))
    old = prob.w1.x.array.reshape(-1, nf)[:n_own][:, cols]
    local = float(np.abs(start - old).max()) if n_own else 0.0
    comm = prob.smesh.mesh.comm
    out = comm.allreduce(local, op=MPI.MAX)
    if "m" in prob.layout:  # Darcy solvent: the swelling has its own pace (as porous-media:
        # the displacement's jump relative to its largest value, at least the displacement of
        # the statistical swelling: early on, the displacement is only the surface's)
        dc = np.arange(prob.layout.offset("d"), prob.layout.offset("d") + prob.nd)
        d_start = sum(sl.start_values[j] * arr[:, j * nf + dc] for j in range(q + 1))
        d_old = prob.w1.x.array.reshape(-1, nf)[:n_own][:, dc]
        jd = comm.allreduce(float(np.abs(d_start - d_old).max()) if n_own else 0.0, op=MPI.MAX)
        size = comm.allreduce(float(np.abs(d_old).max()) if n_own else 0.0, op=MPI.MAX)
        size = max(size, prob.parts["solvent"].displacement_scale)
        out = max(out, jd / max(size, jd, 1e-12))
    return out


def march(
    prob: Problem,
    t_end: float,
    dt0: float,
    dt_max: float,
    tol: float,
    max_slabs: int,
    sources_factory: Callable | None = None,
    fixed_dt: bool = False,
    reuse: bool = True,
    solver: tuple | None = None,
    start: tuple[float, float, int] | None = None,
    fresh_every: int = 0,
) -> Iterator[SlabResult]:
    """Generator of accepted slabs from the state in w1 at t = 0 to t_end (s).

    Slab length control: the jump at the slab start (max norm of the species variables) is
    an O(dt^(q+1)) local error indicator; the ideal next length dt (tol/jump)^(1/(q+1)) is
    rounded down to dt0 * f^k (f = ``time.dt_ratio``, default 2; the length grows at most
    f-fold per slab), so that runs of equal slabs reuse the LU factorisation of the
    slab Jacobian (modified Newton). The retries (a fresh Jacobian, full Newton, half the
    length on a jump above 4 tol, a quarter on a failure of full Newton, SolverFailure below
    1e-9 of the first length) are ``slab_retry.solve_slab``'s. Newton's first guess
    (``numerics.predictor``, default on) is the last slab's polynomial continued (measured:
    15-17 % fewer Newton iterations on the 2D Darcy swelling gel); a retry starts from the
    slab-start state. ``solver``: a kept ``(NewtonSolver, dt_const, t_const)`` of this problem
    (``slab_solver_kept``) instead of a fresh one (then not destroyed).

    ``start = (t, dt, n)`` continues a checkpointed run (time, next slab length, slabs done);
    ``fresh_every = k`` takes a fresh Jacobian and no predictor after every k-th slab, where
    checkpoints are written, so that a resumed run repeats the uninterrupted one exactly."""
    sc = prob.scales
    sl = slab(prob.q)
    own = solver is None
    if own:
        solver, dt_const, t_const = slab_solver_kept(prob, sources_factory)
    else:
        solver, dt_const, t_const = solver
    dt_const.value = dt0 / sc.time
    solver.reuse = reuse
    t, dt, n = start if start is not None else (0.0, dt0, 0)
    jacobian_dt = None
    factor = prob.scene.time.dt_ratio
    predictor = prob.scene.numerics.predictor
    last = None  # (all copies, length) of the last accepted slab, for the predictor
    guess = None  # what the predictor continues for this slab (None: the slab-start state)

    def start_slab(step: float, first: bool) -> None:
        dt_const.value = step / sc.time
        t_const.value = t / sc.time
        if first and guess is not None:
            predict(prob, sl, guess[0], step / guess[1])
        else:  # a retry, the first slab, a checkpoint's slab (exact resumes)
            spread_start(prob)

    rules = Rules.of(tol, dt0, reuse, fixed_dt)

    def jump() -> float:
        return slab_jump(prob, sl)

    try:
        while t < t_end * (1 - 1e-12) and n < max_slabs:
            checkpointed = fresh_every and n % fresh_every == 0
            if checkpointed:
                jacobian_dt = None  # a checkpoint was written here: fresh Jacobian
            guess = last if predictor and not checkpointed else None
            step = min(dt, t_end - t)
            done = solve_slab(solver, t, step, jacobian_dt, start_slab, jump, rules)
            step, jacobian_dt = done.step, done.jacobian_dt
            if predictor:
                last = (prob.w.x.array.copy(), step)
            take_end(prob)
            t += step
            n += 1
            if not fixed_dt:
                dt = next_length(step, done.jump, tol, prob.q + 1, dt0, dt_max, factor)
            yield SlabResult.accepted(t, done, min_concentration(prob), n, dt)
    finally:
        if own:
            solver.destroy()


def slab_solver_kept(prob: Problem, sources_factory: Callable | None = None) -> tuple:
    """(slab NewtonSolver, dt Constant, t Constant): what ``march`` needs, to keep and reuse."""
    mesh = prob.smesh.mesh
    dt_const = fem.Constant(mesh, PETSc.ScalarType(1.0))
    t_const = fem.Constant(mesh, PETSc.ScalarType(0.0))
    sources = sources_factory(t_const, dt_const) if sources_factory else None
    return slab_solver(prob, dt_const, sources), dt_const, t_const
