"""Newton's method through PETSc SNES for a dolfinx residual form.

Options are a merged dict under a prefix: defaults first, the scene's [numerics.petsc] second.
Direct LU by MUMPS by default. ``iterative`` with ``splits`` (split name -> components of
the blocked space, ``fieldsplit.split_components``) is FGMRES around a PCFIELDSPLIT
Schur-complement factorisation (``fieldsplit``): every field but the potential eliminated,
the potential's Schur complement preconditioned by AMG on the matrices of ``schur``
(``npp_schur``); rows are scaled by nodal volume so that the Krylov residual weighs the
Debye-layer rows. ``iterative`` without ``splits`` (no potential, or a solver of its own
layout): GMRES with ASM/ILU. With ``split_options`` of its own a level may give one
``schur`` form: its matrix, restricted to the last split and added to the Jacobian's block
there, is that split's Schur preconditioning matrix (the porous medium's fixed stress).
Every solve reports the Krylov iterations of each Newton step.
A failed solve is reported, not raised, so the caller can retry with a smaller step.
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from ... import compat, faults
from . import fieldsplit

_COUNTER = itertools.count()

DEFAULTS_LU = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}
# "kronecker": GMRES around fem.slab_kronecker's PC (one spatial LU per Jacobian). Modified
# Newton converges linearly anyway: 1e-3 gave the same Newton iterations as LU (2D quarter,
# first 50 ms: 81 both; Krylov mean 4.2, against 11.7 at 1e-8)
DEFAULTS_KRONECKER = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "basic",
    "ksp_type": "gmres",
    "ksp_pc_side": "right",
    "ksp_rtol": 1e-3,
    "ksp_gmres_restart": 100,
    "ksp_max_it": 100,
    "pc_type": "python",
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
    krylov: tuple[int, ...] = ()  # Krylov iterations of each Newton step's linear solve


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
        splits: dict | None = None,
        schur: tuple = (),
        split_options: dict | None = None,
        python_pc=None,
        space=None,
        inner_splits: dict | None = None,
        keeps_jacobian: bool = True,
    ):
        self.w = w
        # False: no factorisation to keep (AMG sub-solves only): full Newton on a new
        # Jacobian (``stepping.slab_retry``)
        self.keeps_jacobian = keeps_jacobian
        self.bcs = list(bcs)
        du = ufl.TrialFunction(w.function_space)
        self.F = compat.form(residual, jit)
        self.J = compat.form(ufl.derivative(residual, w, du), jit)
        self.A = fem.petsc.create_matrix(self.J)
        self.b = fem.petsc.create_vector(self.F)
        self.x = compat.petsc_vec(w)  # the forms' state: each callback's point is copied in
        # SNES iterates on a vector of its own: a line search's trial points (bt, l2) must not
        # overwrite its iterate (with w's own vector they did, and every trial moved from the
        # last one's point instead of the iterate's)
        self._iterate = self.x.duplicate()
        self._bc_gap = self.b.duplicate()
        self.prefix = f"gelfem_{next(_COUNTER)}_"
        # its options leave PETSc's database (512 entries at most on Debian 12) when it is
        # destroyed, or else when it is collected (a run that stopped on an error)
        self._forget = weakref.finalize(self, _forget_prefix, self.prefix)
        self._forget.atexit = False
        split = solver == "iterative" and bool(splits)
        opts = _options(solver, splits if split else None, split_options)
        opts.update({"snes_rtol": rtol, "snes_atol": atol, "snes_stol": stol, "snes_max_it": max_it})
        opts.update(options or {})
        ksp = self._snes(w.function_space.mesh.comm, opts, python_pc if solver == "kronecker" else None)
        # read again at set-up (a fieldsplit's sub-solvers, MUMPS's mat_mumps_* at the first
        # factorisation): kept under this solver's own prefix until destroy()
        self._options = list(opts)
        self._split_setup(
            ksp, space or w.function_space, splits if split else None, schur, split_options, inner_splits, jit
        )
        self._krylov: list[int] = []
        self.snes.setMonitor(self._monitor)
        self.linear_solves = 0  # Jacobian assemblies = LU factorisations with "lu"
        self.reuse = False  # True: keep the last Jacobian (and its factorisation)
        self._have_jacobian = False

    def _split_setup(self, ksp, space, splits, schur, split_options, inner_splits, jit) -> None:
        """The field split's index sets (``space``: a fem.layout.FieldSpace or a blocked
        space), its Schur matrices (the potential's, or a matrix added to the last split's
        block) and the nodal-volume row scaling (the Debye-graded potential's only)."""
        self._sets = fieldsplit.set_splits(ksp.getPC(), space, splits) if splits else []
        # splits of a split, as index sets of its sub-matrix (set once the outer PC is set up)
        self._inner = (space, splits, inner_splits) if splits and inner_splits else None
        self._inner_sets: list = []
        self._P_forms = [None if a is None else compat.form(a, jit) for a in schur] if splits else []
        self.P = [None if a is None else fem.petsc.create_matrix(a) for a in self._P_forms]
        self._P_sub: list | None = None
        self._Sp = None
        self.row_scale = fieldsplit.row_scale(self.w.function_space) if splits and not split_options else None

    def _snes(self, comm, opts: dict, python_pc=None):
        """SNES (and its KSP) under this solver's prefix with the options ``opts``; options
        PETSc refuses are removed from its database again. Returns the KSP."""
        db = PETSc.Options()
        for k, v in opts.items():
            db[self.prefix + k] = v
        try:
            self.snes = PETSc.SNES().create(comm)
            self.snes.setOptionsPrefix(self.prefix)
            self.snes.setFunction(self._residual, self.b)
            self.snes.setJacobian(self._jacobian, self.A)
            self.snes.setFromOptions()
            ksp = self.snes.getKSP()
            ksp.setFromOptions()
            if python_pc is not None:
                ksp.getPC().setPythonContext(python_pc)
            ksp.getPC().setFromOptions()
        except BaseException:  # options PETSc refused: none left behind in the database
            for k in opts:
                db.delValue(self.prefix + k)
            raise
        return ksp

    def _monitor(self, snes, its, norm):
        if its > 0:  # the linear solve of the Newton step just taken
            self._krylov.append(snes.getKSP().getIterationNumber())

    def _sync(self, x):
        if x.handle != self.x.handle:
            x.copy(self.x)
        compat.ghost_update_forward(self.x)

    def _residual(self, snes, x, b):
        self._sync(x)
        with b.localForm() as loc:
            loc.set(0.0)
        fem.petsc.assemble_vector(b, self.F)
        if self._off_bc():
            # self.x holds x with updated ghosts (x itself may be an SNES work vector whose
            # ghosts are stale: lifting with it is wrong in parallel)
            fem.petsc.apply_lifting(b, [self.J], [self.bcs], [self.x], -1.0)
        compat.ghost_update_reverse_add(b)
        fem.petsc.set_bc(b, self.bcs, self.x, -1.0)
        if self.row_scale is not None:
            b.pointwiseMult(b, self.row_scale)
        if not np.isfinite(b.norm()):
            # outside the domain (J <= 0, overflow): a huge residual makes a backtracking
            # line search shorten the step; plain Newton stops with a clear divergence
            b.set(1e30)

    def _off_bc(self) -> bool:
        """Whether x differs from the Dirichlet values anywhere (collective). The lifting
        b -= J (g - x) is zero where it does not, yet it costs element Jacobians on every cell
        with a constrained dof: with the solvent block that is the whole bath (measured: 49 ms
        per residual against 12 ms for the residual itself, 2D swelling with Darcy flow).
        After the first Newton step x meets g exactly (identity rows), so only that one lifts."""
        if not self.bcs:
            return False
        z = self._bc_gap
        z.set(0.0)
        fem.petsc.set_bc(z, self.bcs, self.x, 1.0)  # z = g - x on the constrained dofs
        return z.norm(PETSc.NormType.NORM_INFINITY) > 0.0

    def _jacobian(self, snes, x, A, P):
        if self.reuse and self._have_jacobian:
            return  # matrix state unchanged: PETSc keeps the factorisation
        self._sync(x)
        self._have_jacobian = True
        A.zeroEntries()
        fem.petsc.assemble_matrix(A, self.J, self.bcs)
        A.assemble()
        if self.row_scale is not None:
            A.diagonalScale(L=self.row_scale)
        if self.P:
            self._assemble_schur()
        if self._inner is not None:  # the outer PC is complete now: set it up, then its splits'
            self._set_inner_splits(A)
        self.linear_solves += 1

    def _set_inner_splits(self, A) -> None:
        """The splits within a split (``inner_splits``): the outer PC set up on ``A``, then
        each named split's PC made a fieldsplit over its index sets (once)."""
        space, splits, inner = self._inner
        self._inner = None
        pc = self.snes.getKSP().getPC()
        if pc.getType() != "fieldsplit":  # [numerics.petsc] chose another PC
            return
        pc.setOperators(A, A)
        pc.setUp()
        subs = dict(zip(splits, pc.getFieldSplitSubKSP()))
        for name, parts in inner.items():
            sub_pc = subs[name].getPC()
            if sub_pc.getType() != "fieldsplit":  # [numerics.petsc] chose another PC there
                continue
            sets = fieldsplit.nested_index_sets(space, splits[name], parts, space.mesh.comm)
            sub_pc.setFieldSplitIS(*sets)
            self._inner_sets += [s for _, s in sets]

    def _assemble_schur(self):
        for P, a in zip(self.P, self._P_forms):
            if P is not None:
                P.zeroEntries()
                # an added term (user path) keeps the Jacobian's identity rows of the bcs
                fem.petsc.assemble_matrix(P, a, self.bcs, diagonal=0.0 if self.row_scale is None else 1.0)
                P.assemble()
        iset = self._sets[-1]
        if self.row_scale is None:
            self._add_to_schur_block(iset)
            return
        if self._P_sub is None:
            self._P_sub = [None if P is None else P.createSubMatrix(iset, iset) for P in self.P]
            sub = self.row_scale.getSubVector(iset)
            self._phi_scale = sub.copy()
            self.row_scale.restoreSubVector(iset, sub)
            self._Sp = fieldsplit.schur_pair(self._P_sub, self._phi_scale, self.A.comm)
            pc = self.snes.getKSP().getPC()
            pc.setFieldSplitSchurPreType(PETSc.PC.SchurPreType.USER, self._Sp)
        else:
            for P, sub in zip(self.P, self._P_sub):
                if P is not None:
                    P.createSubMatrix(iset, iset, submat=sub)
        self._Sp.assemble()  # a new state: the Schur block's PC is set up again

    def _add_to_schur_block(self, iset) -> None:
        """The last split's Schur matrix: the Jacobian's block plus the one ``schur`` form's
        (e.g. the porous medium's fixed stress), same sparsity (one blocked space)."""
        if len(self.P) != 1:
            raise ValueError("a Schur matrix added to the Jacobian's block takes one schur form")
        if self._P_sub is None:
            self._P_sub = [self.A.createSubMatrix(iset, iset), self.P[0].createSubMatrix(iset, iset)]
            pc = self.snes.getKSP().getPC()
            pc.setFieldSplitSchurPreType(PETSc.PC.SchurPreType.USER, self._P_sub[0])
        else:
            self.A.createSubMatrix(iset, iset, submat=self._P_sub[0])
            self.P[0].createSubMatrix(iset, iset, submat=self._P_sub[1])
        self._P_sub[0].axpy(1.0, self._P_sub[1], PETSc.Mat.Structure.SAME_NONZERO_PATTERN)

    def refresh(self) -> None:
        self._have_jacobian = False

    def solve(self) -> NewtonResult:
        before = self.linear_solves
        self._krylov = []
        if faults.newton():  # a divergence injected by the test switch (gelfem.faults)
            return NewtonResult(False, 0, -100, 1, ())
        self.x.copy(self._iterate)
        try:
            self.snes.solve(None, self._iterate)
        except PETSc.Error:
            self._take_iterate()
            its = self.snes.getIterationNumber()
            return NewtonResult(False, its, -100, self.linear_solves - before, self.krylov)
        self._take_iterate()
        reason = self.snes.getConvergedReason()
        its = self.snes.getIterationNumber()
        return NewtonResult(reason > 0, its, reason, self.linear_solves - before, self.krylov)

    def _take_iterate(self) -> None:
        """w := SNES's iterate (the last callback may have been at a line search's trial)."""
        self._iterate.copy(self.x)
        compat.ghost_update_forward(self.x)

    @property
    def krylov(self) -> tuple[int, ...]:
        """Krylov iterations per Newton step of the last solve; empty with a direct solver
        (preonly + LU: no Krylov iterations)."""
        direct = self.snes.getKSP().getType() == PETSc.KSP.Type.PREONLY
        return () if direct else tuple(self._krylov)

    def destroy(self) -> None:
        self.snes.destroy()
        self.A.destroy()
        self.b.destroy()
        self._iterate.destroy()
        self._bc_gap.destroy()
        scale = getattr(self, "_phi_scale", None)
        for obj in [
            self.row_scale,
            *self._sets,
            *self._inner_sets,
            *self.P,
            *(self._P_sub or []),
            self._Sp,
            scale,
        ]:
            if obj is not None:
                obj.destroy()
        self.forget_options()

    def forget_options(self) -> None:
        """Take this solver's entries out of PETSc's options database (bounded in size)."""
        self._forget()


def _forget_prefix(prefix: str) -> None:
    """Every entry of PETSc's options database under ``prefix``."""
    db = PETSc.Options()
    for k in [k for k in db.getAll() if k.startswith(prefix)]:
        db.delValue(k)


def _options(solver: str, splits: dict | None, split_options: dict | None) -> dict:
    """The solver's default PETSc options (without prefix): LU, Kronecker, a field split's
    (its own ``split_options`` or ``fieldsplit.options``) or GMRES + ASM/ILU."""
    if splits:
        return dict(split_options) if split_options else fieldsplit.options(splits)
    return dict({"lu": DEFAULTS_LU, "kronecker": DEFAULTS_KRONECKER}.get(solver, DEFAULTS_ITERATIVE))


def krylov_summary(krylov) -> dict:
    """Summary values: Krylov iterations per Newton step (mean, max) of a run; None for both
    with a direct solver (no Krylov iterations)."""
    if not len(krylov):
        return {"linear_iterations_mean": None, "linear_iterations_max": None}
    return {"linear_iterations_mean": float(np.mean(krylov)), "linear_iterations_max": int(max(krylov))}
