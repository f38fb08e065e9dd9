"""Block (field-split) preconditioning of a slab Jacobian on the blocked Lagrange space.

The mixed unknown is one blocked space whose components are interleaved per node (global dof
= node * bs + component); which component is which field is the layout's business
(``fem.layout``): ``split_components`` asks it by field name. The splits are

    eliminated  every field but the potential: the concentrations, the displacement and any
                further field a block adds (e.g. a solvent pressure), all temporal copies
    potential   "phi", all temporal copies (its Schur complement)

with a full Schur-complement factorisation inside FGMRES (:func:`options`). The gel-only
electroneutral level (no Debye layer; the potential a multiplier of electroneutrality whose
rows are lumped, so its block is diagonal) splits the other way round (:func:`multiplier_split`,
:func:`multiplier_options`): the potential first, eliminated exactly by its diagonal, then
the ions' Schur complement, assembled exactly (``selfp`` is exact for a diagonal block), by
one BoomerAMG cycle; with its bath on the mesh (``bath.transport = "diffusion"``) the bath's
side of the potential joins the potential's split and the ions' complement takes one
plain-aggregation GAMG cycle instead. The porous medium (:func:`porous_split`, :func:`porous_options`)
eliminates its displacement (BoomerAMG) and preconditions the chemistry's Schur complement
by a fixed-stress matrix that the caller assembles (``porous_media.fixed_stress``; bounded
iterations need ``numerics.pressure_stabilisation``, README). A split's PETSc index set is every
owned node's dofs of its components, in node order (block size = number of components).

What was measured on the Debye-graded meshes (cells of aspect ratio ~1e5; 1D and 2D, serial
and 2 ranks) decides the sub-solvers:
* the potential's Schur complement: ``SumOfInverses`` of the screened-Poisson and the
  conductivity Laplacian (``npp_schur``), one BoomerAMG V-cycle each: easy;
* the eliminated block: it is factorised by MUMPS (``ELIMINATED_DIRECT``), because nothing
  cheaper made the outer iteration converge on these meshes:
  - ASM/ILU(2): 250-1000 outer iterations in 1D on 2 ranks;
  - BoomerAMG: no convergence on the nonsymmetric slab blocks (the drift of the early front);
  - block Gauss-Seidel with plain-aggregation GAMG: bounded on the block alone (16-21
    iterations in 2D), but with it the 2D equilibrium's outer FGMRES stalls (README).
  ``ELIMINATED_ASM`` is the alternative for meshes without nm cells (``[numerics.petsc]``
  overrides the options).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from petsc4py import PETSc

POTENTIAL = "phi"


def split_components(layout, copies: int) -> dict[str, list[int]] | None:
    """Split name -> components of a space of ``copies`` temporal copies of ``layout``:
    {"eliminated": [...], "potential": [...]}; None when the layout has no potential (then
    there is no Schur complement to precondition)."""
    if POTENTIAL not in layout:
        return None
    phi = layout.unrolled([POTENTIAL], copies)
    rest = sorted(set(range(layout.size * copies)) - set(phi))
    return {"eliminated": rest, "potential": phi}


MULTIPLIERS = (POTENTIAL, "phi_bath")  # lumped electroneutrality rows: diagonal blocks


def multiplier_split(layout, copies: int) -> dict[str, list[int]] | None:
    """{"potential": [...], "ions": [...]} over ``copies`` temporal copies of ``layout``;
    None unless every field is a multiplier of electroneutrality (the gel's potential and,
    with a bath on the mesh, the bath's side "phi_bath": each row one node's lumped charge,
    so their block together is diagonal) or an ion's electrochemical potential ``mu_``."""
    names = layout.names
    if POTENTIAL not in names or any(n not in MULTIPLIERS and not n.startswith("mu_") for n in names):
        return None
    phi = layout.unrolled([n for n in MULTIPLIERS if n in names], copies)
    return {"potential": phi, "ions": sorted(set(range(layout.size * copies)) - set(phi))}


def multiplier_options(bath: bool = False) -> dict:
    """PETSc options (without prefix) of the electroneutral level's block preconditioner:
    GMRES around a full Schur factorisation, the potential's (diagonal) block by Jacobi
    (exact), the ions' Schur complement A11 - A10 diag(A00)^-1 A01 (exact here) by BoomerAMG.
    ``bath``: a bath on the mesh ("phi_bath"): there the ions' complement is singular in the
    charge mode wherever the bath's mass is (electroneutrality leaves mass to the salt only),
    and BoomerAMG does not converge on it (measured: no convergence in 1000 FGMRES iterations
    on the 2D quarter's first 1-ms slab); FGMRES around one cycle of plain-aggregation GAMG with
    GMRES(3) smoothers (ILU per rank with overlap 1) converges in 8-11 (the porous medium's
    inner solver, ``porous_options``)."""
    if not bath:
        return {
            **_outer_schur("gmres"),
            "pc_fieldsplit_schur_precondition": "selfp",
            "fieldsplit_potential_ksp_type": "preonly",
            "fieldsplit_potential_pc_type": "jacobi",
            "fieldsplit_ions_ksp_type": "preonly",
            "fieldsplit_ions_pc_type": "hypre",
            "fieldsplit_ions_pc_hypre_type": "boomeramg",
        }
    return {
        **_outer_schur("fgmres"),  # the GMRES smoothers make the preconditioner nonlinear
        "pc_fieldsplit_schur_precondition": "selfp",
        "fieldsplit_potential_ksp_type": "preonly",
        "fieldsplit_potential_pc_type": "jacobi",
        **_aggregation_amg("fieldsplit_ions_"),
    }


