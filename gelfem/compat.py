"""Every difference between dolfinx 0.5.2 (Debian 12) and 0.9.0 (Debian 13), nothing else.

Imported only by ``gelfem.fem``; importing it imports dolfinx.
"""

from __future__ import annotations

import dolfinx
import dolfinx.fem.petsc  # noqa: F401
import ufl

VERSION = tuple(int(p) for p in dolfinx.__version__.split(".")[:2])
LEGACY = VERSION < (0, 7)


def element(family: str, cell: str, degree: int, shape: tuple[int, ...] = ()):
    """A Lagrange-type element, scalar or blocked (shape=(n,))."""
    if LEGACY:
        if shape:
            return ufl.VectorElement(family, cell, degree, dim=shape[0])
        return ufl.FiniteElement(family, cell, degree)
    import basix.ufl

    return basix.ufl.element(family, cell, degree, shape=shape or None)


def function_space(mesh, el):
    if LEGACY:
        return dolfinx.fem.FunctionSpace(mesh, el)
    return dolfinx.fem.functionspace(mesh, el)


def cell_name(mesh) -> str:
    if LEGACY:
        return mesh.ufl_cell().cellname()
    return mesh.basix_cell().name if hasattr(mesh, "basix_cell") else mesh.ufl_cell().cellname()


def petsc_vec(u):
    """The PETSc vector behind a Function."""
    return u.vector if LEGACY else u.x.petsc_vec


def form(f, options: dict | None = None):
    options = options or {}
    if LEGACY:
        return dolfinx.fem.form(f, form_compiler_params=options)
    return dolfinx.fem.form(f, form_compiler_options=options)


def model_to_mesh(gmsh_model, comm, rank: int, gdim: int):
    from dolfinx.io import gmshio

    out = gmshio.model_to_mesh(gmsh_model, comm, rank, gdim=gdim)
    return out[0], out[1], out[2]


def locate_dofs_topological(V, dim: int, entities):
    return dolfinx.fem.locate_dofs_topological(V, dim, entities)


def num_cells_global(mesh) -> int:
    tdim = mesh.topology.dim
    return mesh.topology.index_map(tdim).size_global


def write_vtk_functions(vtkfile, functions, t: float, base, count: int) -> None:
    """All functions on one grid at time t. dolfinx 0.5 lists the rank's piece once per
    function in the .pvtu (ParaView then loads every point that many times): rank 0 keeps one
    entry per piece."""
    vtkfile.write_function(list(functions), t)
    comm = functions[0].function_space.mesh.comm
    failed = None
    if LEGACY and comm.rank == 0:
        from pathlib import Path

        try:
            _one_piece_each(Path(f"{base}{count:06d}.pvtu"))
        except OSError as err:  # (a full disk) raised after the barrier: no rank left there
            failed = err
    comm.barrier()
    if failed is not None:
        raise failed


def _one_piece_each(pvtu) -> None:
    lines = pvtu.read_text().splitlines(keepends=True)
    seen, kept = set(), []
    for line in lines:
        if line.strip().startswith("<Piece "):
            if line in seen:
                continue
            seen.add(line)
        kept.append(line)
    pvtu.write_text("".join(kept))


def fields_element(cell: str, degree: int, n: int, family: str = "Lagrange"):
    """``n`` scalar fields in one blocked element. dolfinx >= 0.7 gives a blocked space of a
    single component no sub-space (``space.sub(0)``: 'no subsystems'), so there a single
    field is a scalar element; ``sub`` and ``components`` read both alike."""
    if n == 1 and not LEGACY:
        return element(family, cell, degree)
    return element(family, cell, degree, (n,))


def mixed_element(elements: list):
    """A mixed element of the given sub-elements (fields of different elements)."""
    if LEGACY:
        return ufl.MixedElement(elements)
    import basix.ufl

    return basix.ufl.mixed_element(elements)


def sub(space, i: int):
    """Field ``i`` of a space from ``fields_element`` (the space itself when it is scalar)."""
    if space.num_sub_spaces == 0:
        if i != 0:
            raise IndexError(f"field {i} of a one-field space")
        return space
    return space.sub(i)


def components(u) -> list:
    """The scalar UFL components of a Function or argument on a ``fields_element`` space."""
    shape = u.ufl_shape
    return [u] if not shape else [u[i] for i in range(shape[0])]


def sub_space_collapse(Vsub):
    """(collapsed space, map from collapsed dofs to parent dofs); a whole scalar space (a
    one-field layout, see ``fields_element``) maps onto itself."""
    if Vsub.num_sub_spaces == 0 and not Vsub.component():
        import numpy as np

        im = Vsub.dofmap.index_map
        return Vsub, np.arange(im.size_local + im.num_ghosts, dtype=np.int32)
    out = Vsub.collapse()
    return out[0], out[1]


def dof_coordinates(space):
    """Node coordinates of a (blocked) Lagrange space, one row per node. dolfinx 0.5 refuses
    a blocked element of one component (a level with a single field): there the coordinates
    come from the collapsed sub-space."""
    import numpy as np

    if space.num_sub_spaces == 1:
        V0, dofs = sub_space_collapse(space.sub(0))
        x = np.empty((len(dofs), 3))
        x[np.asarray(dofs)] = V0.tabulate_dof_coordinates()
        return x
    return space.tabulate_dof_coordinates()


def ghost_update_forward(vec):
    from petsc4py import PETSc

    vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)


def ghost_update_reverse_add(vec):
    from petsc4py import PETSc

    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)


def cell_geometry_dofs(mesh):
    """(num_local_cells, nodes per cell) array of geometry node indices."""
    import numpy as np

    dm = mesh.geometry.dofmap
    ncells = mesh.topology.index_map(mesh.topology.dim).size_local
    if LEGACY:
        arr = np.asarray(dm.array).reshape(-1, dm.links(0).size)
    else:
        arr = np.asarray(dm)
    return arr[:ncells]


def lumped_metadata(cellname: str) -> dict:
    """Quadrature metadata for nodal (lumped) integration of P1 terms. FFCx 0.5 cannot
    generate the 'vertex' scheme on intervals and tensor cells; the 2-point Gauss-Lobatto
    (tensor) rule is the same."""
    if cellname in ("interval", "quadrilateral", "hexahedron"):
        return {"quadrature_rule": "GLL", "quadrature_degree": 1}
    return {"quadrature_rule": "vertex", "quadrature_degree": 1}
