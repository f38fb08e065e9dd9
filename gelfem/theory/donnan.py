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
    c_gel: tuple[float, ...]  # mol/m^3, one per mobile species
    c_bath: tuple[float, ...]
    z: tuple[int, ...]
    y: float  # Donnan potential in units of RT/F (gel minus bath)
    potential: float  # V
    osmotic_pressure: float  # Pa, RT sum(c_gel - c_bath)
    debye_gel: float  # m
    debye_bath: float  # m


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


def donnan_state(
    z,
    c_bath,
    fixed_charge: float,
    z_fixed: int = -1,
    temperature: float = 293.0,
    relative_permittivity: float = 80.0,
) -> DonnanState:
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
        c_gel=c_gel,
        c_bath=c_bath,
        z=z,
        y=y,
        potential=y * thermal_voltage(temperature),
        osmotic_pressure=rt * sum(cg - cb for cg, cb in zip(c_gel, c_bath)),
        debye_gel=debye_length(_ionic_strength(z, c_gel), temperature, relative_permittivity),
        debye_bath=debye_length(_ionic_strength(z, c_bath), temperature, relative_permittivity),
    )


def donnan_1to1(salt: float, fixed_charge: float) -> tuple[float, float]:
    """Closed form for a 1:1 salt and fixed anions: (c+, c-) in the gel, cancellation-free."""
    root = math.sqrt(fixed_charge**2 + 4 * salt**2)
    c_minus = 2 * salt**2 / (root + fixed_charge)
    return c_minus + fixed_charge, c_minus


def osmotic_pressure(c_gel, c_bath, temperature: float) -> float:
    """RT sum(c_gel - c_bath), Pa."""
    return GAS_CONSTANT * temperature * float(np.sum(np.asarray(c_gel) - np.asarray(c_bath)))


def salt_stoichiometry(species) -> tuple[float, ...]:
    """Ions per formula unit of the bath salt, one per species.

    A species' own ``stoichiometry`` (scene key ``species[i].stoichiometry``) is used when
    given (then every species needs one); otherwise the scene must hold one binary salt, one
    cation of valence z+ and one anion of valence z-, whose formula unit carries
    |z-|/g cations and z+/g anions, g = gcd(z+, |z-|): CaCl2 = 1 Ca2+ + 2 Cl-, Na2SO4 =
    2 Na+ + 1 SO4 2-, MgSO4 = 1 + 1. Raises ValueError naming the species otherwise."""
    given = [getattr(sp, "stoichiometry", None) for sp in species]
    if any(n is not None for n in given):
        missing = [sp.name for sp, n in zip(species, given) if n is None]
        if missing:
            raise ValueError(
                f"species.stoichiometry: give it for every species or none (missing for {', '.join(missing)})"
            )
        return tuple(float(n) for n in given)
    if len(species) == 1:  # one species alone (a test level): salt is its concentration
        return (1.0,)
    cations = [sp for sp in species if sp.z > 0]
    anions = [sp for sp in species if sp.z < 0]
    if len(cations) != 1 or len(anions) != 1:
        names = ", ".join(getattr(sp, "name", str(sp.z)) for sp in species)
        raise ValueError(
            f"species.stoichiometry: the bath of {names} is not one binary salt; "
            "give every species its ions per formula unit (stoichiometry)"
        )
    zp, zm = cations[0].z, -anions[0].z
    g = math.gcd(zp, zm)
    return tuple(float(zm // g if sp.z > 0 else zp // g) for sp in species)


def bath_concentrations(species, salt: float) -> tuple[float, ...]:
    """Bath concentrations (mol/m^3) of the scene's species for ``salt`` mol/m^3 of the
    salt's formula unit: c_a = n_a salt with n_a from :func:`salt_stoichiometry`
    (1 mM CaCl2 is 1 mM Ca2+ and 2 mM Cl-; a 1:1 salt gives c = salt for both ions)."""
    return tuple(n * salt for n in salt_stoichiometry(species))


def bath_line(species, salt: float) -> str:
    """'Ca 1 mM, Cl 2 mM': the bath ions derived from a salt level, for the run log."""
    return ", ".join(f"{sp.name} {c:.6g} mM" for sp, c in zip(species, bath_concentrations(species, salt)))


def donnan_y_array(z, c_bath, fixed: np.ndarray, z_fixed: int = -1) -> np.ndarray:
    """Vectorised :func:`donnan_potential_y` for many fixed charges (same bath): bisection on
    the monotone electroneutrality residual to full double precision (numpy only)."""
    z = np.asarray(z, float)[:, None]
    cb = np.asarray(c_bath, float)[:, None]
    rho = z_fixed * np.atleast_1d(np.asarray(fixed, float))[None, :]
    scale = float(np.sum(np.abs(z) * cb))

    def f(y):
        return (np.sum(z * cb * np.exp(-z * y), axis=0) + rho[0]) / scale

    lo = np.full(rho.shape[1], -1.0)
    hi = np.full(rho.shape[1], 1.0)
    for _ in range(80):  # expand: f(lo) > 0 > f(hi)
        bad_lo, bad_hi = f(lo) <= 0, f(hi) >= 0
        if not (bad_lo.any() or bad_hi.any()):
            break
        lo = np.where(bad_lo, 2 * lo, lo)
        hi = np.where(bad_hi, 2 * hi, hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        pos = f(mid) > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
        if np.all(hi - lo <= 4e-16 * np.maximum(np.abs(mid), 1e-300)):
            break
    return 0.5 * (lo + hi)
