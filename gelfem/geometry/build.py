"""Make, write and read gel-in-bath meshes (Gmsh on rank 0; meshio for the DE model)."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .box import GROUPS, MeshSpec, build_gel_in_bath, mesh_spec


@dataclass(frozen=True)
class MeshReport:
    cells: int
    h_min: float
    debye: float

    @property
    def h_min_over_debye(self) -> float:
        return self.h_min / self.debye

    def line(self) -> str:
        return (
            f"mesh: {self.cells} cells, h_min = {self.h_min:.3e} m, "
            f"h_min/Debye = {self.h_min_over_debye:.3g} (Debye length {self.debye:.3e} m)"
        )


_GMSH_DEPTH = [0]


@contextmanager
def gmsh_session():
    """Initialise gmsh once (nested uses share it), quiet, finalised on the way out. The
    signal handlers (``gelfem.stop``) survive Gmsh's import, initialize and finalize, which
    set SIGINT to the default action."""
    from .. import stop

    with stop.handlers_kept():
        import gmsh

        if _GMSH_DEPTH[0] == 0:
            gmsh.initialize(["gelfem"], readConfigFiles=False)
            gmsh.option.setNumber("General.Terminal", 0)
    _GMSH_DEPTH[0] += 1
    try:
        yield gmsh
    finally:
        _GMSH_DEPTH[0] -= 1
        if _GMSH_DEPTH[0] == 0:
            with stop.handlers_kept():
                gmsh.finalize()


def write_msh(scene, path: str | Path) -> MeshReport:
    """Build the scene's gel-in-bath mesh with Gmsh and write it as .msh (4.1)."""
    from .. import outfile

    from .box import smallest_debye

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with gmsh_session() as gmsh:
        build_model(scene, gmsh, "gel+bath")
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        with outfile.writing(path):
            _write_whole(gmsh, path)
        cells, h_min = _measure(gmsh, scene.geometry.dim)
        gmsh.model.remove()
    return MeshReport(cells, h_min, smallest_debye(scene))


def _write_whole(gmsh, path: Path) -> None:
    """gmsh.write to a file beside ``path``, renamed when complete: Gmsh does not report a
    write that a full disk cut short (it then ends without its closing "$End..." line)."""
    import errno
    import os

    tmp = path.with_name(path.name + ".tmp.msh")
    try:
        gmsh.write(str(tmp))
        with open(tmp, "rb") as fh:
            fh.seek(max(0, os.path.getsize(tmp) - 64))
            last = fh.read().rstrip().splitlines()[-1:]
        if not (last and last[0].startswith(b"$End")):
            raise OSError(errno.ENOSPC, "Gmsh's file was cut short (is the disk full?)", str(path))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _measure(gmsh, dim: int) -> tuple[int, float]:
    """(number of cells, shortest distance between two nodes of a cell) of the gmsh mesh."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    x = np.zeros((int(tags.max()) + 1, 3))
    x[tags.astype(int)] = coords.reshape(-1, 3)
    n, h = 0, np.inf
    types, _, conn = gmsh.model.mesh.getElements(dim)
    for t, c in zip(types, conn):
        nv = gmsh.model.mesh.getElementProperties(t)[3]
        c = c.astype(int).reshape(-1, nv)
        n += len(c)
        for a in range(nv):
            for b in range(a + 1, nv):
                h = min(h, float(np.linalg.norm(x[c[:, a]] - x[c[:, b]], axis=1).min()))
    return n, h


def gmsh_model(scene, gmsh) -> MeshSpec:
    """Build the scene's mesh into the current gmsh model (caller initialises/finalises)."""
    spec = mesh_spec(scene)
    build_gel_in_bath(spec, gmsh)
    return spec


def shape_spec(scene, domain: str = "gel+bath"):
    """The sizes of a shape's (or a script's) graded simplex mesh on ``domain``, as the box's:
    ``interface_size`` default Debye/4 where the level resolves the double layer (bulk_size /
    SURFACE_REFINEMENT where it does not; bulk_size on the gel alone), ``bulk_size`` default
    the smallest extent / 50."""
    from .. import levels
    from .box import SURFACE_REFINEMENT, smallest_debye
    from .shapes import SYMMETRIC_AXES, ShapeSpec

    g = scene.geometry
    debye = smallest_debye(scene)
    hmax = g.bulk_size if g.bulk_size is not None else min(g.gel) / 50
    if domain == "gel":
        resolved = hmax
    else:
        resolved = debye / 4 if levels.compose(scene).resolves_debye else hmax / SURFACE_REFINEMENT
    h0 = min(g.interface_size if g.interface_size is not None else resolved, hmax)
    bath = tuple(g.bath) if domain == "gel+bath" else None
    quads = g.cells in ("quad", "hex") and g.shape != "box"
    return ShapeSpec(
        g.shape, g.dim, tuple(g.gel), bath, SYMMETRIC_AXES[g.symmetry], h0, hmax, g.growth, debye, quads
    )


def structured(scene) -> bool:
    """Whether the scene's mesh is the box's structured blocks (else a graded simplex mesh of a
    shape, a script or a file)."""
    g = scene.geometry
    return g.shape == "box" and g.geo is None and g.mesh is None


def build_model(scene, gmsh, domain: str = "gel+bath") -> None:
    """Build and mesh the scene's geometry on ``domain`` in an initialised ``gmsh``: the box's
    blocks, a shape, the user's script (``geometry.geo``) or mesh (``geometry.mesh``), with the
    physical groups' standard tags and names."""
    from . import named, shapes
    from .gel_only import build_gel_only, gel_mesh_spec

    g = scene.geometry
    if g.mesh is not None:
        named.open_mesh(gmsh, scene, domain)
    elif g.geo is not None:
        named.build_script(gmsh, scene, shape_spec(scene, domain), domain)
    elif g.shape != "box":
        shapes.build(shape_spec(scene, domain), gmsh)
    elif domain == "gel+bath":
        build_gel_in_bath(mesh_spec(scene), gmsh)
    else:
        build_gel_only(gel_mesh_spec(scene), gmsh)


def read_meshio(path: str | Path):
    """Read a .msh with meshio: (points[:, :dim], cells of the top dimension, dict group -> mask
    over those cells, dict facet group -> array of facet vertex lists)."""
    import meshio

    m = meshio.read(str(path))
    tdim = max(_cell_dim(b.type) for b in m.cells)
    phys = m.cell_data.get("gmsh:physical")
    cells, groups_cell, facets = [], [], {}
    names = {v[0]: k for k, v in m.field_data.items()}
    for block, tags in zip(m.cells, phys):
        d = _cell_dim(block.type)
        if d == tdim:
            cells.append(block.data)
            groups_cell.append(tags)
        elif d == tdim - 1:
            for tag in np.unique(tags):
                facets.setdefault(names.get(int(tag), str(tag)), []).append(block.data[tags == tag])
    cells = np.concatenate(cells)
    gtags = np.concatenate(groups_cell)
    tag_of = {k: int(v[0]) for k, v in m.field_data.items()}  # a named group's own tag
    cell_groups = {k: gtags == tag_of.get(k, GROUPS[k]) for k in ("gel", "bath")}
    facets = {k: np.concatenate(v) for k, v in facets.items()}
    return m.points[:, :tdim], cells, cell_groups, facets


def _cell_dim(kind: str) -> int:
    return {"vertex": 0, "line": 1, "triangle": 2, "quad": 2, "tetra": 3, "hexahedron": 3}[kind]
