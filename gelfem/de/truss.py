"""Truss-only mode: the lattice's beams as axial springs alone (no rotations, no bending),
in 2D or 3D; the same model as LAMMPS's harmonic bonds (bond_style harmonic with K = k_a/2),
against which demos/benchmark_de.py measures the integrator.

Spring e joins particles i, j; d = x_j - x_i, l = |d|:
  E = k_a/2 (l - L_rest)^2,   F_i = k_a (l - L_rest) d / l = -F_j."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrussSet:
    i: np.ndarray
    j: np.ndarray
    ka: np.ndarray  # (nb,) axial stiffness, N/m (2D: per unit thickness)
    n_particles: int
    dim: int


def truss_of(beams) -> TrussSet:
    """The axial springs of a 2D or 3D beam set (same particles, same k_a)."""
    return TrussSet(beams.i, beams.j, beams.ka, beams.n_particles, beams.d0.shape[1])


def truss_forces(t: TrussSet, x: np.ndarray, rest: np.ndarray):
    """(forces (n, dim), elastic energy) for positions x and spring rest lengths ``rest``."""
    comps = [np.take(x[:, k], t.j) - np.take(x[:, k], t.i) for k in range(t.dim)]
    l = np.sqrt(sum(c * c for c in comps))
    stretch = l - rest
    N = t.ka * stretch / l
    F = np.empty((t.n_particles, t.dim))
    for k, c in enumerate(comps):
        f = N * c
        F[:, k] = np.bincount(t.i, f, t.n_particles) - np.bincount(t.j, f, t.n_particles)
    return F, 0.5 * float(np.dot(t.ka, stretch * stretch))


def truss_stiffness(t: TrussSet, x0: np.ndarray):
    """Linearised stiffness (dim n x dim n, sparse) at the stress-free positions x0:
    k_a n n^T blocks."""
    import scipy.sparse as sp

    d = x0[t.j] - x0[t.i]
    nvec = d / np.linalg.norm(d, axis=1)[:, None]
    blk = t.ka[:, None, None] * nvec[:, :, None] * nvec[:, None, :]
    D = t.dim
    di = D * t.i[:, None] + np.arange(D)
    dj = D * t.j[:, None] + np.arange(D)
    rows, cols, vals = [], [], []
    for a, b, s in ((di, di, 1.0), (dj, dj, 1.0), (di, dj, -1.0), (dj, di, -1.0)):
        rows.append(np.repeat(a, D, axis=1).ravel())
        cols.append(np.tile(b, (1, D)).ravel())
        vals.append(s * blk.ravel())
    n = D * t.n_particles
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
