"""Gel free energy (Flory-Rehner network + Flory-Huggins mixing) and equilibrium swelling.

The *prepared* state (polymer fraction phi_p) is stress free. The scene's gel geometry and
fixed charge c_A0 describe the gel equilibrated in the initial bath, reached from the
prepared state by an isotropic prestretch lambda_0. All field models take that equilibrated
state as their reference configuration, so nothing moves before the bath changes.

Energy per unit reference (equilibrated) volume, with F the deformation from the reference
(3x3; plane problems pad with 1), I1 = tr(F^T F), J = det F, and totals from the prepared state
I1_t = lambda_0^2 I1, J_t = lambda_0^3 J, phi = phi_p / J_t:
    W = lambda_0^-3 [ W_network(I1_t, J_t)
                      + RT/v1 ((J_t - phi_p) ln(1 - phi_p/J_t) + chi phi_p (1 - phi_p/J_t)) ]
with the network (``gel.network``):
    "neo-hookean"   W_network = G/2 (I1_t - 3 - 2 ln J_t)   compressible neo-Hookean (Hong, Suo et
                    al.): the prepared state is stress free without the solvent;
    "flory-rehner"  W_network = G/2 (I1_t - 3 - ln J_t)     Flory's affine network (Flory 1953,
                    ch. XIII: Delta F_el = kT nu/2 (ax^2 + ay^2 + az^2 - 3 - ln(ax ay az))),
                    whose entropy of cross-link positions gives ln J the coefficient 1 (not 2):
                    the dry network alone pulls with G/2 at J_t = 1.
The Cauchy stress of a principal stretch lambda_i (total) is (1/J_t) lambda_i dW/dlambda_i:
    G (lambda_i^2 - 1) / J_t  or  G (lambda_i^2 - 1/2) / J_t,  + RT/v1 (ln(1 - phi) + phi + chi phi^2).
Ions add the osmotic pressure pi = RT sum(c - c_bath) (the general-valence Donnan state here,
local fields in the FE model). ``gel_energy`` is written once for numpy and UFL alike (pass
``log``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..units import GAS_CONSTANT
from .donnan import bath_concentrations, donnan_state

# coefficient of ln J_t in the bracket of the network energy G/2 (I1_t - 3 - k ln J_t)
NETWORKS = {"neo-hookean": 2.0, "flory-rehner": 1.0}


class NoEquilibrium(ValueError):
    """No swelling equilibrium: the network cannot hold the osmotic pressure."""


@dataclass(frozen=True)
class Material:
    shear_modulus: float  # Pa, network G of the prepared state
    chi: float
    polymer_fraction: float  # phi_p of the prepared state
    solvent_molar_volume: float  # m^3/mol
    temperature: float
    network: str = "neo-hookean"  # key of NETWORKS

    @classmethod
    def from_scene(cls, scene) -> "Material":
        g = scene.gel
        return cls(
            g.shear_modulus,
            g.chi,
            g.polymer_fraction,
            g.solvent_molar_volume,
            scene.physics.temperature,
            getattr(g, "network", "neo-hookean"),
        )


@dataclass(frozen=True)
class BathIons:
    """Mobile ions of the bath: valences and concentrations (mol/m^3) before t = 0 (the
    reference state's bath) and after."""

    z: tuple[int, ...]
    initial: tuple[float, ...]
    final: tuple[float, ...]

    @classmethod
    def from_scene(cls, scene, salt: float | None = None) -> "BathIons":
        """The scene's species in its initial bath and in ``salt`` (default bath.salt) mol/m^3
        of the salt's formula unit."""
        salt = scene.bath.salt if salt is None else salt
        return cls(
            tuple(sp.z for sp in scene.species),
            bath_concentrations(scene.species, scene.bath.salt_initial),
            bath_concentrations(scene.species, salt),
        )


def gel_energy(I1, J, mat: Material, prestretch: float, log=np.log):
    """Network + mixing free energy per reference volume (Pa); numpy or UFL expressions."""
    l0 = prestretch
    I1t, Jt = l0**2 * I1, l0**3 * J
    phip = mat.polymer_fraction
    network = 0.5 * mat.shear_modulus * (I1t - 3.0 - NETWORKS[mat.network] * log(Jt))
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


def _solve_stretch(residual, what: str, step: float = 0.05, limit: float = 8.0) -> float:
    """The first root of residual(ln lam) met going from lam = 1 towards it, the stable one
    (the stress rises with stretch through it). A gel with a loop in its stress (small G,
    near its volume transition) has two roots close together, the stable and the unstable
    one: a bracket doubled from lam = 1 stepped over both (G = 3 kPa: the roots at ln lam =
    0.523 and 0.590, the residual's peak 2 Pa). So the residual is scanned at ``step`` in
    ln lam and, where it peaks below zero between scan points, its maximum is found before
    the scan goes on."""
    f0 = residual(0.0)
    if f0 == 0.0:
        return 1.0
    d = 1.0 if f0 < 0 else -1.0  # the way to the stable root

    def h(u):  # negative before the root, at least 0 from it on
        value = residual(d * u) * (-1.0 if f0 > 0 else 1.0)
        return value if math.isfinite(value) else -math.inf

    lo, hi = _bracket_first_root(h, step, limit)
    if hi is None:
        raise NoEquilibrium(f"{what}: no swelling equilibrium (the network cannot hold the osmotic pressure)")
    a, b = sorted((d * lo, d * hi))
    return math.exp(brentq(residual, a, b, xtol=1e-15, rtol=1e-15, maxiter=300))


def _bracket_first_root(h, step: float, limit: float) -> tuple[float, float | None]:
    """(u_lo, u_hi) with h(u_lo) < 0 <= h(u_hi), the first sign change of h on u >= 0 (h(0) <
    0), with a peak between scan points searched for its maximum; (u, None) when there is none
    up to ``limit`` or h leaves its domain (-inf)."""
    from scipy.optimize import minimize_scalar

    u = [0.0, step]
    f = [h(0.0), h(step)]
    while f[-1] < 0:
        if f[-1] == -math.inf or u[-1] > limit:
            return u[-1], None
        if len(f) >= 3 and f[-2] > max(f[-3], f[-1]):  # a peak in (u[-3], u[-1])
            peak = minimize_scalar(
                lambda x: -h(x), bounds=(u[-3], u[-1]), method="bounded", options={"xatol": 1e-12}
            )
            if -peak.fun >= 0:
                return u[-3], float(peak.x)
        u.append(u[-1] + step)
        f.append(h(u[-1]))
    return u[-2], u[-1]


def ionic_pressure(z, c_bath, fixed_charge: float, temperature: float) -> float:
    """Donnan osmotic pressure difference (Pa) of a gel with fixed anions ``fixed_charge`` in a
    bath of mobile ions of any valences ``z`` at ``c_bath`` (mol/m^3)."""
    return donnan_state(z, c_bath, fixed_charge, temperature=temperature).osmotic_pressure


def prestretch(mat: Material, fixed_charge: float, ions: BathIons) -> float:
    """lambda_0: isotropic stretch from the prepared state to equilibrium in the initial bath."""
    target = ionic_pressure(ions.z, ions.initial, fixed_charge, mat.temperature)

    def residual(s):
        return free_stress(math.exp(s), 3, mat, 1.0) - target

    return _solve_stretch(residual, "gel prestretch (initial bath)")


def equilibrium_stretch(
    mat: Material, fixed_charge: float, ions: BathIons, dim: int = 3, dilute: bool = True
) -> float:
    """Stretch lambda (relative to the equilibrated reference) of each of ``dim`` free
    directions at equilibrium with the final bath; the fixed charge dilutes as c_A0/lam^dim."""
    l0 = prestretch(mat, fixed_charge, ions)

    def residual(s):
        lam = math.exp(s)
        ca = fixed_charge / lam**dim if dilute else fixed_charge
        return free_stress(lam, dim, mat, l0) - ionic_pressure(ions.z, ions.final, ca, mat.temperature)

    return _solve_stretch(residual, "equilibrium swelling (final bath)")


def swelling_ratio(
    mat: Material, fixed_charge: float, ions: BathIons, dim: int = 3, dilute: bool = True
) -> float:
    """Q = V/V0 relative to the gel equilibrated in the initial bath."""
    return equilibrium_stretch(mat, fixed_charge, ions, dim, dilute) ** dim


def neutral_swelling_ratio(mat: Material, fixed_charge: float, ions: BathIons, dim: int = 3) -> float:
    """The high-salt limit: the same network with no ionic pressure (V/V0 of the reference)."""
    l0 = prestretch(mat, fixed_charge, ions)
    lam = _solve_stretch(lambda s: free_stress(math.exp(s), dim, mat, l0), "neutral swelling")
    return lam**dim


def check_equilibrium(scene, dilute: bool = True) -> None:
    """Raise NoEquilibrium with one line naming the keys that would change it, when the
    scene's gel has no swelling equilibrium in its initial or final bath (free swelling in
    the scene's dimension; ``dilute``: the fixed charge diluted by the swelling)."""
    mat = Material.from_scene(scene)
    ions = BathIons.from_scene(scene)
    try:
        equilibrium_stretch(mat, scene.gel.fixed_charge, ions, scene.geometry.dim, dilute)
    except NoEquilibrium as err:
        raise NoEquilibrium(
            f"gel.shear_modulus, gel.fixed_charge, bath.salt: {err} with G = "
            f"{mat.shear_modulus:g} Pa ({mat.network}), c_A0 = {scene.gel.fixed_charge:g} mol/m^3, "
            f"salt {scene.bath.salt_initial:g} -> {scene.bath.salt:g} mol/m^3; raise "
            "gel.shear_modulus, lower gel.fixed_charge or raise bath.salt / bath.salt_initial"
        ) from None
