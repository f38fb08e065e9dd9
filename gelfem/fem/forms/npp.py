"""Nernst-Planck-Poisson residuals in nondimensional form (pure functions of UFL objects).

    d_t c_a = div( D_a (grad c_a + z_a c_a grad phi) )      for each mobile species a
    -ell^2 lap phi = sum_a z_a c_a + z_fix c_fix

Variables: ``log`` (u_a = ln c_a, c_a = exp(u_a) > 0 always) or ``concentration`` (u_a = c_a).
The mesh stays in metres; gradients are scaled by the reference length (grad~ = L grad) and
the measure by L^-d, which is the nondimensional problem on the unit-scaled domain.
Mass and charge terms may use vertex quadrature (lumping), which keeps the discrete Donnan
balance exact at interface nodes.

On a deforming domain (chemo-electro-mechanical model) every form is the pull-back to the
reference configuration: with J = det F and K = J C^-1 (C = F^T F), fluxes become K grad,
amounts J c, and the fixed charge J c_A = c_A0 stays the reference value. ``Pullback(None,
None)`` (the default) is the fixed domain.
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class NPPData:
    z: tuple[int, ...]  # valences of the mobile species
    D: tuple[float, ...]  # nondimensional diffusivities D_a / D_ref
    ell2: float  # eps RT / (F^2 c_ref L^2)
    length: float  # L (m), for the gradient scaling
    dim: int
    variable: str = "log"
    z_fixed: int = -1


@dataclass(frozen=True)
class Pullback:
    J: object = None  # det F (UFL), None on a fixed domain
    K: object = None  # J C^-1 (UFL), None on a fixed domain

    def amount(self, c):
        return c if self.J is None else self.J * c

    def flux(self, f):
        return f if self.K is None else ufl.dot(self.K, f)


FIXED = Pullback()


def concentration(u, variable: str):
    return ufl.exp(u) if variable == "log" else u


def flux(u, phi, z: int, variable: str, grad):
    """Minus the nondimensional flux per unit D: c (grad ln c + z grad phi); ``phi = None``:
    no potential (plain diffusion)."""
    if phi is None:
        return ufl.exp(u) * grad(u) if variable == "log" else grad(u)
    if variable == "log":
        return ufl.exp(u) * (grad(u) + z * grad(phi))
    return grad(u) + z * u * grad(phi)


def _grad(data: NPPData):
    L = data.length
    return lambda f: L * ufl.grad(f)


def measures(mesh, cell_tags, data: NPPData, lumped: bool, degree: int, highest: int | None = None):
    """(dx, dx for mass/charge terms), both scaled by L^-d, with gel cells tagged 1.
    ``degree``: the transport fields' (lumping is for P1); ``highest``: the highest degree
    of any field (a P2 displacement: its stiffness needs 2 x 2, or Q2 cells keep
    hourglass modes), default ``degree``."""
    from ... import compat

    md = compat.lumped_metadata(compat.cell_name(mesh)) if (lumped and degree == 1) else {}
    # P1/P2 with smooth exp(u) coefficients: 2p is plenty (UFL's estimate for exp is far higher)
    q = 2 * max(degree, highest or degree)
    dx = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags, metadata={"quadrature_degree": q})
    dxl = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags, metadata=md)
    return dx, dxl, data.length ** (-data.dim)


def charge(cs, fixed, data: NPPData, pb: Pullback = FIXED):
    """Charge density (times J on a deforming domain; the fixed charge is per reference
    volume already)."""
    return pb.amount(sum(z * c for z, c in zip(data.z, cs))) + data.z_fixed * fixed


def poisson(phi, cs, fixed, w, data: NPPData, dx, dxl, source=None, pb: Pullback = FIXED):
    grad = _grad(data)
    r = data.ell2 * ufl.inner(pb.flux(grad(phi)), grad(w)) * dx - charge(cs, fixed, data, pb) * w * dxl
    if source is not None:
        r -= source * w * dx
    return r


def diffusion(u, phi, v, z: int, D, data: NPPData, dx, pb: Pullback = FIXED):
    """Nernst-Planck flux term of one species: D (K) c (grad ln c + z grad phi) . grad v."""
    grad = _grad(data)
    return D * ufl.inner(pb.flux(flux(u, phi, z, data.variable, grad)), grad(v)) * dx


def slab_mass(i: int, amounts, amount_old, slab):
    """dG(q) time derivative of one species at temporal node i, in conservative form:
    the amounts (J) c at the nodes ``amounts[k]`` and at the slab start ``amount_old``."""
    q = slab.q
    mass = -slab.start_values[i] * amount_old
    if i == q:
        mass += amounts[q]
    for k in range(q + 1):
        mass -= slab.weights[k] * slab.derivative[i, k] * amounts[k]
    return mass
