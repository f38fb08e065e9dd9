"""Ions on the particle graph: conservative finite-volume diffusion of the mobile anion
between neighbouring particles, cations from electroneutrality, Donnan values on the
interface particles, fixed charge diluted by each particle's current volume.

The conductances are the P1 finite-element stiffness weights of the gel's cells (for
right angles and rectangles: the two-point flux through the dual face), so that the scheme
is the lumped-mass finite element / finite volume method on the particle dual mesh."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


# Gmsh hexahedron: neighbours of each vertex along the local axes 0, 1, 2
_HEX_NB = [(1, 3, 4), (0, 2, 5), (3, 1, 6), (2, 0, 7), (5, 7, 0), (4, 6, 1), (7, 5, 2), (6, 4, 3)]
# (start, end, the start's neighbours along the two other axes) for the 12 edges
_HEX_EDGE_FRAMES = [(a, _HEX_NB[a][d], tuple(_HEX_NB[a][e] for e in range(3) if e != d))
                    for d, starts in enumerate(((0, 3, 4, 7), (0, 1, 4, 5), (0, 1, 2, 3)))
                    for a in starts]


def conductance(x: np.ndarray, cells: np.ndarray, D: float) -> sp.csr_matrix:
    """Symmetric graph Laplacian G (rows sum to 0): dn_i/dt = sum_j G_ij c_j."""
    n = len(x)
    k = cells.shape[1]
    rows, cols, vals = [], [], []
    if k == 3:
        for a in range(3):
            i, j, o = cells[:, a], cells[:, (a + 1) % 3], cells[:, (a + 2) % 3]
            e1, e2 = x[i] - x[o], x[j] - x[o]
            cross = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
            w = 0.5 * np.sum(e1 * e2, axis=1) / cross        # cot(angle at o) / 2
            rows += [i, j]
            cols += [j, i]
            vals += [D * w, D * w]
    elif k == 8:  # hexahedra (boxes): two-point flux across the dual face, area (b c)/4
        for a, b, others in _HEX_EDGE_FRAMES:
            i, j = cells[:, a], cells[:, b]
            L = np.linalg.norm(x[j] - x[i], axis=1)
            area = np.prod([np.linalg.norm(x[cells[:, o]] - x[i], axis=1) for o in others], axis=0)
            w = 0.25 * area / L
            rows += [i, j]
            cols += [j, i]
            vals += [D * w, D * w]
    else:  # quadrilaterals (rectangles): two-point flux across the dual face
        for a in range(4):
            i, j = cells[:, a], cells[:, (a + 1) % 4]
            o = cells[:, (a + 2) % 4]
            L = np.linalg.norm(x[j] - x[i], axis=1)
            Hs = np.linalg.norm(x[o] - x[j], axis=1)   # the cell's other side
            w = 0.5 * Hs / L
            rows += [i, j]
            cols += [j, i]
            vals += [D * w, D * w]
    G = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    G = G - sp.diags(np.asarray(G.sum(axis=1)).ravel())
    return G.tocsr()


def donnan_anion(salt: float, fixed: np.ndarray) -> np.ndarray:
    """Co-ion (Cl-) concentration in the gel for a 1:1 bath salt and fixed anions (vectorised)."""
    return 2 * salt**2 / (np.sqrt(fixed**2 + 4 * salt**2) + fixed)


def diffuse(n_minus: np.ndarray, volume: np.ndarray, G: sp.csr_matrix, dt: float,
            boundary: np.ndarray, c_boundary: np.ndarray) -> np.ndarray:
    """Backward Euler for dn/dt = G c, c = n / V, with Dirichlet c on ``boundary``.
    Returns the new anion concentrations (mol/m^3)."""
    A = (sp.diags(volume) - dt * G).tolil()
    rhs = n_minus.copy()
    A[boundary, :] = 0.0
    A[boundary, boundary] = 1.0
    rhs[boundary] = c_boundary
    return spla.spsolve(A.tocsr(), rhs)