def _aggregation_amg(prefix: str) -> dict:
    """One cycle of plain-aggregation GAMG with GMRES(3) smoothers (ILU on each rank's rows
    and one layer of its neighbours': additive Schwarz with overlap 1) as the split
    ``prefix``'s solver: for the nonsymmetric dG(q) slab blocks, singular in a mode that has
    no mass, where BoomerAMG fails. Without the overlap (block Jacobi) the Krylov count grew
    with the ranks: 10.3 / 13.8 / 15.2 on 1 / 2 / 4 ranks (3D stagnant rung, 64k slab
    unknowns), against 10.3 / 9.8 / 11.6 with it (demos/performance.md)."""
    return {
        f"{prefix}ksp_type": "preonly",
        f"{prefix}pc_type": "gamg",
        f"{prefix}pc_gamg_agg_nsmooths": 0,
        f"{prefix}pc_gamg_threshold": 0.05,
        f"{prefix}mg_levels_ksp_type": "gmres",
        f"{prefix}mg_levels_ksp_max_it": 3,
        f"{prefix}mg_levels_pc_type": "asm",  # ILU on each rank's rows and their neighbours'
        f"{prefix}mg_levels_pc_asm_overlap": 1,
        f"{prefix}mg_levels_sub_pc_type": "ilu",
    }


def _outer_schur(ksp_type: str) -> dict:
    """Newton (full steps) around a Krylov solve of one full Schur factorisation of two splits."""
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": "basic",
        "ksp_type": ksp_type,
        "ksp_rtol": 1e-10,
        "ksp_gmres_restart": 200,
        "ksp_max_it": 1000,
        "pc_type": "fieldsplit",
        "pc_fieldsplit_type": "schur",
        "pc_fieldsplit_schur_fact_type": "full",
    }


def component_dofs(space, k: int) -> np.ndarray:
    """Owned global dofs of unrolled component ``k`` (copy j, field component c: k = j *
    size + offset + c) of a ``fem.layout.FieldSpace`` or of a blocked dolfinx space."""
    if hasattr(space, "component_dofs"):
        return space.component_dofs(k)
    imap = space.dofmap.index_map
    bs = space.dofmap.index_map_bs
    return np.arange(imap.size_local, dtype=PETSc.IntType) * bs + imap.local_range[0] * bs + k


def split_dofs(space, comps: Sequence[int]) -> tuple[np.ndarray, int]:
    """(owned global dofs, block size) of the components ``comps``, sorted (PETSc's
    fieldsplit needs sorted index sets): on a blocked space they interleave per node (block
    size = their number), on a mixed one each field's dofs lie where the dofmap put them."""
    cols = [component_dofs(space, k) for k in sorted(comps)]
    if len({len(c) for c in cols}) == 1:
        idx = np.column_stack(cols).ravel()
        if np.all(np.diff(idx) > 0):
            return idx, len(cols)
    idx = np.sort(np.concatenate(cols))
    return idx, _node_blocks(space, comps, idx)


def _node_blocks(space, comps, idx) -> int:
    """The block size of a sorted split of a mixed space: a vector field's components stay
    together per node (its sub-element is blocked), so a split of one vector field's copies
    has that field's size; 1 otherwise."""
    lay = getattr(space, "layout", None)
    if lay is None:
        return 1
    sizes = {
        f.components
        for f in lay.fields
        if any(lay.offset(f.name) <= k % lay.size < lay.offset(f.name) + f.components for k in comps)
        and f.shape
    }
    bs = sizes.pop() if len(sizes) == 1 else 1
    if bs == 1 or len(idx) % bs:
        return 1
    blocks = idx.reshape(-1, bs)
    return bs if np.all(blocks - blocks[:, :1] == np.arange(bs)) else 1


