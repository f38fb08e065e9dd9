"""Newton's method through PETSc SNES for a dolfinx residual form.

Options are a merged dict under a prefix: defaults first, the scene's [numerics.petsc] second.
Direct LU by MUMPS by default; ``iterative`` uses GMRES with an additive-Schwarz/ILU
preconditioner for meshes too large to factorise. A failed solve is reported, not raised,
so the caller can retry with a smaller step.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from .. import compat

_COUNTER = itertools.count()

DEFAULTS_LU = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}
DEFAULTS_ITERATIVE = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "ksp_type": "gmres",
    "ksp_rtol": 1e-10,
    "ksp_gmres_restart": 200,
    "pc_type": "asm",
    "sub_pc_type": "ilu",
    "sub_pc_factor_levels": 2,
    "ksp_max_it": 2000,
}


@dataclass
class NewtonResult:
    converged: bool
    iterations: int
    reason: int
    linear_solves: int


class NewtonSolver:
    """SNES Newton for ``residual(w) = 0``. With ``reuse = True`` the last Jacobian and its LU
    factorisation are kept across iterations and solves (modified Newton); ``refresh()`` asks
    for a new one at the next iteration."""

    def __init__(
        self,
        residual,
        w,
        bcs,
        solver: str = "lu",
        rtol: float = 1e-10,
        atol: float = 1e-11,
        max_it: int = 25,
        options: dict | None = None,
        jit: dict | None = None,
        stol: float = 1e-9,
    ):
        self.w = w
        self.bcs = list(bcs)
        du = ufl.TrialFunction(w.function_space)
        self.F = compat.form(residual, jit)
        self.J = compat.form(ufl.derivative(residual, w, du), jit)
        self.A = fem.petsc.create_matrix(self.J)
        self.b = fem.petsc.create_vector(self.F)
        self.x = compat.petsc_vec(w)
        comm = w.function_space.mesh.comm
        self.prefix = f"gelfem_{next(_COUNTER)}_"
        opts = dict(DEFAULTS_LU if solver == "lu" else DEFAULTS_ITERATIVE)
        opts.update({"snes_rtol": rtol, "snes_atol": atol, "snes_stol": stol, "snes_max_it": max_it})
        opts.update(options or {})
        db = PETSc.Options()
        for k, v in opts.items():
            db[self.prefix + k] = v
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(self.prefix)
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A)
        self.snes.setFromOptions()
        self.snes.getKSP().setFromOptions()
        self.snes.getKSP().getPC().setFromOptions()
        for k in opts:
            del db[self.prefix + k]
        self.linear_solves = 0  # Jacobian assemblies = LU factorisations with "lu"
        self.reuse = False  # True: keep the last Jacobian (and its factorisation)
        self._have_jacobian = False

    def _sync(self, x):
        if x.handle != self.x.handle:
            x.copy(self.x)
        compat.ghost_update_forward(self.x)

    def _residual(self, snes, x, b):
        self._sync(x)
        with b.localForm() as loc:
            loc.set(0.0)
        fem.petsc.assemble_vector(b, self.F)
        # self.x holds x with updated ghosts (x itself may be an SNES work vector whose
        # ghosts are stale: lifting with it is wrong in parallel)
        fem.petsc.apply_lifting(b, [self.J], [self.bcs], [self.x], -1.0)
        compat.ghost_update_reverse_add(b)
        fem.petsc.set_bc(b, self.bcs, self.x, -1.0)
        if not np.isfinite(b.norm()):
            # outside the domain (J <= 0, overflow): a huge residual makes a backtracking
            # line search shorten the step; plain Newton stops with a clear divergence
            b.set(1e30)

    def _jacobian(self, snes, x, A, P):
        if self.reuse and self._have_jacobian:
            return  # matrix state unchanged: PETSc keeps the factorisation
        self._sync(x)
        self._have_jacobian = True
        A.zeroEntries()
        fem.petsc.assemble_matrix(A, self.J, self.bcs)
        A.assemble()
        self.linear_solves += 1

    def refresh(self) -> None:
        self._have_jacobian = False

    def solve(self) -> NewtonResult:
        before = self.linear_solves
        try:
            self.snes.solve(None, self.x)
        except PETSc.Error:
            compat.ghost_update_forward(self.x)
            return NewtonResult(False, self.snes.getIterationNumber(), -100, self.linear_solves - before)
        compat.ghost_update_forward(self.x)
        reason = self.snes.getConvergedReason()
        return NewtonResult(reason > 0, self.snes.getIterationNumber(), reason, self.linear_solves - before)

    def destroy(self) -> None:
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
