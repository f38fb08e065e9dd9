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