def field_index_sets(space, splits: Mapping[str, Sequence[int]]) -> list[tuple[str, PETSc.IS]]:
    """(name, IS) per split, in the order given (``split_dofs``)."""
    comm = space.mesh.comm
    sets = []
    for name, comps in splits.items():
        idx, bs = split_dofs(space, comps)
        iset = PETSc.IS().createGeneral(np.asarray(idx, dtype=PETSc.IntType), comm=comm)
        iset.setBlockSize(bs)
        sets.append((name, iset))
    return sets


def nested_index_sets(space, outer: Sequence[int], inner: Mapping[str, Sequence[int]], comm) -> list:
    """(name, IS) of splits ``inner`` (component lists) within the split of the components
    ``outer``, numbered as the outer split's sub-matrix (its rows in IS order, ranks in turn)."""
    idx, _ = split_dofs(space, outer)
    start = comm.exscan(len(idx)) or 0
    sets = []
    for name, comps in inner.items():
        sub, _ = split_dofs(space, comps)
        pos = np.searchsorted(idx, sub) + start
        sets.append((name, PETSc.IS().createGeneral(np.asarray(pos, dtype=PETSc.IntType), comm=comm)))
    return sets


def set_splits(pc: PETSc.PC, space, splits: Mapping[str, Sequence[int]]) -> list[PETSc.IS]:
    """Make ``pc`` a fieldsplit over ``splits``; returns the index sets (the caller destroys
    them with the solver)."""
    pc.setType("fieldsplit")
    sets = field_index_sets(space, splits)
    pc.setFieldSplitIS(*sets)
    return [s for _, s in sets]


def row_scale(space) -> PETSc.Vec:
    """Per dof: (largest nodal mass) / (this node's mass), from the diagonal of the mass
    matrix. Left-multiplying residual and Jacobian by it turns the integrated (weak) rows into
    nodal values of comparable size on graded meshes: unscaled, the Debye-layer rows are 1e-10
    of the bulk's in 2D and the Krylov residual norm would ignore them."""
    import ufl
    from dolfinx import fem

    from ... import compat

    u, v = ufl.TrialFunction(space), ufl.TestFunction(space)
    M = fem.petsc.assemble_matrix(compat.form(ufl.inner(u, v) * ufl.dx(domain=space.mesh)))
    M.assemble()
    d = M.getDiagonal()
    M.destroy()
    d.reciprocal()
    d.scale(1.0 / d.min()[1])
    return d


ELIMINATED_DIRECT = {
    "fieldsplit_eliminated_pc_type": "lu",
    "fieldsplit_eliminated_pc_factor_mat_solver_type": "mumps",
}
ELIMINATED_ASM = {
    "fieldsplit_eliminated_pc_type": "asm",
    "fieldsplit_eliminated_sub_pc_type": "ilu",
    "fieldsplit_eliminated_sub_pc_factor_levels": 2,
}


def options(splits: Mapping[str, Sequence[int]]) -> dict:
    """Default PETSc options (without prefix) of the block-preconditioned Newton solver:
    FGMRES around a full Schur-complement factorisation over ``splits``."""
    opts = {
        "snes_type": "newtonls",
        "snes_linesearch_type": "basic",
        "ksp_type": "fgmres",
        "ksp_rtol": 1e-8,
        "ksp_gmres_restart": 200,
        "ksp_max_it": 1000,
        "pc_type": "fieldsplit",
        "pc_fieldsplit_type": "schur",
        "pc_fieldsplit_schur_fact_type": "full",
    }
    for name in splits:
        opts[f"fieldsplit_{name}_ksp_type"] = "preonly"
    opts.update(ELIMINATED_DIRECT)
    opts["fieldsplit_potential_pc_type"] = "python"
    opts["fieldsplit_potential_pc_python_type"] = f"{__name__}.SumOfInverses"
    # strong-connection threshold for the Debye-layer cells' anisotropy (aspect ratio ~1e5):
    # measured on a 2D quarter (first 3 ms after the bath exchange), FGMRES iterations per
    # Newton step 2-27 at 0.7 against 1-190 at hypre's default 0.25
    for k in (1, 2):
        opts[f"fieldsplit_potential_p{k}_pc_hypre_boomeramg_strong_threshold"] = 0.7
    return opts


