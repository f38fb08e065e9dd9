"""Gel free energy (Flory-Rehner network + Flory-Huggins mixing) and equilibrium swelling.

The *prepared* state (polymer fraction phi_p) is stress free. The scene's gel geometry and
fixed charge c_A0 describe the gel equilibrated in the initial bath, reached from the
prepared state by an isotropic prestretch lambda_0. All field models take that equilibrated
state as their reference configuration, so nothing moves before the bath changes.

Energy per unit reference (equilibrated) volume, with F the deformation from the reference
(3x3; plane problems pad with 1), I1 = tr(F^T F), J = det F, and totals from the prepared state
I1_t = lambda_0^2 I1, J_t = lambda_0^3 J, phi = phi_p / J_t:
    W = lambda_0^-3 [ G/2 (I1_t - 3 - 2 ln J_t)
                      + RT/v1 ((J_t - phi_p) ln(1 - phi_p/J_t) + chi phi_p (1 - phi_p/J_t)) ]
Ions add the osmotic pressure pi = RT sum(c - c_bath) (Donnan here, local fields in the FE
model). ``gel_energy`` is written once for numpy and UFL alike (pass ``log``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..units import GAS_CONSTANT
from .donnan import donnan_state


@dataclass(frozen=True)
class Material:
    shear_modulus: float          # Pa, network G of the prepared state
    chi: float
    polymer_fraction: float       # phi_p of the prepared state
    solvent_molar_volume: float   # m^3/mol
    temperature: float

    @classmethod
    def from_scene(cls, scene) -> "Material":
        g = scene.gel
        return cls(g.shear_modulus, g.chi, g.polymer_fraction, g.solvent_molar_volume,
                   scene.physics.temperature)


def gel_energy(I1, J, mat: Material, prestretch: float, log=np.log):
    """Network + mixing free energy per reference volume (Pa); numpy or UFL expressions."""
    l0 = prestretch
    I1t, Jt = l0**2 * I1, l0**3 * J
    phip = mat.polymer_fraction
    network = 0.5 * mat.shear_modulus * (I1t - 3.0 - 2.0 * log(Jt))
    rt_v = GAS_CONSTANT * mat.temperature / mat.solvent_molar_volume
    mixing = rt_v * ((Jt - phip) * log(1.0 - phip / Jt) + mat.chi * phip * (1.0 - phip / Jt))
    return (network + mixing) / l0**3


def free_stress(lam: float, dim: int, mat: Material, prestretch: float) -> float:
    """Cauchy stress (Pa) in the free directions of an isotropic stretch lam of ``dim``
    directions (the others held), from ``gel_energy`` by a complex-step derivative."""
    h = 1e-30
    lc = lam + 1j * h
    I1 = dim * lc**2 + (3 - dim)
    J = lc**dim
    dW = gel_energy(I1, J, mat, prestretch, log=np.log).imag / h
    return lam * dW / (dim * lam**dim)


def _solve_stretch(residual, what: str) -> float:
    """Root of residual(ln lam) bracketed by expansion from 0 (lam = 1)."""
    f0 = residual(0.0)
    if f0 == 0.0:
        return 1.0
    step = 0.05 if f0 < 0 else -0.05  # stress rises with stretch on the stable branch
    a, b = 0.0, step
    while residual(b) * f0 > 0:
        a, b = b, 2 * b
        if abs(b) > 8:
            raise ValueError(f"{what}: no swelling equilibrium (network too soft for the osmotic "
                             "pressure; raise gel.shear_modulus or lower gel.chi)")
    lo, hi = sorted((a, b))
    return math.exp(brentq(residual, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=300))


def ionic_pressure(salt: float, fixed_charge: float, temperature: float) -> float:
    """Donnan osmotic pressure difference (Pa) of a 1:1 salt bath."""
    return donnan_state((1, -1), (salt, salt), fixed_charge, temperature=temperature).osmotic_pressure


def prestretch(mat: Material, fixed_charge: float, salt_initial: float) -> float:
    """lambda_0: isotropic stretch from the prepared state to equilibrium in the initial bath."""
    target = ionic_pressure(salt_initial, fixed_charge, mat.temperature)

    def residual(s):
        return free_stress(math.exp(s), 3, mat, 1.0) - target

    # the network has a maximum restoring stress; search from lambda = 1 upward only
    return _solve_stretch(residual, "gel prestretch")


def equilibrium_stretch(mat: Material, fixed_charge: float, salt_initial: float, salt: float,
                        dim: int = 3, dilute: bool = True) -> float:
    """Stretch lambda (relative to the equilibrated reference) of each of ``dim`` free
    directions at equilibrium with bath ``salt``; the fixed charge dilutes as c_A0/lam^dim."""
    l0 = prestretch(mat, fixed_charge, salt_initial)

    def residual(s):
        lam = math.exp(s)
        ca = fixed_charge / lam**dim if dilute else fixed_charge
        return free_stress(lam, dim, mat, l0) - ionic_pressure(salt, ca, mat.temperature)

    return _solve_stretch(residual, "equilibrium swelling")


def swelling_ratio(mat: Material, fixed_charge: float, salt_initial: float, salt: float,
                   dim: int = 3, dilute: bool = True) -> float:
    """Q = V/V0 relative to the gel equilibrated in the initial bath."""
    return equilibrium_stretch(mat, fixed_charge, salt_initial, salt, dim, dilute) ** dim


def neutral_swelling_ratio(mat: Material, fixed_charge: float, salt_initial: float,
                           dim: int = 3) -> float:
    """The high-salt limit: the same network with no ionic pressure (V/V0 of the reference)."""
    l0 = prestretch(mat, fixed_charge, salt_initial)
    lam = _solve_stretch(lambda s: free_stress(math.exp(s), dim, mat, l0), "neutral swelling")
    return lam**dim
