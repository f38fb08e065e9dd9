"""Checks before any heavy work (``gelfem check`` runs them all; ``run``/``mesh`` the ones
they need): the size of the mesh and of the solver against the memory available, the mesh
file, PETSc's view of the scene's options, the existence of a swelling equilibrium.

Every refusal is a :class:`gelfem.scene.SceneError` naming the keys that drive it. No
dolfinx here; PETSc is imported only inside :func:`check_petsc_options`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from .scene import SceneError, usable_path

BASE_BYTES = 250e6  # interpreter, dolfinx, PETSc, JIT: measured 180 MB for a 1D run
# Measured peak memory per slab unknown with MUMPS LU (dG(1), P1, Debian 12): 2D quarter
# 82k slab dofs 633 MB, 142k 994 MB (6 kB each above the base); 1D ~1 kB. In 3D the LU fill
# grows like N^(4/3) (nested dissection; MUMPS here orders with PORD: Debian's MUMPS has no
# METIS/SCOTCH): 3D eighth cube, Debye-graded (growth 3), 162k slab unknowns: 8.4 GB serial,
# 52 kB each; 329k: killed at 17.6 GB on 2 ranks. 45 kB at 1e5, times (N/1e5)^(1/3).
BYTES_PER_SLAB_DOF = {1: 1.0e3, 2: 6.0e3, 3: 4.5e4}
# The same 3D run on 2 ranks: 5.1 + 7.6 = 12.7 GB together against 8.4 GB serial (MUMPS's
# distributed fronts and their buffers), so 1.5x for any rank count above one (measured at 2).
# 2D on 2 ranks: 6.9 kB per slab unknown together, within the serial figure's rough factor.
LU_RANKS_FACTOR_3D = 1.5
# SuperLU_DIST ([numerics.petsc] pc_factor_mat_solver_type = "superlu_dist") instead of MUMPS,
# 2D paper quarter, 82k slab unknowns, serial: 1.45 GB against 0.63 GB, 3.1x MUMPS's bytes
# above the base (assumed in 3D, not measured there). On 2 ranks 1.85 against 1.05 GB
# together (2.5x above two bases): the estimate, 1.79 GB, is 3 % short there.
SUPERLU_DIST_FACTOR = 3.1
# The gel-only levels (measured, dolfinx 0.5.2, MUMPS, 2D quarter, 1e4 cells, dG(1)):
# electroneutral 61k slab dofs 490 MB, porous-media 122k 1.39 GB: 4 and 9.3 kB per slab
# unknown, growing with the unknowns per node (6 and 12): BYTES_PER_SLAB_DOF scaled by
# (unknowns per node) / 6, the chemo-electric level's count (estimates 6 and 12 kB).
FE_UNKNOWNS_PER_NODE = 6
BYTES_PER_GMSH_CELL = 1.0e3  # Gmsh's own mesh (elements, nodes, physical groups)
BYTES_PER_PARTICLE = 3.0e3  # DE lattice: positions, beams, sparse stiffness for the critical step
SIZE_KEYS = "geometry.interface_size, geometry.bulk_size, geometry.growth, geometry.dim"


@dataclass(frozen=True)
class SizeEstimate:
    cells: int
    nodes: int
    dofs: int  # one copy of every field (FE) or particle unknowns (DE)
    slab_dofs: int  # unknowns of one Newton solve
    bytes: float  # peak memory of the whole run, rough (a factor ~2)
    mesh_bytes: float  # peak memory of `gelfem mesh`
    from_file: bool = False

    def line(self) -> str:
        return (
            f"size: {self.cells:,} cells, {self.nodes:,} nodes, {self.dofs:,} dofs "
            f"({self.slab_dofs:,} per solve); memory ~{_gb(self.bytes)} for a run "
            f"(available {_gb(available_memory())})"
        )


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB" if b >= 1e8 else f"{b / 1e6:.3g} MB"


def available_memory() -> float:
    """MemAvailable of this machine (bytes); every rank of a run shares it. The environment
    variable GELFEM_AVAILABLE_MEMORY (bytes, e.g. 8e9) stands in for it when it is a positive
    number: the tests of this guard set the memory they assume instead of the machine's."""
    given = os.environ.get("GELFEM_AVAILABLE_MEMORY", "")
    try:
        if float(given) > 0:
            return float(given)
    except ValueError:  # unset or not a number: the machine's
        pass
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024.0
    except OSError:  # pragma: no cover - not Linux
        pass
    return math.inf


