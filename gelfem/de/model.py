"""The coupled DE model: lattice + calibrated beams + particle chemistry + osmotic eigenstretch.

Osmotic load: every particle's ions give Delta pi = RT (c+ + c- - 2 c_s); the stress-free
stretch lambda* of the gel's network + mixing energy under that pressure (the same
``free_stress`` as the statistical theory, plane strain) sets the beams' rest lengths
L_rest = L0 (lambda*_i + lambda*_j)/2. A uniform lambda* expands a free lattice uniformly
without stress, so the free-swelling equilibrium is the statistical one by construction."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import SceneError
from ..theory.swelling import Material, free_stress, prestretch
from ..units import GAS_CONSTANT
from .beams import BeamSet
from .calibrate import calibrate
from .chemistry import conductance, diffuse, donnan_anion
from .dynamics import Integrator, State, critical_step
from .lattice import Lattice, dual_volumes

DENSITY = 1000.0  # kg/m^3, a water-swollen gel


@dataclass
class DEModel:
    scene: object
    lattice: Lattice
    beams: BeamSet
    integrator: Integrator
    G: object               # conductance matrix
    n_fixed: np.ndarray     # fixed-charge moles per particle (per unit thickness)
    stretch_table: tuple    # (pressure, stretch) for the inverse of free_stress
    youngs: float
    poisson: float


def elastic_constants(scene) -> tuple[float, float]:
    """Small-strain E and nu of the swollen network (neo-Hookean shear modulus G / lambda_0)."""
    mat = Material.from_scene(scene)
    l0 = prestretch(mat, scene.gel.fixed_charge, scene.bath.salt_initial)
    nu = scene.gel.poisson_ratio
    return 2.0 * (mat.shear_modulus / l0) * (1.0 + nu), nu


def stretch_table(scene, n: int = 4001):
    mat = Material.from_scene(scene)
    l0 = prestretch(mat, scene.gel.fixed_charge, scene.bath.salt_initial)
    lam = np.linspace(0.5, 4.0, n)
    p = np.array([free_stress(v, scene.geometry.dim, mat, l0) for v in lam])
    # keep the stable (rising) branch
    top = int(np.argmax(p))
    return p[:top + 1], lam[:top + 1]


def eigen_stretch(model: DEModel, ch: "ChemState", salt: float) -> np.ndarray:
    """Per particle, the stretch lambda* at which the network holds the osmotic pressure of its
    own ions *diluted by that stretch* (moles fixed, c = n / (V0 lambda^dim); interface particles
    keep the Donnan value for their diluted fixed charge):
        free_stress(lambda) = RT (c+ + c- - 2 c_s)(lambda).
    The left side rises and the right side falls with lambda: one root, found by vectorised
    bisection. Taking the dilution into the local balance is what keeps the chemo-mechanical
    coupling from oscillating between swelling and shrinking (a lagged pressure does)."""
    p_tab, lam_tab = model.stretch_table
    V0 = model.lattice.volume0
    RT = GAS_CONSTANT * model.scene.physics.temperature
    bnd = np.zeros(model.lattice.n, bool)
    bnd[model.lattice.interface] = True
    n_minus = ch.c_minus * ch.volume

    dim = model.lattice.dim

    def residual(lam):
        V = V0 * lam**dim
        cA = model.n_fixed / V
        cm = np.where(bnd, donnan_anion(salt, cA), n_minus / V)
        return np.interp(lam, lam_tab, p_tab) - RT * (2 * cm + cA - 2 * salt)

    lo = np.full(model.lattice.n, lam_tab[0])
    hi = np.full(model.lattice.n, lam_tab[-1])
    if np.any(residual(hi) < 0):
        raise SceneError("gel.shear_modulus: the osmotic pressure exceeds what the network can "
                         "hold (no swelling equilibrium); raise gel.shear_modulus")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pos = residual(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    return 0.5 * (lo + hi)


def build(scene, lattice: Lattice) -> DEModel:
    dim = scene.geometry.dim
    if dim not in (2, 3) or lattice.dim != dim:
        raise SceneError(f"geometry.dim: the discrete-element model needs a 2D or 3D mesh of "
                         f"that dimension; allowed: 2, 3 (scene {dim}, mesh {lattice.dim})")
    if lattice.cells.shape[1] != 2**dim:
        raise SceneError("geometry.cells: the discrete-element lattice needs quadrilaterals or "
                         "hexahedra (Hrennikoff cells); allowed: \"quad\"")
    E, nu = elastic_constants(scene)
    timoshenko = scene.discrete.beam == "timoshenko"
    try:
        alpha, gamma = calibrate(E, nu, dim, timoshenko)
    except ValueError as err:
        raise SceneError(str(err)) from None
    from .calibrate import beam_set
    beams = beam_set(lattice.x0, lattice.beams, lattice.diagonal, E, alpha, gamma, nu, timoshenko,
                     lattice.share)
    mass = DENSITY * lattice.volume0
    inertia = mass * lattice.volume0 ** (2.0 / dim) / 6.0      # a square / cube of that size
    fix = [lattice.symmetry.get(a) for a in range(dim)] + [None] * (3 - dim)
    # mirror planes: no particle rotation there (in 3D also about the plane's normal, a small
    # over-constraint: swelling rotates nothing)
    fix_t = np.unique(np.concatenate([v for v in lattice.symmetry.values()])) if lattice.symmetry else None
    dt_crit = critical_step(beams, lattice.x0, mass, inertia)
    # damping: a fraction of critical for the lowest mode, omega ~ pi c / (2 L)
    half = float(np.ptp(lattice.x0, axis=0).max())
    omega_min = math.pi * math.sqrt(E / DENSITY) / (2.0 * half)
    integ = Integrator(beams, mass, inertia, scene.discrete.dt_factor * dt_crit, dt_crit,
                       2.0 * scene.discrete.damping * omega_min, fix[0], fix[1], fix_t, fix[2])
    D = next(sp.D for sp in scene.species if sp.z < 0)
    return DEModel(scene, lattice, beams, integ, conductance(lattice.x0, lattice.cells, D),
                   scene.gel.fixed_charge * lattice.volume0, stretch_table(scene), E, nu)


@dataclass
class ChemState:
    n_minus: np.ndarray   # anion moles per particle
    c_minus: np.ndarray
    c_fixed: np.ndarray
    volume: np.ndarray


def initial_chemistry(model: DEModel) -> ChemState:
    V = model.lattice.volume0.copy()
    cA = model.n_fixed / V
    cm = donnan_anion(model.scene.bath.salt_initial, cA)
    return ChemState(cm * V, cm, cA, V)


def rest_lengths(model: DEModel, lam: np.ndarray) -> np.ndarray:
    b = model.beams
    return model.lattice.L0 * 0.5 * (lam[b.i] + lam[b.j])


def chem_step(model: DEModel, ch: ChemState, x: np.ndarray, salt: float, dt: float) -> ChemState:
    """Volumes from the current positions, Donnan values on the interface, implicit diffusion."""
    V = dual_volumes(x, model.lattice.cells, model.lattice.n)
    cA = model.n_fixed / V
    bnd = model.lattice.interface
    cm = diffuse(ch.n_minus, V, model.G, dt, bnd, donnan_anion(salt, cA[bnd]))
    return ChemState(cm * V, cm, cA, V)


def start_state(model: DEModel) -> State:
    n, dim = model.lattice.n, model.lattice.dim
    rot = (n,) if dim == 2 else (n, 3)
    return State(model.lattice.x0.copy(), np.zeros(rot), np.zeros((n, dim)), np.zeros(rot))
