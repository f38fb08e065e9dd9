"""Calibration of the beam lattice to a continuum Young's modulus E and Poisson ratio nu.

The lattice is Hrennikoff's square cell: beams on the four sides and both diagonals of
every quadrilateral. Per unit thickness, side beams have k_a = alpha E, diagonals
k_a = gamma alpha E, and every beam a small bending stiffness k_b = beta E L0^2 with
beta = 0.01 alpha (it carries the particle rotations; the cell's shear is carried by the
diagonals). The effective moduli scale with alpha; the Poisson ratio depends on gamma alone.
The calibration runs a numerical uniaxial-stress test (linear statics) on a regular block,
finds gamma for the target nu (Brent), then alpha for E.

Limits: nu in about (-0.05, 0.99); a cubic lattice: E along the diagonals differs from E along
the axes (the calibration holds along the mesh axes); graded meshes see locally varying
moduli. Triangle meshes (right triangles) reach nu of at most ~0.03: use quadrilaterals.
"""
from __future__ import annotations

import functools
import math

import numpy as np
import scipy.sparse.linalg as spla
from scipy.optimize import brentq

from .beams import BeamSet, stiffness_matrix


BENDING = 0.01


def regular_block(nx: int, ny: int):
    """Positions, cells, beams and diagonal flags of a regular unit-spaced block of squares."""
    from .lattice import lattice_beams
    ix, iy = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    x = np.column_stack([ix.ravel(), iy.ravel()]).astype(float)
    idx = lambda i, j: i * (ny + 1) + j  # noqa: E731
    cells = np.array([[idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]
                      for i in range(nx) for j in range(ny)])
    beams, diagonal = lattice_beams(cells)
    return x, cells, beams, diagonal


def beam_set(x, beams, diagonal, E: float, alpha: float, gamma: float) -> BeamSet:
    i, j = beams[:, 0], beams[:, 1]
    d0 = x[j] - x[i]
    L = np.linalg.norm(d0, axis=1)
    ka = alpha * E * np.where(diagonal, gamma, 1.0)
    return BeamSet(i, j, d0, ka, BENDING * alpha * E * L**2, len(x))


def block_moduli(alpha: float, gamma: float, n: int = 12):
    """(E, nu) of a regular block under uniaxial stress along x (E = 1 units)."""
    x, _, beams, diagonal = regular_block(n, n)
    b = beam_set(x, beams, diagonal, 1.0, alpha, gamma)
    K = stiffness_matrix(b, x).tocsr()
    left = np.where(x[:, 0] == 0)[0]
    right = np.where(x[:, 0] == n)[0]
    pin = left[np.argmin(x[left, 1])]
    delta = 1e-3 * n
    fixed = np.concatenate([3 * left, 3 * right, [3 * pin + 1]])
    values = np.concatenate([np.zeros(len(left)), np.full(len(right), delta), [0.0]])
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = np.zeros(K.shape[0])
    u[fixed] = values
    rhs = -K[free][:, fixed] @ values
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    f = K @ u
    force = f[3 * right].sum()
    E = (force / n) / (delta / n)
    top = np.where(x[:, 1] == n)[0]
    bottom = np.where(x[:, 1] == 0)[0]
    mid = lambda s: s[(x[s, 0] > n / 4) & (x[s, 0] < 3 * n / 4)]  # noqa: E731
    eps_y = (u[3 * mid(top) + 1].mean() - u[3 * mid(bottom) + 1].mean()) / n
    return E, -eps_y / (delta / n)


@functools.lru_cache(maxsize=32)
def calibrate(E: float, nu: float) -> tuple[float, float]:
    """(alpha, gamma), dimensionless: side beams k_a = alpha E, diagonals gamma alpha E,
    giving the lattice Young's modulus E and Poisson ratio nu."""
    lo, hi = block_moduli(1.0, 1e-6)[1], block_moduli(1.0, 1e3)[1]
    if not (lo < nu < hi):
        raise ValueError(f"gel.poisson_ratio: {nu} cannot be represented by the beam lattice; "
                         f"allowed: {lo:.3f} < nu < {hi:.3f}")
    g = math.exp(brentq(lambda s: block_moduli(1.0, math.exp(s))[1] - nu,
                        math.log(1e-6), math.log(1e3), xtol=1e-12))
    E1, _ = block_moduli(1.0, g)
    return 1.0 / E1, g
