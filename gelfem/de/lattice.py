"""Particles and beams from the gel part of a Gmsh mesh read through meshio.

Particles sit at the vertices of the ``gel`` cells; their volume (area per unit thickness
in 2D) is the barycentric dual: every cell gives each of its vertices an equal share.
Beams run along the unique edges of the gel cells and, in quadrilaterals, along both
diagonals (Hrennikoff's framework)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.build import read_meshio


@dataclass(frozen=True)
class Lattice:
    x0: np.ndarray          # (n, 2) reference positions, m
    cells: np.ndarray       # (nc, k) particle indices of the gel cells
    beams: np.ndarray       # (nb, 2) particle index pairs
    L0: np.ndarray          # (nb,) reference beam lengths
    d0: np.ndarray          # (nb, 2) reference beam vectors
    volume0: np.ndarray     # (n,) dual areas, m^2 (per unit thickness)
    diagonal: np.ndarray    # (nb,) True for the cross bars of quadrilateral cells
    interface: np.ndarray   # particle indices on the gel/bath interface
    symmetry: dict          # axis -> particle indices on the symmetry plane x_axis = 0

    @property
    def n(self) -> int:
        return len(self.x0)


def cell_areas(x: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Signed-free areas of polygons (triangles or quads) by the shoelace formula."""
    px, py = x[cells, 0], x[cells, 1]
    return 0.5 * np.abs(np.sum(px * np.roll(py, -1, axis=1) - np.roll(px, -1, axis=1) * py, axis=1))


def dual_volumes(x: np.ndarray, cells: np.ndarray, n: int) -> np.ndarray:
    share = cell_areas(x, cells) / cells.shape[1]
    return np.bincount(cells.ravel(), weights=np.repeat(share, cells.shape[1]), minlength=n)


def from_msh(path) -> Lattice:
    pts, cells, groups, facets = read_meshio(path)
    if pts.shape[1] != 2:
        raise ValueError("discrete-element model: the mesh must be 2D (geometry.dim = 2)")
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
        for axis in range(2):
            symmetry[axis] = on[np.abs(x0[on, axis]) < 1e-12 * np.abs(x0).max()]
    return Lattice(x0, gel, beams, np.linalg.norm(d0, axis=1), d0,
                   dual_volumes(x0, gel, len(x0)), diagonal, interface, symmetry)


def lattice_beams(cells: np.ndarray):
    """Unique cell edges, plus both diagonals of quadrilaterals (Hrennikoff's square cell:
    without cross bars a square lattice has Poisson ratio 0). Returns (beams, diagonal flag)."""
    k = cells.shape[1]
    edges = np.unique(np.sort(np.concatenate([cells[:, [a, (a + 1) % k]] for a in range(k)]),
                              axis=1), axis=0)
    if k != 4:
        return edges, np.zeros(len(edges), bool)
    diag = np.sort(np.concatenate([cells[:, [0, 2]], cells[:, [1, 3]]]), axis=1)
    beams = np.concatenate([edges, diag])
    return beams, np.concatenate([np.zeros(len(edges), bool), np.ones(len(diag), bool)])