def _level(scene):
    from . import levels

    return levels.compose(scene)


def finite_element(scene) -> bool:
    return _level(scene).finite_element


def _fields(scene) -> tuple[int, int]:
    """(field components per node, temporal copies per slab) of the scene's level (its
    blocks' fields; a field of a higher degree counts as its nodes' share per P1 node)."""
    from .fem.stepping.dg_time import scheme_degree  # numpy only

    deg = scene.numerics.degree
    nf = sum(
        f.components * ((f.degree or deg) / deg) ** scene.geometry.dim
        for b in _level(scene).blocks
        for f in b.fields(scene)
    )
    return nf, scheme_degree(scene.time.scheme) + 1


def _gel_counts(spec) -> tuple[int, int]:
    """(cells, particles) of the gel part of a gel-in-bath spec: the DE lattice's particles
    are the vertices of the gel's cells."""
    per_axis = [sum(s.cells for s in axis if s.in_gel) for axis in spec.axes]
    return math.prod(per_axis), math.prod(n + 1 for n in per_axis)


# numerics.solver = "kronecker" beyond its spatial LU (the slab matrix, its two spatial
# blocks, GMRES's vectors): measured on the 2D paper quarter (82k slab unknowns), 0.383 GB
# against 0.320 GB for a dG(0) run's spatial LU of the same mesh. In 3D a P1 row couples ~27
# nodes: the 3D paper case's chemo-electro-mechanical slab (324k unknowns) peaked at
# 5.6 + 8.4 = 14.1 GB on 2 ranks, 4 kB per slab unknown above the spatial LU's estimate
KRONECKER_BYTES_PER_SLAB_DOF = {1: 800.0, 2: 800.0, 3: 4.0e3}


def _slab_bytes(dim: int, slab: int, per_node: int, ranks: int = 1) -> float:
    per = BYTES_PER_SLAB_DOF[dim] * max(1.0, per_node / FE_UNKNOWNS_PER_NODE)
    if dim == 3:
        per *= max(1.0, slab / 1e5) ** (1.0 / 3.0)
        if ranks > 1:
            per *= LU_RANKS_FACTOR_3D
    return per * slab


SIMPLICES_PER_NODE = {1: 1, 2: 2, 3: 5}  # of an unstructured Gmsh mesh (cells / nodes)


def _mesh_counts(scene, gel_only: bool, mesh_cells, mesh_nodes) -> tuple:
    """(cells, nodes of the fields' degree, the box's MeshSpec or None) of the scene's mesh:
    the box's blocks, a shape's or a script's estimate, or a mesh file's counts."""
    from .geometry.box import mesh_spec
    from .geometry.build import shape_spec, structured
    from .geometry.gel_only import gel_mesh_spec

    g, k = scene.geometry, scene.numerics.degree
    if mesh_cells is not None:
        return mesh_cells, mesh_nodes * k**g.dim, None
    if not structured(scene):  # a shape or a script: graded simplices
        cells = shape_spec(scene, "gel" if gel_only else "gel+bath").estimated_cells()
        return cells, cells // SIMPLICES_PER_NODE[g.dim] * k**g.dim, None
    spec = gel_mesh_spec(scene) if gel_only else mesh_spec(scene)
    per_axis = [sum(s.cells for s in axis) for axis in spec.axes]
    return spec.cells, math.prod(k * n + 1 for n in per_axis), spec


