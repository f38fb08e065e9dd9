"""Spectrally equivalent approximation of the potential's Schur complement in the slab
Jacobian of Nernst-Planck-Poisson (pure functions of UFL objects; fields by name).

Eliminating the concentrations from one temporal node of the linearised slab system (mass M,
lumped; stiffness K; Radau weight w; nondimensional slab length dt) leaves, per species a,
    S = ell^2 K + sum_a z_a^2 M [M + w dt D_a K_a]^-1 w dt D_a K_{c_a}
(K_a: diffusion of species a, K_{c_a}: the same weighted by c_a). S is ell^2 K plus the
harmonic combination of a mass term and a conductivity Laplacian, so
    S^-1 ~ P_screened^-1 + P_conductive^-1,
    P_screened   = ell^2 K + sum_a z_a^2 M_{c_a}       (the linearised Poisson-Boltzmann operator)
    P_conductive = w dt sum_a z_a^2 D_a K_{c_a}        (the ionic conductivity)
within a factor 2 for every mode: where w dt D K >> M (short waves, the Debye-layer cells,
long slabs) S is the screened Poisson operator, where it is << M (long waves, short slabs) S is
the conductivity Laplacian. Both are symmetric positive definite Laplacians, each
preconditioned by algebraic multigrid. The steady (equilibrium) problem is the limit
dt -> infinity: P_screened alone. The same forms serve the log and the concentration
variable (S does not depend on how c is parametrised).
"""

from __future__ import annotations

import ufl

from ..forms.npp import _grad


def potential_schur_forms(prob, Us, trial, test, m, weights=None, dt=None):
    """(P_screened, P_conductive or None) as bilinear UFL forms on the slab (or steady)
    space. ``Us[j]``: the state at temporal node j split by field name; ``trial[j]``,
    ``test[j]``: trial and test functions of node j split by name; ``m``: the measures;
    ``weights``/``dt``: Radau weights and slab length (None for the steady problem)."""
    data = prob.data
    grad = _grad(data)
    screened, conductive = 0, 0
    for j, U in enumerate(Us):
        pb = prob.pullback(U)
        cs = prob.concentrations(U)
        dphi, v = trial[j]["phi"], test[j]["phi"]
        stiff = ufl.inner(pb.flux(grad(dphi)), grad(v))
        screened += data.ell2 * stiff * m.dx
        screened += sum(z * z * pb.amount(c) for z, c in zip(data.z, cs)) * dphi * v * m.dxl
        if dt is not None:
            sigma = sum(z * z * Da * c for z, Da, c in zip(data.z, data.D, cs)) * prob.D_field
            conductive += dt * weights[j] * sigma * stiff * m.dx
    return m.scale * screened, (m.scale * conductive if dt is not None else None)
