"""The gel-only mesh in dolfinx (Gmsh on rank 0, distributed), as a ``SceneMesh``."""

from __future__ import annotations

from mpi4py import MPI

from .. import compat
from ..geometry.build import gmsh_session
from ..geometry.gel_only import build_gel_only, gel_mesh_spec
from .mesh import SceneMesh, global_h_min


def load_gel_mesh(scene, comm=MPI.COMM_WORLD) -> SceneMesh:
    """The scene's gel box, or ``geometry.mesh`` (a .msh with the groups gel = 1, surface = 12,
    symmetry = 13: any gel shape, e.g. a ball)."""
    spec = gel_mesh_spec(scene)
    with gmsh_session() as gmsh:
        if comm.rank == 0:
            if scene.geometry.mesh is not None:
                gmsh.open(scene.geometry.mesh)
            else:
                build_gel_only(spec, gmsh)
        mesh, ct, ft = compat.model_to_mesh(gmsh.model, comm, 0, scene.geometry.dim)
        if comm.rank == 0:
            gmsh.model.remove()
    return SceneMesh(mesh, ct, ft, spec.debye, global_h_min(mesh), compat.num_cells_global(mesh))