def estimate(
    scene, mesh_cells: int | None = None, mesh_nodes: int | None = None, ranks: int = 1
) -> SizeEstimate:
    """Cells, nodes, unknowns and memory from the scene, before any mesh exists (the
    structured block counts of ``geometry.box``, or ``geometry.gel_only`` for the levels
    meshing the gel alone), or from a mesh file's counts. None: no mesh (statistical).
    ``ranks``: the run's MPI ranks on this machine (all of them share its memory)."""
    g = scene.geometry
    level = _level(scene)
    lattice = level.lattice  # the discrete elements' particles
    if not level.meshed:
        return None  # no mesh (statistical theory)
    gel_only = level.finite_element and level.domain == "gel"
    cells, nodes, spec = _mesh_counts(scene, gel_only, mesh_cells, mesh_nodes)
    mesh_bytes = BASE_BYTES + BYTES_PER_GMSH_CELL * cells
    if lattice:
        # Gmsh meshes gel and bath; the lattice (reported) has a particle at every gel vertex
        gmsh_cells = cells
        if spec is not None:
            cells, nodes = _gel_counts(spec)
        dofs = nodes * (3 if g.dim == 2 else 6)
        run_bytes = BASE_BYTES + BYTES_PER_PARTICLE * nodes + BYTES_PER_GMSH_CELL * gmsh_cells
        slab = dofs
    elif level.finite_element:
        nf, copies = _fields(scene)
        dofs = nodes * nf
        slab = dofs * copies
        lu = scene.numerics.solver == "lu"
        if scene.numerics.solver == "kronecker":  # one spatial LU, the slab matrix, GMRES
            slab_bytes = _slab_bytes(g.dim, dofs, nf, ranks) + KRONECKER_BYTES_PER_SLAB_DOF[g.dim] * slab
        else:
            # iterative: 6.1 GB on 2 ranks
            slab_bytes = _slab_bytes(g.dim, slab, nf * copies, ranks if lu else 1)
        if scene.numerics.solver != "iterative" and scene.numerics.factor_package == "superlu_dist":
            slab_bytes *= SUPERLU_DIST_FACTOR
        run_bytes = BASE_BYTES + slab_bytes + BYTES_PER_GMSH_CELL * cells
    else:  # a level of its own the estimate does not know
        return None
    return SizeEstimate(
        int(cells),
        int(nodes),
        int(dofs),
        int(slab),
        float(run_bytes),
        mesh_bytes,
        mesh_cells is not None,
    )


def refuse_if_too_big(est: SizeEstimate, command: str) -> None:
    need = est.mesh_bytes if command == "mesh" else est.bytes
    have = available_memory()
    if need > have:
        keys = "geometry.mesh (the file's cells)" if est.from_file else SIZE_KEYS
        raise SceneError(
            f"{keys}: the mesh has {est.cells:,} cells ({est.slab_dofs:,} unknowns "
            f"per solve), needing ~{_gb(need)}, more than the {_gb(have)} of memory "
            "available; coarsen it (larger interface_size/bulk_size/growth, a "
            "symmetry, fewer dimensions)"
        )


# ---------------------------------------------------------------- mesh files
@dataclass(frozen=True)
class MeshFileInfo:
    cells: int
    nodes: int
    dim: int


