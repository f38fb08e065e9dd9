"""The coupled DE model: lattice + calibrated beams + particle chemistry + osmotic eigenstretch.

Osmotic load: every particle's ions give Delta pi = RT sum_a (c_a - c_a,bath); the stress-free
stretch lambda* of the gel's network + mixing energy under that pressure (the same
``free_stress`` as the statistical theory, plane strain) sets the beams' rest lengths
L_rest = L0 (lambda*_i + lambda*_j)/2. A uniform lambda* expands a free lattice uniformly
without stress, so the free-swelling equilibrium is the statistical one by construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import SceneError
from ..theory.donnan import donnan_y_array
from ..theory.swelling import BathIons, Material, free_stress, prestretch
from ..units import GAS_CONSTANT
from .beams import BeamSet
from .calibrate import calibrate
from .chemistry import conductance, nernst_planck_step
from .dynamics import Integrator, State, critical_step
from .lattice import Lattice, dual_volumes

DENSITY = 1000.0  # kg/m^3, a water-swollen gel


@dataclass
class DEModel:
    scene: object
    lattice: Lattice
    beams: BeamSet
    integrator: Integrator
    n_fixed: np.ndarray  # fixed-charge moles per particle (per unit thickness)
    stretch_table: tuple  # (pressure, stretch) of free_stress up to its maximum (the bracket)
    youngs: float
    poisson: float
    ions: BathIons  # valences, bath concentrations before and after t = 0
    diffusivity: np.ndarray  # per species, m^2/s
    names: tuple  # species names (outputs)
    material: Material
    prestretch: float


def elastic_constants(scene) -> tuple[float, float]:
    """Small-strain E and nu of the swollen network (neo-Hookean shear modulus G / lambda_0)."""
    mat = Material.from_scene(scene)
    l0 = prestretch(mat, scene.gel.fixed_charge, BathIons.from_scene(scene))
    nu = scene.gel.poisson_ratio
    return 2.0 * (mat.shear_modulus / l0) * (1.0 + nu), nu


def stretch_table(scene, n: int = 4001):
    mat = Material.from_scene(scene)
    l0 = prestretch(mat, scene.gel.fixed_charge, BathIons.from_scene(scene))
    lam = np.linspace(0.5, 4.0, n)
    p = np.array([free_stress(v, scene.geometry.dim, mat, l0) for v in lam])
    # keep the stable (rising) branch
    top = int(np.argmax(p))
    return p[: top + 1], lam[: top + 1]


def boundary_values(ions_z, c_bath, c_fixed: np.ndarray):
    """Donnan state of each interface particle's own fixed charge: (c (species, nb), y (nb))."""
    y = donnan_y_array(ions_z, c_bath, c_fixed)
    z = np.asarray(ions_z, float)[:, None]
    return np.asarray(c_bath, float)[:, None] * np.exp(-z * y[None, :]), y


