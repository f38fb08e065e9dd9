"""Gel mechanics in nondimensional form (pure functions of UFL objects).

Quasi-static balance on the reference configuration (the gel equilibrated in the initial
bath), stresses scaled by p_ref = R T c_ref, displacement by the reference length L:

    Div P = 0 in the gel,   P = dW/dF - pi J F^-T,   pi = sum_a (c_a - c_a,bath)

(``mechanics.maxwell_stress``: P gains J T F^-T, T = eps (E E - |E|^2 I/2) the electric stress)

with W the gel's free energy (``theory.swelling.gel_energy``: Flory-Rehner network + Flory-
Huggins mixing, finite strain), differentiated by ``ufl.diff``. Plane problems are plane
strain (F_zz = 1), 1D is uniaxial. In the bath the displacement is only a mesh motion: a
harmonic extension with a stiffness ``kappa`` far below the gel's, so it carries (almost) no
stress into the gel.
"""

from __future__ import annotations

import ufl

from ...theory.swelling import gel_energy
from .npp import Pullback


def deformation_gradient(d, length: float, dim: int):
    """F = I + Grad d for the nondimensional displacement d = u/L (UFL vector)."""
    return ufl.Identity(dim) + length * ufl.grad(d)


def pullback(F) -> Pullback:
    J = ufl.det(F)
    return Pullback(J, J * ufl.inv(F.T * F))


def network_stress(F, mat, prestretch: float, p_ref: float, dim: int):
    """First Piola stress of the network + mixing energy, per p_ref."""
    Fv = ufl.variable(F)
    I1 = ufl.tr(Fv.T * Fv) + (3 - dim)
    W = gel_energy(I1, ufl.det(Fv), mat, prestretch, log=ufl.ln) / p_ref
    return ufl.diff(W, Fv)


def maxwell_piola(F, phi, ell2: float, length: float):
    """First Piola stress of the electric (Maxwell) stress, per p_ref: J T F^-T with the
    Cauchy T = eps (E E - |E|^2 I / 2) and E = -F^-T Grad psi the current field; per
    p_ref = R T c_ref with psi in R T / F this is ell^2 (e e - |e|^2 I / 2), e = -F^-T L Grad phi."""
    Finv = ufl.inv(F)
    e = -ufl.dot(Finv.T, length * ufl.grad(phi))
    T = ell2 * (ufl.outer(e, e) - 0.5 * ufl.inner(e, e) * ufl.Identity(len(e)))
    return ufl.det(F) * ufl.dot(T, Finv.T)


def gel_balance(F, P_net, pressure, v, length: float, dx_gel):
    """Weak form of Div(P_net - pi J F^-T) = 0 (test function v, nondimensional gradient)."""
    P = P_net - pressure * ufl.det(F) * ufl.inv(F).T
    return ufl.inner(P, length * ufl.grad(v)) * dx_gel


def mesh_motion(d, v, kappa: float, length: float, dx_bath):
    """Harmonic extension of the gel's displacement into the bath."""
    return kappa * ufl.inner(length * ufl.grad(d), length * ufl.grad(v)) * dx_bath


def osmotic_pressure(cs, c_bath):
    """pi / p_ref from the local mobile ion concentrations and the bath's."""
    return sum(c - cb for c, cb in zip(cs, c_bath))