def check_mesh_file(scene) -> MeshFileInfo:
    """geometry.mesh: a readable Gmsh file of the scene's dimension with cells tagged gel and
    bath (physical groups 1 and 2) - read with meshio, as the DE model reads it."""
    from .geometry.box import GROUPS

    path = Path(scene.geometry.mesh)
    key = "geometry.mesh"
    usable_path(key, path)
    if not path.exists():
        raise SceneError(f"{key}: {path} does not exist")
    if not path.is_file():
        raise SceneError(f"{key}: {path} is not a file")
    if path.suffix != ".msh":
        raise SceneError(f"{key}: {path} must be a Gmsh .msh file")
    import contextlib
    import io

    try:
        import meshio

        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            m = meshio.read(str(path), file_format="gmsh")
    except (Exception, SystemExit) as err:  # on garbage meshio raises many kinds, or exits
        first = (
            "meshio cannot read it"
            if isinstance(err, SystemExit) or not str(err)
            else str(err).splitlines()[0][:120]
        )
        raise SceneError(f"{key}: {path} is not a readable Gmsh mesh ({first})") from None
    dims = {"line": 1, "triangle": 2, "quad": 2, "tetra": 3, "hexahedron": 3}
    tdim = max((dims.get(b.type, 0) for b in m.cells), default=0)
    if tdim != scene.geometry.dim:
        raise SceneError(f"{key}: {path} is a {tdim}D mesh, but geometry.dim = {scene.geometry.dim}")
    phys = m.cell_data.get("gmsh:physical")
    tags = set()
    ncells = 0
    for block, t in zip(m.cells, phys or []):
        if dims.get(block.type, 0) == tdim:
            ncells += len(block.data)
            tags.update(int(v) for v in set(t.tolist()))
    names = {k: int(v[0]) for k, v in m.field_data.items()}
    tags |= {GROUPS[k] for k in ("gel", "bath") if names.get(k) in tags}
    if not {GROUPS["gel"], GROUPS["bath"]} <= tags:
        raise SceneError(
            f"{key}: {path} needs its cells in physical groups named gel and bath (or numbered "
            f"{GROUPS['gel']} and {GROUPS['bath']}) as `gelfem mesh` writes them"
        )
    return MeshFileInfo(ncells, len(m.points), tdim)


def check_script(scene) -> None:
    """geometry.geo: a script Gmsh reads, of the scene's dimension, with the named groups
    (not meshed here)."""
    from .geometry import named
    from .geometry.build import gmsh_session
    from .geometry.shapes import SYMMETRIC_AXES

    key, path, g = "geometry.geo", Path(scene.geometry.geo), scene.geometry
    usable_path(key, path)
    if not path.is_file():
        raise SceneError(f"{key}: {path} does not exist or is not a file")
    with gmsh_session() as gmsh:
        try:
            named.open_file(gmsh, key, str(path))
            named.standard_tags(gmsh, key)
            named.check_script_groups(gmsh, key, str(path), SYMMETRIC_AXES[g.symmetry] > 0)
            if gmsh.model.getDimension() != g.dim:
                raise SceneError(
                    f"{key}: {path} is a {gmsh.model.getDimension()}D geometry, but geometry.dim = {g.dim}"
                )
        finally:
            gmsh.clear()


def gel_in_bath_cells(scene) -> int:
    """The cells of the scene's gel-in-bath mesh (estimated for a shape or a script)."""
    from .geometry.box import mesh_spec
    from .geometry.build import shape_spec, structured

    return mesh_spec(scene).cells if structured(scene) else shape_spec(scene).estimated_cells()


def surface_resolution(scene) -> str | None:
    """The line of `gelfem check` on the gel's surface: its first cell against the Debye
    length (the cells per Debye length there), for every shape (on a curved surface too)."""
    from .geometry.box import mesh_spec
    from .geometry.build import shape_spec, structured

    level = _level(scene)
    if not (level.meshed and level.finite_element) or scene.geometry.mesh is not None:
        return None
    domain = level.composed(scene).domain
    g = scene.geometry
    h0 = (
        mesh_spec(scene).h_min
        if structured(scene) and domain == "gel+bath"
        else shape_spec(scene, domain).interface_size
    )
    what = (
        "the script's interface"
        if g.geo
        else f"the {g.shape}'s surface" + ("" if g.shape in ("box", "strip") else " (curved)")
    )
    debye = shape_spec(scene, domain).debye
    return (
        f"mesh: first cell on {what} {h0:.3e} m: {debye / h0:.3g} cells per Debye length "
        f"(Debye length {debye:.3e} m)"
    )


