"""Forces of 2D corotational Euler-Bernoulli beams, vectorised over all beams at once.

Beam e joins particles i, j. With d = x_j - x_i, l = |d|, n = d/l, t = (-n_y, n_x), the
chord rotation beta from the reference vector d0, and end rotations phi = theta - beta:
  axial      N = k_a (l - L_rest)                  E_a = k_a/2 (l - L_rest)^2
  bending    M_i = 2 k_b phi_i + k_c phi_j,  M_j = k_c phi_i + 2 k_b phi_j
                                                   E_b = k_b (phi_i^2 + phi_j^2) + k_c phi_i phi_j
             (Euler-Bernoulli k_c = k_b = 2EI/L; Timoshenko: see calibrate.bending_pair)
Forces are minus the energy gradient: F_i = N n - (M_i + M_j) t / l, F_j = -F_i,
moments on the particles -M_i, -M_j. One arctan2 per beam, no other transcendental.
k_a = alpha E and k_b = beta E L0^2 per unit thickness (see calibrate.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class BeamSet:
    i: np.ndarray
    j: np.ndarray
    d0: np.ndarray  # (nb, 2) reference vectors
    ka: np.ndarray  # (nb,) axial stiffness, N/m per unit thickness
    kb: np.ndarray  # (nb,) bending stiffness k1 (Euler-Bernoulli: 2EI/L0), N per unit thickness
    n_particles: int
    kc: np.ndarray = None  # (nb,) coupling k2 (Euler-Bernoulli: = kb; Timoshenko: less)
    _d0x: np.ndarray = None  # contiguous components of d0 (filled on first use)
    _d0y: np.ndarray = None

    def __post_init__(self):
        if self.kc is None:
            self.kc = self.kb


def beam_forces(b: BeamSet, x: np.ndarray, theta: np.ndarray, rest: np.ndarray):
    """(forces (n, 2), moments (n,), elastic energy) for positions x, rotations theta and
    beam rest lengths ``rest``. Gathers from contiguous component arrays, arithmetic in place
    (the kernel is memory-bound: temporaries cost more than flops)."""
    if b._d0x is None:
        b._d0x = np.ascontiguousarray(b.d0[:, 0])
        b._d0y = np.ascontiguousarray(b.d0[:, 1])
    xs = np.ascontiguousarray(x[:, 0])
    ys = np.ascontiguousarray(x[:, 1])
    dx = np.take(xs, b.j)
    dx -= np.take(xs, b.i)
    dy = np.take(ys, b.j)
    dy -= np.take(ys, b.i)
    l = np.hypot(dx, dy)
    beta = np.arctan2(b._d0x * dy - b._d0y * dx, b._d0x * dx + b._d0y * dy)
    phi_i = np.take(theta, b.i)
    phi_i -= beta
    phi_j = np.take(theta, b.j)
    phi_j -= beta
    Mi = 2.0 * b.kb * phi_i
    Mi += b.kc * phi_j
    Mj = 2.0 * b.kb * phi_j
    Mj += b.kc * phi_i
    stretch = l - rest
    N = b.ka * stretch
    inv_l = 1.0 / l
    S = Mi + Mj
    S *= inv_l
    S *= inv_l  # (M_i + M_j) / l, times the 1/l of t = (-d_y, d_x) / l
    N *= inv_l
    # F_i = N n - S t with n = d/l, t = (-n_y, n_x)
    fx = N * dx
    fx += S * dy
    fy = N * dy
    fy -= S * dx
    n = b.n_particles
    F = np.empty((n, 2))
    F[:, 0] = np.bincount(b.i, fx, n) - np.bincount(b.j, fx, n)
    F[:, 1] = np.bincount(b.i, fy, n) - np.bincount(b.j, fy, n)
    M = -(np.bincount(b.i, Mi, n) + np.bincount(b.j, Mj, n))
    energy = (
        0.5 * float(np.dot(b.ka, stretch * stretch))
        + float(np.dot(b.kb, phi_i * phi_i + phi_j * phi_j))
        + float(np.dot(b.kc, phi_i * phi_j))
    )
    return F, M, energy


def stiffness_matrix(b: BeamSet, x0: np.ndarray):
    """Linearised (reference) stiffness, sparse (3n x 3n), dofs (u_x, u_y, theta) per particle."""
    import scipy.sparse as sp

    d = x0[b.j] - x0[b.i]
    L = np.linalg.norm(d, axis=1)
    c, s = d[:, 0] / L, d[:, 1] / L
    nb = len(L)
    # local frame: axial along n, transverse along t; 6 dofs [ui_n, ui_t, th_i, uj_n, uj_t, th_j]
    ka, kb = b.ka, b.kb
    kc = b.kc
    kt = (4.0 * kb + 2.0 * kc) / L**2  # 12 EI / L^3 for Euler-Bernoulli (kb = kc = 2 EI / L)
    km = (2.0 * kb + kc) / L  # 6 EI / L^2
    Kl = np.zeros((nb, 6, 6))
    Kl[:, 0, 0] = Kl[:, 3, 3] = ka
    Kl[:, 0, 3] = Kl[:, 3, 0] = -ka
    Kl[:, 1, 1] = Kl[:, 4, 4] = kt
    Kl[:, 1, 4] = Kl[:, 4, 1] = -kt
    Kl[:, 1, 2] = Kl[:, 2, 1] = Kl[:, 1, 5] = Kl[:, 5, 1] = km
    Kl[:, 4, 2] = Kl[:, 2, 4] = Kl[:, 4, 5] = Kl[:, 5, 4] = -km
    Kl[:, 2, 2] = Kl[:, 5, 5] = 2.0 * kb
    Kl[:, 2, 5] = Kl[:, 5, 2] = kc
    T = np.zeros((nb, 6, 6))
    for o in (0, 3):
        T[:, o, o], T[:, o, o + 1] = c, s
        T[:, o + 1, o], T[:, o + 1, o + 1] = -s, c
        T[:, o + 2, o + 2] = 1.0
    Kg = np.einsum("eki,ekl,elj->eij", T, Kl, T)
    dofs = np.concatenate([3 * b.i[:, None] + np.arange(3), 3 * b.j[:, None] + np.arange(3)], axis=1)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    n = 3 * b.n_particles
    return sp.csr_matrix((Kg.ravel(), (rows, cols)), shape=(n, n))
