"""Electroneutral transport and solvent permeation in nondimensional form (pure UFL functions).

Variables per mobile species a: the electrochemical potential mu_a = ln c~_a + z_a phi
(c~ = c/c_ref, phi = F psi/RT), and the potential phi; so c_a = exp(mu_a - z_a phi) > 0 and
the Nernst-Planck flux is simply -D_a c_a grad mu_a. The potential has no differential
equation: its row is electroneutrality, taken node by node (lumped),
    J sum_a z_a c_a + z_fix c_fix0 = 0          (J = 1 on a fixed domain)
an algebraic equation whose left side falls strictly with phi (derivative -J sum z^2 c), so
every node has one root. On the gel's surface mu_a is the bath's ln c~_a: the nodal root there
is exactly the Donnan state of the bath and the *local* fixed charge (also c_A0/J on a
deforming gel), and at equilibrium (mu uniform) every node is Donnan on any mesh.

Porous-media level (TPM, reference configuration, K = J C^-1): the solvent's chemical
potential relative to the bath, m = (p - RT sum c)/p_ref + sum c~_bath, drives Darcy flow
    d_t J + Div( -k~ K Grad m ) = 0,        k~ = k p_ref / D_ref,
the ions are carried by the solvent and diffuse relative to it,
    d_t (J c_a) + Div( -c_a K (D_a Grad mu_a + k~ Grad m) ) = 0,
and the network balances the pore pressure p~ = m + sum (c~ - c~_bath):
    Div( dW/dF - p~ J F^-T ) = 0.

Time: dG(q) slabs (``dg_time``) in the conservative form for every conserved amount; the
algebraic rows (electroneutrality, balance) at every temporal node, like Poisson elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class ENData:
    z: tuple[int, ...]  # valences of the mobile species
    D: tuple[float, ...]  # D_a / D_ref
    length: float  # L (m): gradients are L grad
    dim: int
    z_fixed: int = -1
    permeability: float = 0.0  # k~ = k p_ref / D_ref (porous-media level)
    carry_ions: bool = True  # ions carried by the solvent (False only to compare with the
    # quasi-static level, whose ions move with the network)


def concentration(mu, phi, z: int):
    return ufl.exp(mu - z * phi)


def grad_of(data: ENData):
    return lambda f: data.length * ufl.grad(f)


def charge_row(cs, fixed, J, data: ENData, w, dxl):
    """Electroneutrality times the test function (lumped): J sum z c + z_fix c_fix0."""
    rho = sum(z * c for z, c in zip(data.z, cs))
    return ((rho if J is None else J * rho) + data.z_fixed * fixed) * w * dxl


@dataclass(frozen=True)
class Conserved:
    """One conserved quantity at one temporal node: amount per reference volume, minus its
    flux (so that the weak form is d_t amount v + flux . grad v), its test function."""

    amount: object
    flux: object
    test: object


def slab_residual(conserved, old_amounts, algebraic, slab, dt, dx, dxl, grad):
    """dG(q) residual. conserved[j][m]: Conserved of quantity m at node j; old_amounts[m]: its
    slab-start amount; algebraic[j]: the algebraic rows (forms) at node j."""
    q = slab.q
    r = 0
    for i in range(q + 1):
        for m, ci in enumerate(conserved[i]):
            mass = -slab.start_values[i] * old_amounts[m]
            if i == q:
                mass += ci.amount
            for k in range(q + 1):
                mass -= slab.weights[k] * slab.derivative[i, k] * conserved[k][m].amount
            r += mass * ci.test * dxl
            r += dt * slab.weights[i] * ufl.inner(ci.flux, grad(ci.test)) * dx
        r += algebraic[i]
    return r


def ion_transport(mus, phi, tests, data: ENData, K=None, J=None, solvent=None):
    """Conserved ions of one copy: amounts J c_a, fluxes c_a K (D_a grad mu_a [+ k~ grad m])."""
    grad = grad_of(data)
    out = []
    for a, (mu, v) in enumerate(zip(mus, tests)):
        c = concentration(mu, phi, data.z[a])
        drive = data.D[a] * grad(mu)
        if solvent is not None and data.carry_ions:
            drive = drive + data.permeability * grad(solvent)
        flux = c * (drive if K is None else ufl.dot(K, drive))
        out.append(Conserved(c if J is None else J * c, flux, v))
    return out


def solvent_flow(m, test, J, K, data: ENData) -> Conserved:
    """Conserved solvent volume: amount J, flux k~ K grad m (Darcy, incompressible parts)."""
    grad = grad_of(data)
    return Conserved(J, data.permeability * ufl.dot(K, grad(m)), test)
