"""Ions on the particle graph: every mobile species diffuses between neighbouring particles
(conservative finite volumes, Nernst-Planck with the electroneutral diffusion potential),
Donnan values on the interface particles, fixed charge diluted by each particle's volume.

Between particles i and j (conductance w_ij of the current configuration) species a moves by
    J_a,ij = w_ij D_a [ (c_a,i - c_a,j) + z_a cbar_a,ij (phi_i - phi_j) ],
    cbar_a,ij = (c_a,i + c_a,j)/2 of the previous step (the one linearisation),
and the potential phi (units RT/F) is what keeps every particle electroneutral,
    sum_a z_a c_a,i = c_A,i      (fixed anions, valence -1, c_A = n_A / V),
so the net current into each particle vanishes: this is the diffusion potential, and it
carries the gradient of c_A (a salt's ions at uniform c_A diffuse together with the ambipolar
coefficient D+ D- (z+ - z-) / (z+ D+ - z- D-)). Backward Euler in the amounts n = c V.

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
_HEX_EDGE_FRAMES = [
    (a, _HEX_NB[a][d], tuple(_HEX_NB[a][e] for e in range(3) if e != d))
    for d, starts in enumerate(((0, 3, 4, 7), (0, 1, 4, 5), (0, 1, 2, 3)))
    for a in starts
]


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
            w = 0.5 * np.sum(e1 * e2, axis=1) / cross  # cot(angle at o) / 2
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
            Hs = np.linalg.norm(x[o] - x[j], axis=1)  # the cell's other side
            w = 0.5 * Hs / L
            rows += [i, j]
            cols += [j, i]
            vals += [D * w, D * w]
    G = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    G = G - sp.diags(np.asarray(G.sum(axis=1)).ravel())
    return G.tocsr()


def _weighted(G: sp.csr_matrix, c: np.ndarray) -> sp.csr_matrix:
    """The graph Laplacian G with each edge weight times the edge mean of c."""
    off = sp.triu(G, k=1).tocoo()
    vals = off.data * 0.5 * (c[off.row] + c[off.col])
    n = G.shape[0]
    M = sp.coo_matrix((vals, (off.row, off.col)), shape=(n, n))
    M = (M + M.T).tocsr()
    return (M - sp.diags(np.asarray(M.sum(axis=1)).ravel())).tocsr()


def nernst_planck_step(
    n: np.ndarray,
    c_lag: np.ndarray,
    volume: np.ndarray,
    c_fixed: np.ndarray,
    G: sp.csr_matrix,
    z,
    D,
    dt: float,
    boundary: np.ndarray,
    c_boundary: np.ndarray,
    y_boundary: np.ndarray,
):
    """One backward-Euler step of the electroneutral Nernst-Planck system on the particle graph.

    n, c_lag: (species, particles) amounts (mol) and the concentrations for the edge means;
    volume, c_fixed: the particles' current volumes and fixed anions (mol/m^3); G: unit
    conductance Laplacian (``conductance(x, cells, 1.0)``) of the current configuration;
    boundary particles take c_boundary (species, nb) and the potential y_boundary (RT/F).
    Returns (c, phi): new concentrations (species, particles) and potential (particles)."""
    ns, npart = n.shape
    z = np.asarray(z, float)
    Vd = sp.diags(volume)
    blocks = [[None] * (ns + 1) for _ in range(ns + 1)]
    for a in range(ns):
        blocks[a][a] = Vd - dt * D[a] * G
        blocks[a][ns] = -dt * z[a] * D[a] * _weighted(G, c_lag[a])
        blocks[ns][a] = sp.diags(np.full(npart, z[a]))
    blocks[ns][ns] = sp.csr_matrix((npart, npart))
    A = sp.bmat(blocks, format="csr")
    rhs = np.concatenate([n[a] for a in range(ns)] + [c_fixed])
    fixed_rows = np.concatenate([boundary + a * npart for a in range(ns + 1)])
    keep = np.ones(A.shape[0])
    keep[fixed_rows] = 0.0
    one = 1.0 - keep
    A = (sp.diags(keep) @ A + sp.diags(one)).tocsc()
    rhs[fixed_rows] = np.concatenate([c_boundary[a] for a in range(ns)] + [y_boundary])
    sol = spla.spsolve(A, rhs)
    return sol[: ns * npart].reshape(ns, npart), sol[ns * npart :]