# ---------------------------------------------------------------- PETSc options
def check_petsc_options(scene, comm=None) -> None:
    """Set the scene's [numerics.petsc] options, over the solver's defaults, on a throwaway
    SNES whose KSP solves a small 1D Laplacian distributed like the run (``comm``, an mpi4py
    communicator; collective), and let PETSc judge them (types, solver packages, numbers,
    what a factorisation accepts only in parallel, such as MUMPS's parallel analysis without
    a parallel ordering library); an option PETSc rejects is named (exit 2) before any mesh
    is built. (Option names PETSc does not know are ignored by PETSc, and so here.)"""
    opts = dict(scene.numerics.petsc)
    if not opts or not finite_element(scene):
        return
    from petsc4py import PETSc

    from .fem.solvers.newton import DEFAULTS_ITERATIVE, DEFAULTS_LU

    comm = PETSc.COMM_SELF if comm is None else PETSc.Comm(comm)
    # "kronecker": its spatial LU reads the LU options (the PC itself is gelfem's)
    if scene.numerics.solver == "kronecker" and "pc_type" in opts:
        raise SceneError(
            "numerics.petsc.pc_type: numerics.solver = \"kronecker\" is gelfem's own PC; its "
            "spatial LU takes pc_factor_mat_solver_type and mat_mumps_* (or use solver \"lu\")"
        )
    defaults = dict(DEFAULTS_ITERATIVE if scene.numerics.solver == "iterative" else DEFAULTS_LU)
    err = _trial(PETSc, comm, {**defaults, **opts})
    if err is None:
        return
    bad = next((k for k in opts if _trial(PETSc, comm, {**defaults, k: opts[k]}) is not None), None)
    bad = bad or next(iter(opts))
    raise SceneError(f"numerics.petsc.{bad}: PETSc rejects {opts[bad]!r} ({err})")


TRIAL_ROWS = 64  # per rank: below ~50 unknowns MUMPS analyses sequentially whatever ICNTL(28)


def _trial(PETSc, comm, options: dict) -> str | None:
    """Why a solver with ``options`` cannot set up and solve the trial system on ``comm``
    (None if it can); the same answer on every rank."""
    db = PETSc.Options()
    prefix = "gelfem_check_"
    for k, v in options.items():
        db[prefix + k] = v
    snes = PETSc.SNES().create(comm)
    A = PETSc.Mat().createAIJ(((TRIAL_ROWS, None), (TRIAL_ROWS, None)), nnz=3, comm=comm)
    x = b = None
    err = None
    try:
        lo, hi = A.getOwnershipRange()
        n = A.getSize()[0]
        for i in range(lo, hi):
            cols = [j for j in (i - 1, i, i + 1) if 0 <= j < n]
            A.setValues([i], cols, [2.0 if j == i else -1.0 for j in cols])
        A.assemble()
        snes.setOptionsPrefix(prefix)
        snes.setFromOptions()
        ksp = snes.getKSP()
        ksp.setOperators(A)
        ksp.setFromOptions()
        ksp.setUp()
        b, x = A.createVecs()
        b.set(1.0)
        ksp.solve(b, x)
        if ksp.getConvergedReason() == PETSc.KSP.ConvergedReason.DIVERGED_PCSETUP_FAILED:
            err = "the preconditioner's set-up failed on a trial system"
    except PETSc.Error as e:
        err = _petsc_text(e)
    finally:
        for obj in (snes, A, x, b):
            if obj is not None:
                obj.destroy()
        for k in options:
            db.delValue(prefix + k)
    if comm.getSize() > 1:
        errs = comm.tompi4py().allgather(err)
        err = next((e for e in errs if e), None)
    return err


def _petsc_text(err) -> str:
    text = str(err).strip().splitlines()
    return text[-1][:100] if text else "error"


