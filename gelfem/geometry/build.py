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

    spec = mesh_spec(scene)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with gmsh_session() as gmsh:
        build_gel_in_bath(spec, gmsh)
        gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
        with outfile.writing(path):
            _write_whole(gmsh, path)
        cells, h_min = _measure(gmsh, spec.dim)
        gmsh.model.remove()
    return MeshReport(cells, h_min, spec.debye)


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
    cell_groups = {"gel": gtags == GROUPS["gel"], "bath": gtags == GROUPS["bath"]}
    facets = {k: np.concatenate(v) for k, v in facets.items()}
    return m.points[:, :tdim], cells, cell_groups, facets


def _cell_dim(kind: str) -> int:
    return {"vertex": 0, "line": 1, "triangle": 2, "quad": 2, "tetra": 3, "hexahedron": 3}[kind]
