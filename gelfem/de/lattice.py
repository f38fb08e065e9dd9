"""Particles and beams from the gel part of a Gmsh mesh read through meshio.

Particles sit at the vertices of the ``gel`` cells; their volume (area per unit thickness
in 2D) is the barycentric dual: every cell gives each of its vertices an equal share.
Beams run along the unique edges of the gel cells and, in quadrilaterals, along both
diagonals (Hrennikoff's framework); in hexahedra along the 12 edges and both diagonals of
each of the 6 faces (the 3D framework: without face diagonals a cubic lattice has nu = 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.build import read_meshio


@dataclass(frozen=True)
class Lattice:
    x0: np.ndarray  # (n, dim) reference positions, m
    cells: np.ndarray  # (nc, k) particle indices of the gel cells
    beams: np.ndarray  # (nb, 2) particle index pairs
    L0: np.ndarray  # (nb,) reference beam lengths
    d0: np.ndarray  # (nb, dim) reference beam vectors
    volume0: np.ndarray  # (n,) dual volumes, m^3 (2D: areas, m^2 per unit thickness)
    diagonal: np.ndarray  # (nb,) True for the cross bars of quadrilaterals / hex faces
    interface: np.ndarray  # particle indices on the gel/bath interface
    symmetry: dict  # axis -> particle indices on the symmetry plane x_axis = 0
    share: np.ndarray = None  # (nb,) fraction of a bulk beam's cells that hold it (3D)

    @property
    def n(self) -> int:
        return len(self.x0)

    @property
    def dim(self) -> int:
        return self.x0.shape[1]


# Gmsh hexahedron: 0-3 bottom face, 4-7 top; edges and faces in that numbering
HEX_EDGES = [(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7)]
HEX_FACES = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
_HEX_RING = [1, 2, 3, 7, 4, 5]  # vertices around the diagonal 0-6: six tetrahedra


def cell_areas(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Signed-free areas of polygons (triangles or quads) by the shoelace formula."""
    px, py = x[cells, 0], x[cells, 1]
    return 0.5 * np.abs(np.sum(px * np.roll(py, -1, axis=1) - np.roll(px, -1, axis=1) * py, axis=1))


def cell_volumes(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Areas (2D) or volumes of hexahedra (six tetrahedra around the diagonal 0-6)."""
    if x.shape[1] == 2:
        return cell_areas(x, cells)
    o, top = x[cells[:, 0]], x[cells[:, 6]] - x[cells[:, 0]]
    vol = np.zeros(len(cells))
    for a, b in zip(_HEX_RING, _HEX_RING[1:] + _HEX_RING[:1]):
        pa, pb = x[cells[:, a]] - o, x[cells[:, b]] - o
        vol += np.abs(np.einsum("ij,ij->i", np.cross(pa, pb), top)) / 6.0
    return vol


def dual_volumes(x: np.ndarray, cells: np.ndarray, n: int) -> np.ndarray:
    share = cell_volumes(x, cells) / cells.shape[1]
    return np.bincount(cells.ravel(), weights=np.repeat(share, cells.shape[1]), minlength=n)


def from_msh(path) -> Lattice:
    pts, cells, groups, facets = read_meshio(path)
    if pts.shape[1] not in (2, 3):
        raise ValueError("discrete-element model: the mesh must be 2D or 3D")
    gel = cells[groups["gel"]]
    used = np.unique(gel)
    new = -np.ones(len(pts), dtype=np.int64)
    new[used] = np.arange(len(used))
    gel = new[gel]
    x0 = pts[used]
    beams, diagonal = lattice_beams(gel)
    d0 = x0[beams[:, 1]] - x0[beams[:, 0]]
    interface = np.unique(new[facets["interface"]])
    interface = interface[interface >= 0]
    symmetry = {}
    if "symmetry" in facets:
        on = np.unique(new[facets["symmetry"]])
        on = on[on >= 0]
        for axis in range(pts.shape[1]):
            symmetry[axis] = on[np.abs(x0[on, axis]) < 1e-12 * np.abs(x0).max()]
    return Lattice(
        x0,
        gel,
        beams,
        np.linalg.norm(d0, axis=1),
        d0,
        dual_volumes(x0, gel, len(x0)),
        diagonal,
        interface,
        symmetry,
        beam_share(gel, beams),
    )


def lattice_beams(cells: np.ndarray):
    """Unique cell edges, plus both diagonals of quadrilaterals or of every hexahedron face
    (Hrennikoff's framework: without cross bars a square or cubic lattice has Poisson ratio
    0). Returns (beams, diagonal flag)."""
    k = cells.shape[1]
    if k == 8:
        pairs = [cells[:, list(e)] for e in HEX_EDGES]
        diags = [cells[:, [f[0], f[2]]] for f in HEX_FACES] + [cells[:, [f[1], f[3]]] for f in HEX_FACES]
    else:
        pairs = [cells[:, [a, (a + 1) % k]] for a in range(k)]
        diags = [cells[:, [0, 2]], cells[:, [1, 3]]] if k == 4 else []
    edges = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
    if not diags:
        return edges, np.zeros(len(edges), bool)
    diag = np.unique(np.sort(np.concatenate(diags), axis=1), axis=0)
    beams = np.concatenate([edges, diag])
    return beams, np.concatenate([np.zeros(len(edges), bool), np.ones(len(diag), bool)])


def beam_share(cells: np.ndarray, beams: np.ndarray) -> np.ndarray:
    """Per beam, the number of cells holding it over the number in the bulk (hexahedra: 4 for
    an edge, 2 for a face diagonal), so that every cell adds the same stiffness and the
    lattice's surface is not softer than its bulk (in 3D that surface layer cost ~15% of E
    on small blocks). 2D lattices keep one stiffness per beam (ones)."""
    if cells.shape[1] != 8:
        return np.ones(len(beams))
    per_cell = [cells[:, list(e)] for e in HEX_EDGES]
    per_diag = [cells[:, [f[0], f[2]]] for f in HEX_FACES] + [cells[:, [f[1], f[3]]] for f in HEX_FACES]
    share = np.zeros(len(beams))
    n = int(beams.max()) + 1
    key = beams[:, 0] * n + beams[:, 1]  # beams are sorted pairs, each once
    order = np.argsort(key)
    for group, bulk in ((per_cell, 4.0), (per_diag, 2.0)):
        u, cnt = np.unique(np.sort(np.concatenate(group), axis=1), axis=0, return_counts=True)
        share[order[np.searchsorted(key, u[:, 0] * n + u[:, 1], sorter=order)]] = cnt / bulk
    return share
