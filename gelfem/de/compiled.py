"""Numba-compiled discrete-element kernels: the formulas of beams.py (2D), beams3d.py (3D) and
truss.py (axial springs only), each as one serial loop over beams that gathers its two
particles, computes the beam and scatters into the particle forces at once (no temporaries:
the numpy kernels are memory-bound on them), plus the fused half-kick/drift of velocity
Verlet. Imported only through kernels.py (this module imports Numba); the numpy kernels stay
the reference: tests require the same forces and Verlet step to 1e-12."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = {"nogil": True, "cache": True, "fastmath": False, "error_model": "numpy"}

# Cephes' rational approximation of atan on |t| <= 0.66 (relative error 1 ulp against libm,
# tested): libm's atan2 took 60% of the 2D kernel's time, and the chord rotations of a
# lattice are small, so nearly every beam takes this branch (atan2 for the others).
_P = (
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
)
_Q = (
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
)
ATAN_BRANCH = 0.66


@njit(**_JIT)
def atan_small(t):
    """atan(t) for |t| <= ATAN_BRANCH."""
    z = t * t
    p = (((_P[0] * z + _P[1]) * z + _P[2]) * z + _P[3]) * z + _P[4]
    q = ((((z + _Q[0]) * z + _Q[1]) * z + _Q[2]) * z + _Q[3]) * z + _Q[4]
    return t + t * (z * p / q)


@njit(**_JIT)
def atan2(y, x):
    """math.atan2(y, x), by atan_small in the cone x > 0, |y| <= 0.66 x."""
    if x > 0.0 and abs(y) <= ATAN_BRANCH * x:
        return atan_small(y / x)
    return math.atan2(y, x)


@njit(**_JIT)
def beam_forces2(I, J, d0, ka, kb, kc, x, theta, rest):
    """2D corotational beams (beams.beam_forces): forces (n, 2), moments (n,), energy."""
    n = x.shape[0]
    F = np.zeros((n, 2))
    M = np.zeros(n)
    e_ax = 0.0
    e_b = 0.0
    for e in range(I.shape[0]):
        i = I[e]
        j = J[e]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        l = math.sqrt(dx * dx + dy * dy)
        d0x = d0[e, 0]
        d0y = d0[e, 1]
        beta = atan2(d0x * dy - d0y * dx, d0x * dx + d0y * dy)
        phi_i = theta[i] - beta
        phi_j = theta[j] - beta
        kb2 = 2.0 * kb[e]
        Mi = kb2 * phi_i + kc[e] * phi_j
        Mj = kb2 * phi_j + kc[e] * phi_i
        stretch = l - rest[e]
        inv_l = 1.0 / l
        S = (Mi + Mj) * inv_l * inv_l
        N = ka[e] * stretch * inv_l
        fx = N * dx + S * dy
        fy = N * dy - S * dx
        F[i, 0] += fx
        F[i, 1] += fy
        F[j, 0] -= fx
        F[j, 1] -= fy
        M[i] -= Mi
        M[j] -= Mj
        e_ax += ka[e] * stretch * stretch
        e_b += kb[e] * (phi_i * phi_i + phi_j * phi_j) + kc[e] * phi_i * phi_j
    return F, M, 0.5 * e_ax + e_b


@njit(**_JIT)
def _bending3(ax, ay, az, bx, by, bz, tix, tiy, tiz, tjx, tjy, tjz, kb2, kce):
    """End moments of a 3D beam from its end rotations t_i, t_j minus the chord's rotation
    b, projected off the axis a: (m_i, m_j, the projected rotations a_i, a_j)."""
    pix, piy, piz = tix - bx, tiy - by, tiz - bz
    pjx, pjy, pjz = tjx - bx, tjy - by, tjz - bz
    si = pix * ax + piy * ay + piz * az
    sj = pjx * ax + pjy * ay + pjz * az
    aix, aiy, aiz = pix - si * ax, piy - si * ay, piz - si * az
    ajx, ajy, ajz = pjx - sj * ax, pjy - sj * ay, pjz - sj * az
    mi = (kb2 * aix + kce * ajx, kb2 * aiy + kce * ajy, kb2 * aiz + kce * ajz)
    mj = (kce * aix + kb2 * ajx, kce * aiy + kb2 * ajy, kce * aiz + kb2 * ajz)
    return mi, mj, (aix, aiy, aiz), (ajx, ajy, ajz)


@njit(**_JIT)
def _scatter3(F, M, i, j, f, t, mi, mj):
    """The force f on j (its opposite on i), the twist moment t and the end moments."""
    F[j, 0] += f[0]
    F[j, 1] += f[1]
    F[j, 2] += f[2]
    F[i, 0] -= f[0]
    F[i, 1] -= f[1]
    F[i, 2] -= f[2]
    M[i, 0] += t[0] - mi[0]
    M[i, 1] += t[1] - mi[1]
    M[i, 2] += t[2] - mi[2]
    M[j, 0] -= mj[0] + t[0]
    M[j, 1] -= mj[1] + t[1]
    M[j, 2] -= mj[2] + t[2]


@njit(**_JIT)
def beam_forces3(I, J, n0, ka, kb, kc, kt, x, theta, rest):
    """3D corotational beams (beams3d.beam_forces3): forces (n, 3), moments (n, 3), energy."""
    n = x.shape[0]
    F = np.zeros((n, 3))
    M = np.zeros((n, 3))
    energy = 0.0
    for e in range(I.shape[0]):
        i, j = I[e], J[e]
        dx, dy, dz = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
        l = math.sqrt(dx * dx + dy * dy + dz * dz)
        il = 1.0 / l
        nx, ny, nz = dx * il, dy * il, dz * il
        ax, ay, az = n0[e, 0], n0[e, 1], n0[e, 2]
        # chord rotation beta = n0 x n, end rotations phi = theta - beta, bending parts P phi
        bx, by, bz = ay * nz - az * ny, az * nx - ax * nz, ax * ny - ay * nx
        kce = kc[e]
        tix, tiy, tiz = theta[i, 0], theta[i, 1], theta[i, 2]
        tjx, tjy, tjz = theta[j, 0], theta[j, 1], theta[j, 2]
        mi, mj, ai, aj = _bending3(ax, ay, az, bx, by, bz, tix, tiy, tiz, tjx, tjy, tjz, 2.0 * kb[e], kce)
        twist = (tjx - tix) * ax + (tjy - tiy) * ay + (tjz - tiz) * az
        tw = kt[e] * twist
        sx, sy, sz = mi[0] + mj[0], mi[1] + mj[1], mi[2] + mj[2]
        wx, wy, wz = sy * az - sz * ay, sz * ax - sx * az, sx * ay - sy * ax
        wn = wx * nx + wy * ny + wz * nz
        stretch = l - rest[e]
        N = ka[e] * stretch
        f = ((wx - wn * nx) * il - N * nx, (wy - wn * ny) * il - N * ny, (wz - wn * nz) * il - N * nz)
        _scatter3(F, M, i, j, f, (tw * ax, tw * ay, tw * az), mi, mj)
        aa = ai[0] * ai[0] + ai[1] * ai[1] + ai[2] * ai[2] + aj[0] * aj[0] + aj[1] * aj[1] + aj[2] * aj[2]
        energy += (
            0.5 * ka[e] * stretch * stretch
            + kb[e] * aa
            + kce * (ai[0] * aj[0] + ai[1] * aj[1] + ai[2] * aj[2])
            + 0.5 * kt[e] * twist * twist
        )
    return F, M, energy


@njit(**_JIT)
def truss_forces2(I, J, ka, x, rest):
    """Axial springs in 2D (truss.truss_forces): forces (n, 2), energy."""
    F = np.zeros((x.shape[0], 2))
    energy = 0.0
    for e in range(I.shape[0]):
        i = I[e]
        j = J[e]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        l = math.sqrt(dx * dx + dy * dy)
        stretch = l - rest[e]
        N = ka[e] * stretch / l
        F[i, 0] += N * dx
        F[i, 1] += N * dy
        F[j, 0] -= N * dx
        F[j, 1] -= N * dy
        energy += ka[e] * stretch * stretch
    return F, 0.5 * energy


@njit(**_JIT)
def truss_forces3(I, J, ka, x, rest):
    """Axial springs in 3D (truss.truss_forces): forces (n, 3), energy."""
    F = np.zeros((x.shape[0], 3))
    energy = 0.0
    for e in range(I.shape[0]):
        i = I[e]
        j = J[e]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        l = math.sqrt(dx * dx + dy * dy + dz * dz)
        stretch = l - rest[e]
        N = ka[e] * stretch / l
        F[i, 0] += N * dx
        F[i, 1] += N * dy
        F[i, 2] += N * dz
        F[j, 0] -= N * dx
        F[j, 1] -= N * dy
        F[j, 2] -= N * dz
        energy += ka[e] * stretch * stretch
    return F, 0.5 * energy


@njit(**_JIT)
def kick(v, F, inv_m, free, half_h, decay):
    """v <- (v + half_h a) decay, a = F / m on the free components (free = 1) and 0 on the
    fixed ones (free = 0), as Integrator._constrain. v, F, free: (n, k); inv_m = 1/m (n,)."""
    for p in range(v.shape[0]):
        s = half_h * inv_m[p]
        for k in range(v.shape[1]):
            v[p, k] = (v[p, k] + s * (F[p, k] * free[p, k])) * decay


@njit(**_JIT)
def kick_drift(v, F, x, inv_m, free, half_h, decay, h):
    """The first half of a velocity-Verlet step: the (damped) kick, then x <- x + h v."""
    for p in range(v.shape[0]):
        s = half_h * inv_m[p]
        for k in range(v.shape[1]):
            vk = (v[p, k] + s * (F[p, k] * free[p, k])) * decay
            v[p, k] = vk
            x[p, k] += h * vk
