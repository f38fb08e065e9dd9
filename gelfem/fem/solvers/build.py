"""The Newton solvers of a problem: the equilibrium (one copy) and the dG(q) slab, with the
preconditioner the level names for ``numerics.solver = "iterative"`` (``PRECONDITIONERS``)
or the Kronecker PC of the slab for ``"kronecker"``."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import ufl
from dolfinx import fem
from petsc4py import PETSc

from .. import problem as pr
from ..stepping.dg_time import slab
from . import fieldsplit, kronecker, schur
from .newton import NewtonSolver

if TYPE_CHECKING:
    from ..problem import Problem


def potential_schur(prob: Problem, space, w, copies: int, sl=None, dt=None) -> dict:
    """The Debye-resolved levels: every field but the potential eliminated (MUMPS), the
    potential's Schur complement by AMG on the screened-Poisson and conductivity forms
    (``schur``)."""
    splits = fieldsplit.split_components(prob.layout, copies)
    if splits is None:
        return {}
    Us = [prob.split(w, j) for j in range(copies)]
    S = prob.space_of(w)
    trial, test = ufl.TrialFunction(space), ufl.TestFunction(space)
    trials = [S.split(trial, j) for j in range(copies)]
    tests = [S.split(test, j) for j in range(copies)]
    weights = None if sl is None else sl.weights
    forms = schur.potential_schur_forms(prob, Us, trials, tests, prob.measures(), weights, dt)
    return {"splits": splits, "schur": forms}


def multiplier(prob: Problem, space, w, copies: int, sl=None, dt=None) -> dict:
    """The electroneutral level: the potential (a diagonal multiplier block, with a bath on
    the mesh the bath's side too) eliminated exactly, the ions' Schur complement by AMG."""
    splits = fieldsplit.multiplier_split(prob.layout, copies)
    if splits is None:
        return {}
    bath = "phi_bath" in prob.layout
    return {"splits": splits, "split_options": fieldsplit.multiplier_options(bath)}


def porous(prob: Problem, space, w, copies: int, sl=None, dt=None) -> dict:
    """The porous medium: the displacement by AMG, the chemistry's Schur complement by the
    fixed-stress matrix (``fixed_stress``) split again as the electroneutral level."""
    if sl is None:  # the equilibrium: no time derivative, no fixed stress to add
        return {}
    S = prob.space_of(w)
    Us = [S.split(w, j) for j in range(copies)]
    Vs = [S.split(ufl.TestFunction(space), j) for j in range(copies)]
    du = ufl.TrialFunction(space)
    m = prob.measures()
    nested = not prob.layout.blocked  # a mixed space: the chemistry's split by index sets
    return {
        "splits": fieldsplit.porous_split(prob.layout, copies),
        "split_options": fieldsplit.porous_options(prob.layout, copies, nested),
        "schur": (m.scale * fixed_stress(prob, Us, Vs, sl, m.dxl, du, w),),
        # no factors to keep: full Newton on a new Jacobian (stepping.slab_retry)
        "keeps_jacobian": False,
        **({"inner_splits": {"chemistry": fieldsplit.porous_inner(prob.layout, copies)}} if nested else {}),
    }


PRECONDITIONERS: dict[str, Callable] = {
    "potential": potential_schur,
    "multiplier": multiplier,
    "porous": porous,
}


def fixed_stress(prob: Problem, Us, Vs, sl, dxl, du, w):
    """Bilinear form added to the chemistry's block of the slab Jacobian to make the
    fixed-stress Schur matrix: at fixed total stress the volume follows the pore pressure,
    delta J = delta p~ / M, so the solvent's amount J changes by delta p~ / M and each ion's
    J c_a by c_a delta p~ / M, in the dG time derivative."""
    from ..blocks.solvent import constrained_modulus
    from ..forms.npp import slab_mass

    beta = 1.0 / constrained_modulus(prob)
    network = prob.level.block("mechanics")
    names = prob.transport_fields
    volume, ions = [], []
    for U in Us:
        cs = prob.concentrations(U)
        dJ = beta * ufl.derivative(U["m"] + network.pressure(prob, U), w, du)
        volume.append(dJ)
        ions.append([c * dJ for c in cs])
    r = 0
    for i in range(sl.q + 1):
        r += slab_mass(i, volume, 0, sl) * Vs[i]["m"] * dxl
        for a, n in enumerate(names):
            r += slab_mass(i, [x[a] for x in ions], 0, sl) * Vs[i][n] * dxl
    return r


def block_preconditioner(prob: Problem, space, w, copies: int, sl=None, dt=None) -> dict:
    """Keywords of NewtonSolver for ``numerics.solver = "iterative"`` (empty otherwise)."""
    name = prob.level.preconditioner
    if prob.scene.numerics.solver != "iterative" or name is None:
        return {}
    kw = PRECONDITIONERS[name](prob, space, w, copies, sl, dt)
    return {**kw, "space": prob.space_of(w)} if kw else kw


def equilibrium_solver(prob: Problem) -> NewtonSolver:
    n = prob.scene.numerics
    return NewtonSolver(
        pr.steady_residual(prob),
        prob.w1,
        pr.dirichlet(prob, prob.one, 1),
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
    blr = n.solver == "kronecker" and prob.level.kronecker_low_rank
    return NewtonSolver(
        pr.slab_residual(prob, dt_const, sources),
        prob.w,
        pr.dirichlet(prob, prob.slabs, prob.q + 1),
        n.solver,
        n.newton_rtol,
        n.newton_atol,
        n.newton_max_it,
        {**(kronecker.BLR_OPTIONS if blr else {}), **dict(n.petsc)},
        stol=n.newton_stol,
        **block_preconditioner(prob, prob.W, prob.w, prob.q + 1, slab(prob.q), dt_const),
        **kron,
    )


def kronecker_pc(prob: Problem) -> dict:
    """NewtonSolver keywords for numerics.solver = "kronecker": the dG(1) slab's python PC
    (``kronecker``) over the index sets of the two temporal copies."""
    nf = prob.nf
    sets = fieldsplit.field_index_sets(prob.slabs, {"0": range(nf), "1": range(nf, 2 * nf)})
    package = prob.scene.numerics.factor_package
    return {"python_pc": kronecker.KroneckerPC([s for _, s in sets], nf, slab(prob.q), package)}


def slab_solver_kept(prob: Problem, sources_factory: Callable | None = None) -> tuple:
    """(slab NewtonSolver, dt Constant, t Constant): what ``march`` needs, to keep and reuse."""
    mesh = prob.smesh.mesh
    dt_const = fem.Constant(mesh, PETSc.ScalarType(1.0))
    t_const = fem.Constant(mesh, PETSc.ScalarType(0.0))
    sources = sources_factory(t_const, dt_const) if sources_factory else None
    return slab_solver(prob, dt_const, sources), dt_const, t_const
