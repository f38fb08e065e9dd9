"""Calibration of the beam lattice to a continuum Young's modulus E and Poisson ratio nu.

The lattice is Hrennikoff's square cell: beams on the four sides and both diagonals of
every quadrilateral. Per unit thickness, side beams have k_a = alpha E, diagonals
k_a = gamma alpha E, and every beam a small bending stiffness k_b = beta E L0^2 with
beta = 0.01 alpha (it carries the particle rotations; the cell's shear is carried by the
diagonals). The effective moduli scale with alpha; the Poisson ratio depends on gamma alone.
The calibration runs a numerical uniaxial-stress test (linear statics) on a regular block,
finds gamma for the target nu (Brent), then alpha for E.

In 3D (hexahedra: edges + face diagonals, ``beams3d``) the same holds with stiffnesses
scaled by the cell size h (h = L0 for edges, L0/sqrt 2 for face diagonals):
k_a = alpha E h (gamma for diagonals), k_b = BENDING alpha E h^3, torsion k_t = k_b/2; the
stiffness of the block comes from ``beams3d.stiffness_fd`` (central differences of the
exact kernel), and nu is the mean lateral contraction.

``timoshenko``: the end-moment stiffnesses of Timoshenko beams, 2D and 3D, with the shear
parameter Phi = 12 EI/(kappa G A L^2) of a beam whose EA = k_a L and EI = k_b L/2,
G = E/(2(1+nu)), kappa = 5/6 (Phi ~ 0.2 here: the cell's shear is carried by the diagonals).

Limits: nu in about (-0.05, 0.99) in 2D; a cubic lattice: E along the diagonals differs from E
along the axes (the calibration holds along the mesh axes); graded meshes see locally varying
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


def regular_block(nx: int, ny: int, nz: int = 0):
    """Positions, cells, beams and diagonal flags of a regular unit-spaced block of squares
    (nz = 0) or cubes (Gmsh hexahedron numbering)."""
    from .lattice import lattice_beams

    if nz == 0:
        ix, iy = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
        x = np.column_stack([ix.ravel(), iy.ravel()]).astype(float)
        idx = lambda i, j: i * (ny + 1) + j  # noqa: E731
        cells = np.array(
            [
                [idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)]
                for i in range(nx)
                for j in range(ny)
            ]
        )
    else:
        g = np.stack(
            np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1), indexing="ij"), axis=-1
        )
        x = g.reshape(-1, 3).astype(float)
        idx = lambda i, j, k: (i * (ny + 1) + j) * (nz + 1) + k  # noqa: E731
        cells = np.array(
            [
                [
                    idx(i, j, k),
                    idx(i + 1, j, k),
                    idx(i + 1, j + 1, k),
                    idx(i, j + 1, k),
                    idx(i, j, k + 1),
                    idx(i + 1, j, k + 1),
                    idx(i + 1, j + 1, k + 1),
                    idx(i, j + 1, k + 1),
                ]
                for i in range(nx)
                for j in range(ny)
                for k in range(nz)
            ]
        )
    beams, diagonal = lattice_beams(cells)
    return x, cells, beams, diagonal


def bending_pair(kb, ka, L, nu: float, timoshenko: bool):
    """(k1, k2) of E_b = k1 (phi_i^2 + phi_j^2) + k2 phi_i phi_j: Euler-Bernoulli k1 = k2 =
    2EI/L; Timoshenko k1 = (4+Phi)EI/(2L(1+Phi)), k2 = (2-Phi)EI/(L(1+Phi))."""
    if not timoshenko:
        return kb, kb
    EI_L = 0.5 * kb
    Phi = 12.0 * EI_L * 2.0 * (1.0 + nu) / ((5.0 / 6.0) * ka * L**2)
    return (4.0 + Phi) * EI_L / (2.0 * (1.0 + Phi)), (2.0 - Phi) * EI_L / (1.0 + Phi)


def beam_set(
    x,
    beams,
    diagonal,
    E: float,
    alpha: float,
    gamma: float,
    nu: float = 0.3,
    timoshenko: bool = False,
    share=None,
):
    i, j = beams[:, 0], beams[:, 1]
    d0 = x[j] - x[i]
    L = np.linalg.norm(d0, axis=1)
    g = np.where(diagonal, gamma, 1.0)
    if x.shape[1] == 2:
        ka = alpha * E * g
        kb = BENDING * alpha * E * L**2
        k1, k2 = bending_pair(kb, ka, L, nu, timoshenko)
        return BeamSet(i, j, d0, ka, k1, len(x), kc=k2)
    from .beams3d import BeamSet3

    h = np.where(diagonal, L / math.sqrt(2.0), L)
    share = np.ones(len(L)) if share is None else share
    ka = alpha * E * h * g * share
    kb = BENDING * alpha * E * h**3 * share
    k1, k2 = bending_pair(kb, ka, L, nu, timoshenko)
    return BeamSet3(i, j, d0, ka, k1, 0.5 * kb, len(x), kc=k2)


def block_moduli(
    alpha: float, gamma: float, n: int | None = None, dim: int = 2, nu: float = 0.3, timoshenko: bool = False
):
    """(E, nu) of a regular block (n cells a side; 12 in 2D, 4 in 3D) under uniaxial stress
    along x (E = 1 units). ``nu`` only enters the Timoshenko shear parameter."""
    if dim == 3:
        return _block_moduli3(alpha, gamma, n or 4, nu, timoshenko)
    n = n or 12
    x, _, beams, diagonal = regular_block(n, n)
    b = beam_set(x, beams, diagonal, 1.0, alpha, gamma, nu, timoshenko)
    K = stiffness_matrix(b, x).tocsr()
    left = np.where(x[:, 0] == 0)[0]
    right = np.where(x[:, 0] == n)[0]
    pin = left[np.argmin(x[left, 1])]
    delta = 1e-3 * n
    fixed = np.concatenate([3 * left, 3 * right, [3 * pin + 1]])
    values = np.concatenate([np.zeros(len(left)), np.full(len(right), delta), [0.0]])
    u, f = _solve_fixed(K, fixed, values)
    force = f[3 * right].sum()
    E = (force / n) / (delta / n)
    top = np.where(x[:, 1] == n)[0]
    bottom = np.where(x[:, 1] == 0)[0]
    mid = lambda s: s[(x[s, 0] > n / 4) & (x[s, 0] < 3 * n / 4)]  # noqa: E731
    eps_y = (u[3 * mid(top) + 1].mean() - u[3 * mid(bottom) + 1].mean()) / n
    return E, -eps_y / (delta / n)


def _solve_fixed(K, fixed, values):
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    u = np.zeros(K.shape[0])
    u[fixed] = values
    rhs = -K[free][:, fixed] @ values
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    return u, K @ u


def _block_moduli3(alpha: float, gamma: float, n: int, nu: float, timoshenko: bool):
    from .beams3d import stiffness_fd
    from .lattice import beam_share

    x, cells, beams, diagonal = regular_block(n, n, n)
    b = beam_set(x, beams, diagonal, 1.0, alpha, gamma, nu, timoshenko, beam_share(cells, beams))
    K = stiffness_fd(b, x)
    K = 0.5 * (K + K.T)
    left = np.where(x[:, 0] == 0)[0]
    right = np.where(x[:, 0] == n)[0]
    origin = left[np.argmin(np.linalg.norm(x[left], axis=1))]
    side = left[np.argmin(np.linalg.norm(x[left] - [0, n, 0], axis=1))]
    delta = 1e-3 * n
    fixed = np.concatenate([6 * left, 6 * right, [6 * origin + 1, 6 * origin + 2, 6 * side + 2]])
    values = np.concatenate([np.zeros(len(left)), np.full(len(right), delta), np.zeros(3)])
    u, f = _solve_fixed(K.tocsr(), fixed, values)
    E = (f[6 * right].sum() / n**2) / (delta / n)
    mid = (x[:, 0] > n / 4) & (x[:, 0] < 3 * n / 4)
    eps = []
    for ax in (1, 2):
        hi, lo = mid & (x[:, ax] == n), mid & (x[:, ax] == 0)
        eps.append((u[6 * np.flatnonzero(hi) + ax].mean() - u[6 * np.flatnonzero(lo) + ax].mean()) / n)
    return E, -np.mean(eps) / (delta / n)


@functools.lru_cache(maxsize=32)
def calibrate(E: float, nu: float, dim: int = 2, timoshenko: bool = False) -> tuple[float, float]:
    """(alpha, gamma), dimensionless: side beams k_a = alpha E (3D: alpha E h), diagonals
    gamma times that, giving the lattice Young's modulus E and Poisson ratio nu."""

    def moduli(a, g):
        return block_moduli(a, g, dim=dim, nu=nu, timoshenko=timoshenko)

    lo, hi = moduli(1.0, 1e-6)[1], moduli(1.0, 1e3)[1]
    if not (lo < nu < hi):
        raise ValueError(
            f"gel.poisson_ratio: {nu} cannot be represented by the beam lattice; "
            f"allowed: {lo:.3f} < nu < {hi:.3f}"
        )
    g = math.exp(
        brentq(lambda s: moduli(1.0, math.exp(s))[1] - nu, math.log(1e-6), math.log(1e3), xtol=1e-10)
    )
    return 1.0 / moduli(1.0, g)[0], g
