"""Donnan equilibrium of a charged gel with a bath of mobile ions of any valence.

In the gel every mobile species obeys c_a = c_a,bath exp(-z_a y) (equal electrochemical
potential, y = F psi_D / RT), and the gel is electroneutral:
    sum_a z_a c_a,bath exp(-z_a y) + z_fix c_fix = 0.
The left side falls strictly with y, so a bracketed root (Brent) always finds the one y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..units import GAS_CONSTANT, debye_length, thermal_voltage


@dataclass(frozen=True)
class DonnanState:
    c_gel: tuple[float, ...]      # mol/m^3, one per mobile species
    c_bath: tuple[float, ...]
    z: tuple[int, ...]
    y: float                      # Donnan potential in units of RT/F (gel minus bath)
    potential: float              # V
    osmotic_pressure: float       # Pa, RT sum(c_gel - c_bath)
    debye_gel: float              # m
    debye_bath: float             # m


def _ionic_strength(z, c) -> float:
    return 0.5 * float(np.sum(np.asarray(z, float) ** 2 * np.asarray(c, float)))


def donnan_potential_y(z, c_bath, fixed_density: float) -> float:
    """y solving sum z c_b exp(-z y) = -fixed_density (fixed_density = z_fix c_fix, signed)."""
    z = np.asarray(z, float)
    cb = np.asarray(c_bath, float)
    if fixed_density == 0.0:
        return 0.0
    scale = float(np.sum(np.abs(z) * cb))

    def f(y):  # scaled electroneutrality, falls with y
        return (float(np.sum(z * cb * np.exp(-z * y))) + fixed_density) / scale

    # expand a bracket from 0 in the direction of the root
    step = 1.0 if f(0.0) > 0 else -1.0
    a, b = 0.0, step
    while f(b) * step > 0:
        a, b = b, 2 * b
        if abs(b) > 1e4:
            raise ValueError("Donnan potential: no root within |y| < 1e4")
    lo, hi = sorted((a, b))
    return brentq(f, lo, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)


def donnan_state(z, c_bath, fixed_charge: float, z_fixed: int = -1, temperature: float = 293.0,
                 relative_permittivity: float = 80.0) -> DonnanState:
    """Donnan equilibrium for mobile species (valences z, bath concentrations c_bath, mol/m^3)
    and a fixed charge of concentration fixed_charge >= 0 and valence z_fixed."""
    z = tuple(int(v) for v in z)
    c_bath = tuple(float(v) for v in c_bath)
    if len(z) != len(c_bath):
        raise ValueError("donnan_state: z and c_bath need one entry per species")
    if any(c < 0 for c in c_bath) or fixed_charge < 0:
        raise ValueError("donnan_state: concentrations must be >= 0")
    net_bath = sum(zi * ci for zi, ci in zip(z, c_bath))
    if abs(net_bath) > 1e-12 * max(sum(abs(zi) * ci for zi, ci in zip(z, c_bath)), 1e-300):
        raise ValueError(f"donnan_state: bath is not electroneutral (sum z c = {net_bath})")
    y = donnan_potential_y(z, c_bath, z_fixed * fixed_charge)
    c_gel = tuple(cb * math.exp(-zi * y) for zi, cb in zip(z, c_bath))
    rt = GAS_CONSTANT * temperature
    return DonnanState(
        c_gel=c_gel, c_bath=c_bath, z=z, y=y, potential=y * thermal_voltage(temperature),
        osmotic_pressure=rt * sum(cg - cb for cg, cb in zip(c_gel, c_bath)),
        debye_gel=debye_length(_ionic_strength(z, c_gel), temperature, relative_permittivity),
        debye_bath=debye_length(_ionic_strength(z, c_bath), temperature, relative_permittivity))


def donnan_1to1(salt: float, fixed_charge: float) -> tuple[float, float]:
    """Closed form for a 1:1 salt and fixed anions: (c+, c-) in the gel, cancellation-free."""
    root = math.sqrt(fixed_charge**2 + 4 * salt**2)
    c_minus = 2 * salt**2 / (root + fixed_charge)
    return c_minus + fixed_charge, c_minus


def osmotic_pressure(c_gel, c_bath, temperature: float) -> float:
    """RT sum(c_gel - c_bath), Pa."""
    return GAS_CONSTANT * temperature * float(np.sum(np.asarray(c_gel) - np.asarray(c_bath)))


def bath_concentrations(species, salt: float) -> tuple[float, ...]:
    """Bath concentrations (mol/m^3) of the scene's species for a salt level ``salt``.

    Each sign of charge carries ``salt`` equivalents, split equally over the species of that
    sign: c_a = salt / (|z_a| n_sign). A 1:1 salt gives c = salt for both ions."""
    n_pos = sum(1 for sp in species if sp.z > 0)
    n_neg = sum(1 for sp in species if sp.z < 0)
    return tuple(salt / (abs(sp.z) * (n_pos if sp.z > 0 else n_neg)) for sp in species)