# ---------------------------------------------------------------- equilibrium
def check_equilibrium(scene) -> None:
    """Models that swell need the gel's equilibrium in the initial and final baths (the
    statistical theory; the reference state of the mechanics and the DE lattice)."""
    if not _level(scene).swelling_theory:
        return  # no swelling equilibrium needed
    from .theory.statistical import equilibrium

    try:
        eq = equilibrium(scene)
    except (ValueError, ArithmeticError) as err:
        raise SceneError(
            f"gel.shear_modulus / gel.chi / gel.fixed_charge / bath.salt: "
            f"{str(err).splitlines()[0] if str(err) else type(err).__name__}"
        ) from None
    q = eq["swelling_ratio"]
    if not (math.isfinite(q) and q > 0):
        raise SceneError(
            f"gel.shear_modulus / gel.chi / gel.fixed_charge / bath.salt: the "
            f"swelling equilibrium is not a finite volume (Q = {q})"
        )


# ---------------------------------------------------------------- all of it
def preflight(scene, command: str, ranks: int = 1) -> SizeEstimate | None:
    """Everything that would stop ``command`` ("run", "mesh", "check") at its start, but the
    collective PETSc option check (:func:`check_petsc_options`, after every rank passed this).
    ``ranks``: the MPI ranks of the command (for the memory estimate)."""
    info = None
    if scene.geometry.mesh is not None and _level(scene).meshed:
        info = check_mesh_file(scene)
    if scene.geometry.geo is not None and (_level(scene).meshed or command == "mesh"):
        check_script(scene)
    if command in ("run", "check"):
        check_equilibrium(scene)
    counts = (info.cells, info.nodes) if info else (None, None)
    est = estimate(scene, *counts, ranks=ranks)
    gel_only = _level(scene).domain == "gel" and _level(scene).finite_element
    if command == "mesh" and (est is None or (gel_only and info is None)):
        # `gelfem mesh` builds the gel in its bath, whatever the level
        cells = gel_in_bath_cells(scene)
        est = SizeEstimate(cells, 0, 0, 0, BASE_BYTES, BASE_BYTES + BYTES_PER_GMSH_CELL * cells)
    if est is not None and command in ("run", "mesh"):
        refuse_if_too_big(est, command)
    return est


# ---------------------------------------------------------------- output size
DATASET_BYTES = 1.5e3  # HDF5 dataset header and XDMF entry (twice: the XML's good copy)
PICTURE_BYTES = 3.0e4  # a PNG, at least (measured 35-200 kB)


def output_bytes(scene, est: SizeEstimate | None) -> float:
    """A lower bound of the bytes a run writes: field snapshots (every ``output.every``
    slabs of the fewest slabs that reach time.end), the checkpoint, the history, pictures.
    Measured on the 1D demo (85 slabs, 18 snapshots): 0.31 MB written, 0.16 MB estimated."""
    from .scene import minimum_slabs

    o, level = scene.output, _level(scene)
    pictures = 2 * PICTURE_BYTES if o.png else 0.0
    if est is None:
        return pictures
    if level.lattice:  # particle fields at three times
        per = (len(scene.species) + 4) * est.nodes * 8.0
        return 3 * per * o.xdmf + 150.0 * est.cells + 2 * pictures
    nf = est.dofs // max(est.nodes, 1)
    deforms = nf > len(scene.species) + 1 + (1 if level.domain == "gel+bath" else 0)
    functions = len(scene.species) + 2 + (2 + scene.geometry.dim if deforms else 0)
    slabs = minimum_slabs(scene.time, scene.numerics.coupling == "staggered") if level.finite_element else 1
    snapshots = (slabs // o.every if o.every else 0) + 2
    per = functions * (est.nodes * 8.0 + DATASET_BYTES) * (2 if deforms else 1)
    checkpoint = (
        8.0 * est.nodes * (nf + scene.geometry.dim) if o.checkpoint_every or o.checkpoint_seconds else 0.0
    )
    return snapshots * per * o.xdmf + checkpoint + 100.0 * slabs + pictures