def eigen_stretch(model: DEModel, ch: "ChemState", c_bath) -> np.ndarray:
    """Per particle, the stretch lambda* at which the network holds the osmotic pressure of its
    own ions *diluted by that stretch* (moles fixed, c = n / (V0 lambda^dim); interface particles
    keep the Donnan value for their diluted fixed charge):
        free_stress(lambda) = RT sum_a (c_a - c_a,bath)(lambda).
    The left side rises and the right side falls with lambda: one root, found by vectorised
    bisection. Taking the dilution into the local balance is what keeps the chemo-mechanical
    coupling from oscillating between swelling and shrinking (a lagged pressure does)."""
    p_tab, lam_tab = model.stretch_table
    V0 = model.lattice.volume0
    RT = GAS_CONSTANT * model.scene.physics.temperature
    bnd = model.lattice.interface
    amounts = ch.c * ch.volume
    total_bath = float(np.sum(c_bath))
    dim = model.lattice.dim

    def residual(lam):
        V = V0 * lam**dim
        c = amounts / V
        c[:, bnd] = boundary_values(model.ions.z, c_bath, model.n_fixed[bnd] / V[bnd])[0]
        restoring = free_stress(lam, dim, model.material, model.prestretch)  # exact, vectorised
        return restoring - RT * (c.sum(axis=0) - total_bath)

    lo = np.full(model.lattice.n, lam_tab[0])
    hi = np.full(model.lattice.n, lam_tab[-1])
    if np.any(residual(hi) < 0):
        raise SceneError(
            "gel.shear_modulus, gel.fixed_charge, bath.salt: the osmotic pressure "
            "exceeds what the network can hold (no swelling equilibrium)"
        )
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pos = residual(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    return 0.5 * (lo + hi)


def build(scene, lattice: Lattice) -> DEModel:
    dim = scene.geometry.dim
    if dim not in (2, 3) or lattice.dim != dim:
        raise SceneError(
            f"geometry.dim: the discrete-element model needs a 2D or 3D mesh of "
            f"that dimension; allowed: 2, 3 (scene {dim}, mesh {lattice.dim})"
        )
    if lattice.cells.shape[1] != 2**dim:
        raise SceneError(
            "geometry.cells: the discrete-element lattice needs quadrilaterals or "
            "hexahedra (Hrennikoff cells); allowed: \"quad\""
        )
    E, nu = elastic_constants(scene)
    timoshenko = scene.discrete.beam == "timoshenko"
    try:
        alpha, gamma = calibrate(E, nu, dim, timoshenko)
    except ValueError as err:
        raise SceneError(str(err)) from None
    from .calibrate import beam_set

    beams = beam_set(
        lattice.x0, lattice.beams, lattice.diagonal, E, alpha, gamma, nu, timoshenko, lattice.share
    )
    mass = DENSITY * lattice.volume0
    inertia = mass * lattice.volume0 ** (2.0 / dim) / 6.0  # a square / cube of that size
    fix = [lattice.symmetry.get(a) for a in range(dim)] + [None] * (3 - dim)
    # mirror planes: no particle rotation there (in 3D also about the plane's normal, a small
    # over-constraint: swelling rotates nothing)
    fix_t = np.unique(np.concatenate([v for v in lattice.symmetry.values()])) if lattice.symmetry else None
    dt_crit = critical_step(beams, lattice.x0, mass, inertia)
    # damping: a fraction of critical for the lowest mode, omega ~ pi c / (2 L)
    half = float(np.ptp(lattice.x0, axis=0).max())
    omega_min = math.pi * math.sqrt(E / DENSITY) / (2.0 * half)
    integ = Integrator(
        beams,
        mass,
        inertia,
        scene.discrete.dt_factor * dt_crit,
        dt_crit,
        2.0 * scene.discrete.damping * omega_min,
        fix[0],
        fix[1],
        fix_t,
        fix[2],
    )
    return DEModel(
        scene,
        lattice,
        beams,
        integ,
        scene.gel.fixed_charge * lattice.volume0,
        stretch_table(scene),
        E,
        nu,
        BathIons.from_scene(scene),
        np.array([sp.D for sp in scene.species]),
        tuple(sp.name for sp in scene.species),
        Material.from_scene(scene),
        prestretch(Material.from_scene(scene), scene.gel.fixed_charge, BathIons.from_scene(scene)),
    )


@dataclass
class ChemState:
    c: np.ndarray  # (species, particles) mobile ion concentrations, mol/m^3
    phi: np.ndarray  # diffusion (Donnan on the interface) potential, units RT/F
    c_fixed: np.ndarray
    volume: np.ndarray


def initial_chemistry(model: DEModel) -> ChemState:
    """Every particle in the Donnan state of the initial bath (the reference state)."""
    V = model.lattice.volume0.copy()
    cA = model.n_fixed / V
    c, y = boundary_values(model.ions.z, model.ions.initial, cA)
    return ChemState(c, y, cA, V)


def rest_lengths(model: DEModel, lam: np.ndarray) -> np.ndarray:
    b = model.beams
    return model.lattice.L0 * 0.5 * (lam[b.i] + lam[b.j])


def chem_step(model: DEModel, ch: ChemState, x: np.ndarray, c_bath, dt: float) -> ChemState:
    """Volumes and conductances from the current positions, Donnan values of each interface
    particle's own diluted charge, one implicit electroneutral Nernst-Planck step."""
    cells, n = model.lattice.cells, model.lattice.n
    V = dual_volumes(x, cells, n)
    cA = model.n_fixed / V
    bnd = model.lattice.interface
    c_b, y_b = boundary_values(model.ions.z, c_bath, cA[bnd])
    c, phi = nernst_planck_step(
        ch.c * ch.volume,
        ch.c,
        V,
        cA,
        conductance(x, cells, 1.0),
        model.ions.z,
        model.diffusivity,
        dt,
        bnd,
        c_b,
        y_b,
    )
    return ChemState(c, phi, cA, V)


def start_state(model: DEModel) -> State:
    n, dim = model.lattice.n, model.lattice.dim
    rot = (n,) if dim == 2 else (n, 3)
    return State(model.lattice.x0.copy(), np.zeros(rot), np.zeros((n, dim)), np.zeros(rot))