class SumOfInverses:
    """PETSc python PC: y = P_1^-1 D^-1 x + P_2^-1 D^-1 x, each inverse one BoomerAMG V-cycle
    (options under the split's prefix + ``p1_``/``p2_``); D: the potential rows' scaling
    (``row_scale``). The P_k are assembled unscaled, symmetric: AMG's Galerkin coarse
    operators of the row-scaled (nonsymmetric, rows 1e10 apart) Laplacians are useless on
    Debye-graded 2D meshes (measured: no reduction of the outer residual in 1000 FGMRES
    iterations, against 2 per Newton step with the P_k factorised). The PC's operator is a
    python Mat (``Pair``) carrying P_1, P_2 and D."""

    def setUp(self, pc):
        pair = pc.getOperators()[1].getPythonContext()
        prefix = pc.getOptionsPrefix()
        if not hasattr(self, "pcs"):
            self.pcs, self.work = [], None
            for k in range(len(pair.mats)):
                sub = PETSc.PC().create(pc.comm)
                sub.setOptionsPrefix(f"{prefix}p{k + 1}_")
                sub.setType("hypre")
                sub.setFromOptions()
                self.pcs.append(sub)
        for sub, mat in zip(self.pcs, pair.mats):
            sub.setOperators(mat, mat)
            sub.setUp()

    def apply(self, pc, x, y):
        pair = pc.getOperators()[1].getPythonContext()
        if self.work is None:
            self.work = (y.duplicate(), y.duplicate())
        xs, tmp = self.work
        xs.pointwiseDivide(x, pair.scale)
        self.pcs[0].apply(xs, y)
        for sub in self.pcs[1:]:
            sub.apply(xs, tmp)
            y.axpy(1.0, tmp)

    def destroy(self, pc):
        for sub in getattr(self, "pcs", []):
            sub.destroy()
        for v in getattr(self, "work", None) or ():
            v.destroy()


class Pair:
    """Context of a python Mat holding the matrices of SumOfInverses and the potential rows'
    scaling (never applied)."""

    def __init__(self, mats, scale):
        self.mats = [m for m in mats if m is not None]
        self.scale = scale


def schur_pair(mats, scale, comm) -> PETSc.Mat:
    pmat = PETSc.Mat().createPython(mats[0].getSizes(), Pair(mats, scale), comm=comm)
    pmat.setUp()
    return pmat


def porous_split(layout, copies: int) -> dict[str, list[int]]:
    """{"displacement": the d components, "chemistry": the potential, ions and solvent} over
    ``copies`` temporal copies of ``layout``."""
    d = layout.unrolled(["d"], copies)
    return {"displacement": d, "chemistry": sorted(set(range(layout.size * copies)) - set(d))}


def porous_inner(layout, copies: int) -> dict[str, list[int]]:
    """The chemistry's own split: {"0": the potential's components, "1": the rest}."""
    chem = porous_split(layout, copies)["chemistry"]
    phi = layout.unrolled([POTENTIAL], copies)
    return {"0": phi, "1": [c for c in chem if c not in phi]}


def porous_options(layout, copies: int, nested: bool = False) -> dict:
    """PETSc options (without prefix) of the porous medium's block preconditioner: FGMRES
    around a full Schur factorisation, the displacement by one BoomerAMG cycle (nodal
    coarsening), the chemistry's Schur complement by the fixed-stress matrix (the caller's
    ``schur`` form), itself split as the electroneutral level: the potential (lumped
    multiplier rows, diagonal) by Jacobi, then the ions' and the solvent's ``selfp``
    complement by one GAMG cycle with plain aggregation and GMRES(3) smoothers (ILU per
    rank with overlap 1).
    BoomerAMG there fails on slabs far shorter than h^2 / (k M), where that block is a
    nonsymmetric (dG) mass matrix singular in the charge mode (measured: 555 iterations
    against GAMG's 22 at bulk 0.5 mm on 1-ms slabs).
    ``nested``: the chemistry's own split is given as index sets (``porous_inner``, a mixed
    space: its fields do not interleave per node) instead of fields of a block."""
    chem = porous_split(layout, copies)["chemistry"]
    inner_split = porous_inner(layout, copies)
    phi = [chem.index(c) for c in inner_split["0"]]
    rest = [chem.index(c) for c in inner_split["1"]]
    chem_pc = "fieldsplit_chemistry_"
    inner = f"{chem_pc}fieldsplit_1_"  # the ions and the solvent
    block = {
        f"{chem_pc}pc_fieldsplit_block_size": len(chem),
        f"{chem_pc}pc_fieldsplit_0_fields": ",".join(map(str, phi)),
        f"{chem_pc}pc_fieldsplit_1_fields": ",".join(map(str, rest)),
    }
    return {
        **_outer_schur("fgmres"),
        "fieldsplit_displacement_ksp_type": "preonly",
        "fieldsplit_displacement_pc_type": "hypre",
        "fieldsplit_displacement_pc_hypre_boomeramg_nodal_coarsen": 6,
        f"{chem_pc}ksp_type": "preonly",
        f"{chem_pc}pc_type": "fieldsplit",
        **({} if nested else block),
        f"{chem_pc}pc_fieldsplit_type": "schur",
        f"{chem_pc}pc_fieldsplit_schur_fact_type": "full",
        f"{chem_pc}pc_fieldsplit_schur_precondition": "selfp",
        f"{chem_pc}fieldsplit_0_ksp_type": "preonly",
        f"{chem_pc}fieldsplit_0_pc_type": "jacobi",
        **_aggregation_amg(inner),
    }
