"""Forces of 3D corotational beams with rotational degrees of freedom, vectorised over beams.

Beam e joins particles i, j; d = x_j - x_i, l = |d|, n = d/l, reference direction n0. The
chord's rotation is beta = n0 x n (small-rotation vector: the particle rotations theta are
rotation vectors integrated additively, valid for the small rotations of quasi-static
swelling), end rotations phi = theta - beta, and with P = I - n0 n0^T their bending parts
a = P phi:
  axial     E_a = k_a/2 (l - L_rest)^2,                  N = k_a (l - L_rest)
  bending   E_b = k_b (a_i.a_i + a_j.a_j) + k_c a_i.a_j   (both planes; Euler-Bernoulli
            k_c = k_b = 2EI/L, Timoshenko see calibrate.bending_pair)
  torsion   E_t = k_t/2 ((theta_j - theta_i).n0)^2
Forces and moments are minus the exact gradient of E_a + E_b + E_t (so velocity Verlet
conserves energy): with S = M_i + M_j, M_i = 2 k_b a_i + k_c a_j, M_j = k_c a_i + 2 k_b a_j,
  F_j = -N n + (I - n n^T)(S x n0)/l,  F_i = -F_j,
moments -M_i + T on i and -M_j - T on j, with T = k_t ((theta_j - theta_i).n0) n0.
No transcendental function per beam but one square root. Rotations enter linearly, so in
the (rare) large-rotation regime the frame is approximate; forces stay the exact gradient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class BeamSet3:
    i: np.ndarray
    j: np.ndarray
    d0: np.ndarray  # (nb, 3) reference vectors
    ka: np.ndarray  # (nb,) axial stiffness, N/m
    kb: np.ndarray  # (nb,) bending stiffness 2EI/L0, N m
    kt: np.ndarray  # (nb,) torsional stiffness GJ/L0, N m
    n_particles: int
    kc: np.ndarray = None  # (nb,) bending coupling (Euler-Bernoulli: = kb)

    def __post_init__(self):
        self.n0 = self.d0 / np.linalg.norm(self.d0, axis=1)[:, None]
        if self.kc is None:
            self.kc = self.kb


def _scatter(b: BeamSet3):
    """Cached sparse incidence matrices (particles x beams): one sparse product scatters all
    three components (4-5x faster than a bincount per component)."""
    if getattr(b, "_A", None) is None:
        import scipy.sparse as sp

        nb, n = len(b.i), b.n_particles
        e = np.arange(nb)
        Ai = sp.csr_matrix((np.ones(nb), (b.i, e)), shape=(n, nb))
        Aj = sp.csr_matrix((np.ones(nb), (b.j, e)), shape=(n, nb))
        b._A = (Ai, Aj, (Aj - Ai).tocsr())
        b._n0 = [np.ascontiguousarray(b.n0[:, k]) for k in range(3)]
    return b._A


def beam_forces3(b: BeamSet3, x: np.ndarray, theta: np.ndarray, rest: np.ndarray):
    """(forces (n, 3), moments (n, 3), elastic energy). Component arrays throughout (the
    kernel is memory-bound), sparse products for the scatter."""
    Ai, Aj, D = _scatter(b)
    n0x, n0y, n0z = b._n0
    I, J = b.i, b.j
    X = [np.ascontiguousarray(x[:, k]) for k in range(3)]
    T = [np.ascontiguousarray(theta[:, k]) for k in range(3)]
    dx, dy, dz = (np.take(X[k], J) - np.take(X[k], I) for k in range(3))
    l = np.sqrt(dx * dx + dy * dy + dz * dz)
    il = 1.0 / l
    nx, ny, nz = dx * il, dy * il, dz * il
    # chord rotation beta = n0 x n, end rotations phi = theta - beta, bending parts a = P phi
    bx, by, bz = n0y * nz - n0z * ny, n0z * nx - n0x * nz, n0x * ny - n0y * nx
    tix, tiy, tiz = (np.take(T[k], I) for k in range(3))
    tjx, tjy, tjz = (np.take(T[k], J) for k in range(3))
    pix, piy, piz = tix - bx, tiy - by, tiz - bz
    pjx, pjy, pjz = tjx - bx, tjy - by, tjz - bz
    si = pix * n0x + piy * n0y + piz * n0z
    sj = pjx * n0x + pjy * n0y + pjz * n0z
    aix, aiy, aiz = pix - si * n0x, piy - si * n0y, piz - si * n0z
    ajx, ajy, ajz = pjx - sj * n0x, pjy - sj * n0y, pjz - sj * n0z
    kb2, kc = 2.0 * b.kb, b.kc
    Mi = np.column_stack([kb2 * aix + kc * ajx, kb2 * aiy + kc * ajy, kb2 * aiz + kc * ajz])
    Mj = np.column_stack([kc * aix + kb2 * ajx, kc * aiy + kb2 * ajy, kc * aiz + kb2 * ajz])
    twist = (tjx - tix) * n0x + (tjy - tiy) * n0y + (tjz - tiz) * n0z
    tw = b.kt * twist
    Tn = np.column_stack([tw * n0x, tw * n0y, tw * n0z])  # dE_t/dtheta_j = -dE_t/dtheta_i
    S = Mi + Mj
    wx = S[:, 1] * n0z - S[:, 2] * n0y
    wy = S[:, 2] * n0x - S[:, 0] * n0z
    wz = S[:, 0] * n0y - S[:, 1] * n0x
    wn = wx * nx + wy * ny + wz * nz
    stretch = l - rest
    N = b.ka * stretch
    Fj = np.column_stack(
        [(wx - wn * nx) * il - N * nx, (wy - wn * ny) * il - N * ny, (wz - wn * nz) * il - N * nz]
    )
    F = D @ Fj
    Mom = Ai @ (Tn - Mi) - Aj @ (Mj + Tn)
    energy = (
        0.5 * float(np.dot(b.ka, stretch * stretch))
        + float(np.dot(b.kb, aix * aix + aiy * aiy + aiz * aiz + ajx * ajx + ajy * ajy + ajz * ajz))
        + float(np.dot(kc, aix * ajx + aiy * ajy + aiz * ajz))
        + 0.5 * float(np.dot(b.kt, twist * twist))
    )
    return F, Mom, energy


def stiffness_fd(b: BeamSet3, x0: np.ndarray, h: float | None = None):
    """Linearised stiffness at the reference (dofs u_x, u_y, u_z, theta_x, theta_y, theta_z per
    particle), sparse, by central differences of the exact force kernel: columns are probed
    in groups of particles that share no beam (greedy colouring), so the cost is a few dozen
    force evaluations whatever the lattice size."""
    import scipy.sparse as sp

    nP = b.n_particles
    rest = np.linalg.norm(b.d0, axis=1)
    h = h or 1e-7 * float(rest.min())
    colour = _colouring(b.i, b.j, nP)
    rows, cols, vals = [], [], []
    theta0 = np.zeros((nP, 3))
    for c in range(colour.max() + 1):
        group = np.flatnonzero(colour == c)
        # every row touched by one probed particle belongs to it (distance-2 colouring)
        owner = _owner_of_rows(b, group, nP)
        touched = np.flatnonzero(owner >= 0)
        for dof in range(6):
            step = h if dof < 3 else h / rest.min()
            xp, xm = x0.copy(), x0.copy()
            tp, tm = theta0.copy(), theta0.copy()
            plus, minus = (xp, xm) if dof < 3 else (tp, tm)
            plus[group, dof % 3] += step
            minus[group, dof % 3] -= step
            Fp, Mp, _ = beam_forces3(b, xp, tp, rest)
            Fm, Mm, _ = beam_forces3(b, xm, tm, rest)
            col = -np.hstack([Fp - Fm, Mp - Mm]) / (2 * step)  # K = -dF/du
            block = col[touched]
            nz = block != 0.0
            rows.append((6 * touched[:, None] + np.arange(6))[nz])
            cols.append(np.broadcast_to((6 * owner[touched] + dof)[:, None], block.shape)[nz])
            vals.append(block[nz])
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(6 * nP, 6 * nP)
    )


def _colouring(i, j, n):
    """Distance-2 greedy colouring: particles of one colour share no neighbour."""
    import scipy.sparse as sp

    A = sp.csr_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(n, n))
    A = (A + sp.identity(n)).tocsr()
    A2 = (A @ A).tocsr()
    colour = -np.ones(n, dtype=np.int64)
    for p in range(n):
        nb = A2.indices[A2.indptr[p] : A2.indptr[p + 1]]
        used = set(colour[nb][colour[nb] >= 0].tolist())
        c = 0
        while c in used:
            c += 1
        colour[p] = c
    return colour


def _owner_of_rows(b, group, n):
    """For each particle, the probed particle of ``group`` it is (or neighbours), else -1."""
    owner = -np.ones(n, dtype=np.int64)
    owner[group] = group
    mark = np.zeros(n, bool)
    mark[group] = True
    sel = mark[b.i]
    owner[b.j[sel]] = b.i[sel]
    sel = mark[b.j]
    owner[b.i[sel]] = b.j[sel]
    return owner
