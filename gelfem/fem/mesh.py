"""Scene meshes in dolfinx: built by Gmsh on rank 0 (or read from .msh) and distributed."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from mpi4py import MPI

from .. import compat
from ..geometry.box import GROUPS, mesh_spec, smallest_debye
from ..geometry.build import gmsh_session

if TYPE_CHECKING:
    from ..scene import Scene


@dataclass
class SceneMesh:
    mesh: object
    cell_tags: object
    facet_tags: object
    debye: float
    h_min: float
    cells: int
    domain: str = "gel+bath"  # "gel+bath": the gel in its bath; "gel": the gel alone
    named: dict = field(default_factory=dict)  # {name: tag} of the mesh's named groups

    @property
    def h_min_over_debye(self) -> float:
        return self.h_min / self.debye

    @property
    def groups(self) -> dict:
        """Physical group tags by name; ``outer`` bounds the domain (the bath's far side, or
        the gel's surface on a gel-only domain), ``gel_surface`` is the gel's surface."""
        surface = GROUPS["interface"] if self.domain == "gel+bath" else GROUPS["outer"]
        return {**self.named, **GROUPS, "gel_surface": surface}


def mesh_key(scene: Scene, domain: str):
    """What identifies the mesh of a scene on a domain (the Python API caches by it)."""
    from ..geometry.build import shape_spec, structured
    from ..geometry.gel_only import gel_mesh_spec

    g = scene.geometry
    if g.mesh is not None:
        return (domain, g.mesh)
    if not structured(scene):
        return (domain, g.geo, shape_spec(scene, domain))
    return (domain, mesh_spec(scene) if domain == "gel+bath" else gel_mesh_spec(scene))


def load_mesh(scene: Scene, comm: MPI.Comm = MPI.COMM_WORLD, domain: str | None = None) -> SceneMesh:
    """The scene's mesh on ``domain`` (default: its level's): the gel in its bath (Debye
    graded) or the gel alone; the box's blocks, a shape, ``geometry.geo`` or ``geometry.mesh``
    (``geometry.build.build_model``). Built by Gmsh on rank 0 and distributed."""
    from ..geometry.build import build_model
    from ..geometry.named import group_names

    if domain is None:
        from .. import levels

        domain = levels.compose(scene).domain
    g = scene.geometry
    named = {}
    with gmsh_session() as gmsh:
        if comm.rank == 0:
            build_model(scene, gmsh, domain)
            named = group_names(gmsh)
        mesh, ct, ft = compat.model_to_mesh(gmsh.model, comm, 0, g.dim)
        if comm.rank == 0:
            gmsh.model.remove()
    cells = compat.num_cells_global(mesh)
    named = comm.bcast(named, root=0)
    return SceneMesh(mesh, ct, ft, smallest_debye(scene), global_h_min(mesh), cells, domain, named)


def _vertex_distances(mesh) -> np.ndarray:
    """Per local cell, the distance of each pair of its nodes (cells x pairs, m)."""
    x = mesh.geometry.x
    dofs = compat.cell_geometry_dofs(mesh)
    n = dofs.shape[1]
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    return np.stack([np.linalg.norm(x[dofs[:, a]] - x[dofs[:, b]], axis=1) for a, b in pairs], axis=1)


def global_h_min(mesh) -> float:
    """Shortest distance between two nodes of a cell, over all ranks (m)."""
    d = _vertex_distances(mesh)
    return mesh.comm.allreduce(float(d.min()) if d.size else np.inf, op=MPI.MIN)


def global_h_max(mesh) -> float:
    """Largest cell diameter (longest distance between two nodes of a cell, UFL's
    CellDiameter of an affine cell), over all ranks (m)."""
    d = _vertex_distances(mesh)
    return mesh.comm.allreduce(float(d.max()) if d.size else 0.0, op=MPI.MAX)


def facets_at(smesh: SceneMesh, tag: int, axis: int, value: float) -> np.ndarray:
    """The facets tagged ``tag`` whose midpoints lie on the plane x_axis = value (to 1e-9 of
    the mesh's extent)."""
    from dolfinx import mesh as dmesh

    mesh = smesh.mesh
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, 0)
    facets = smesh.facet_tags.find(tag)
    if facets.size == 0:
        return facets
    mid = dmesh.compute_midpoints(mesh, fdim, facets)
    scale = max(np.abs(mesh.geometry.x).max(), 1e-300)
    return facets[np.abs(mid[:, axis] - value) < 1e-9 * scale]
