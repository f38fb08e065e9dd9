"""What each omission of a level costs, estimated from the scene alone (numpy/scipy, no solve).

``gelfem.auto`` reads these by name (a level's ``leaves_out`` and its options' variants list
them). Every estimate is a relative error of what a scene asks (the gel's mean ion
concentrations, its volume V/V0), the largest over the asked times ``auto.times`` (t = inf:
the equilibrium). Time scales, with L = V/S of the gel (the half-thickness of a slab; the
early diffusion of any shape through its surface) and the Terzaghi degree
U(T) = 1 - sum_m 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T/4):

* ions, stirred bath: U_i(t) = U(D_gel t / L^2), D_gel the salt's electroneutral diffusivity
  in the gel, D+ D- (z+^2 c+ + z-^2 c-) / (z+^2 D+ c+ + z-^2 D- c-) at the final Donnan state;
* ions, bath at rest: the same slowed by the bath's resistance, U(D_gel t / L^2 tau_g / (tau_g
  + tau_b)), tau_g = 4 L^2 / (pi^2 D_gel), tau_b = 4 g^2 / (pi^2 D_bath) + K L g / D_bath (g the
  bath's depth to its held outer boundary, K = |Delta c_gel| / |Delta c_bath| the gel's
  capacity for the exchanged ions: the bath relaxes itself and then feeds the gel through g);
* solvent: U_s(t) = U(k M_eff t / L^2), M_eff = M + c_A d(Delta pi)/d c_A (M the drained
  constrained modulus of the gel's energy; RT c_A^2 / sqrt(c_A^2 + 4 c_s^2) for a 1:1 salt);
* the volume: the instant solvent gives V_i(t) = Q + (Q_t - Q)(1 - U_i(t)), Q the equilibrium
  swelling and Q_t the swelling with the gel's ions trapped (the jump at t = 0+); permeation
  filters it by the solvent's step response (Duhamel): V(t) = 1 + int U_s(t - s) dV_i(s).

The estimates:

* ``electroneutrality`` (the double layer): lambda_D S/V, the gel's volume fraction within one
  Debye length of its surface;
* ``rigid_gel``: max |V(t) - 1| (with V(inf) = Q: |Q - 1| for the equilibrium);
* ``stirred_bath`` (a stirred bath where it is at rest): the gel-mean ions, max over species
  Delta_a |U_i,stirred - U_i,rest| / c_a,rest(t), and the volume, max |V_stirred - V_rest| / V;
* ``instant_solvent`` (where it permeates): max |V_i(t) - V(t)| / V(t);
* ``electro_osmosis`` (Darcy's law without the electric body force on the pore fluid's
  charge, w = -k grad mu_w instead of -k (grad mu_w + RT sum_a c_a grad mu_a)): the
  exchanging ions' drag on the fluid moves min(k RT sum_a |Delta c_a| / D_a, RT sum_a |Delta
  c_a| / M_eff) U_i(t) of volume (0 at equilibrium), and with beta = k RT c_A^2 / sum z^2 D c the streaming
  back-flow slows the permeation to k / (1 + beta): max_t of their sum, |V(t; k M_eff) -
  V(t; k M_eff / (1 + beta))| / V the latter (the instant solvent, Darcy's k -> infinity
  limit without these forces, leaves them out too);
* ``maxwell_stress``: the electric stress eps E^2 ~ eps psi_D^2 / lambda_D^2 (PHYSICS.md:
  r = eps psi_D^2 / (lambda_D^2 Delta pi) relative to the osmotic pressure) acts over the
  layer lambda_D S/V of the gel: it strains the gel by r Delta pi lambda_D S/V / M_eff =
  eps psi_D^2 S/V / (lambda_D M_eff);
* ``homogeneous_state`` (the statistical theory's one state): 0 for a free gel or one between
  frictionless walls (its swelling is homogeneous), |Q - 1| for a glued one;
* ``staggered_coupling`` (the discrete elements: the lattice's geometry lags a chemical step):
  |Q - 1| ln(t_end / t_1) / chem_steps with one pass per step, else the coupling tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .units import GAS_CONSTANT, VACUUM_PERMITTIVITY

KINETIC_ASKS = ("kinetics", "deformation", "actuation")
DEFAULT_TIMES = 30  # asked times when auto.times is not given: log spaced over the scene's run


@dataclass(frozen=True)
class Scales:
    """What the estimates need of a scene (SI units)."""

    times: np.ndarray  # the asked times, s (inf: the equilibrium)
    length: float  # V/S of the gel
    gap: float  # bath depth from the gel's surface to its outer boundary
    d_gel: float  # salt diffusivity in the gel (final Donnan state)
    d_bath: float  # salt diffusivity in the bath
    capacity: float  # K
    c_initial: tuple  # gel Donnan concentrations before / after the bath change (c_A0)
    c_final: tuple
    swelling: float  # Q
    trapped: float  # Q_t
    modulus: float  # M_eff, Pa
    beta: float  # k RT c_A^2 / sum z^2 D c
    debye: float
    surface_per_volume: float
    maxwell: float  # eps psi_D^2 / lambda_D, Pa m (the layer's electric stress times its width)
    permeability: float
    at_rest: bool  # the scene's bath is at rest (not stirred)
    temperature: float
    diffusivities: tuple  # D of each species


def asked_times(scene) -> np.ndarray:
    """The times the estimates look at: ``auto.times`` (or the scene's run, log spaced, from
    its first slab to its end) for kinetics or deformation; inf for the equilibrium."""
    asked = tuple(scene.ask or ())
    times = []
    if any(a in KINETIC_ASKS for a in asked):
        given = getattr(scene.auto, "times", None)
        t = scene.time
        times = list(given) if given else list(np.geomspace(t.dt_initial, t.end, DEFAULT_TIMES))
    if "equilibrium" in asked or not times:
        times.append(math.inf)
    return np.array(times, dtype=float)


def degree(T) -> np.ndarray:
    """Terzaghi's degree of consolidation U(T), T = c t / H^2 (one drained face; T = inf: 1)."""
    T = np.atleast_1d(np.asarray(T, dtype=float))
    out = np.ones_like(T)
    early = T < 0.05
    out[early] = 2 * np.sqrt(np.maximum(T[early], 0.0) / math.pi)
    late = ~early & np.isfinite(T)
    m = np.arange(60)[:, None]
    k = (2 * m + 1) * math.pi
    out[late] = 1 - np.sum(8 / k**2 * np.exp(-(k**2) * T[late] / 4), axis=0)
    return out


def ion_degree(sc: Scales, t, at_rest: bool) -> np.ndarray:
    """How far the gel's ion exchange has got at t (stirred bath, or the bath at rest)."""
    rate = sc.d_gel / sc.length**2
    if at_rest:
        tau_g = 4 * sc.length**2 / (math.pi**2 * sc.d_gel)
        tau_b = 4 * sc.gap**2 / (math.pi**2 * sc.d_bath) + sc.capacity * sc.length * sc.gap / sc.d_bath
        rate *= tau_g / (tau_g + tau_b)
    return degree(rate * np.asarray(t, dtype=float))


def volume_instant(sc: Scales, t, at_rest: bool) -> np.ndarray:
    """V/V0 with the instant solvent: the trapped ions' jump, then the ions' exchange."""
    return sc.swelling + (sc.trapped - sc.swelling) * (1 - ion_degree(sc, t, at_rest))


def volume(sc: Scales, t, at_rest: bool, slowdown: float = 1.0) -> np.ndarray:
    """V/V0 with permeation (c_v = k M_eff / slowdown): the instant volume's history filtered
    by Terzaghi's step response, V(t) = 1 + int U_s(t - s) dV_i(s)."""
    cv = sc.permeability * sc.modulus / slowdown
    out = []
    for ti in np.atleast_1d(t):
        if not math.isfinite(ti):
            out.append(sc.swelling)
            continue
        s = np.concatenate(([0.0], ti * np.geomspace(1e-7, 1.0, 400)))
        vi = volume_instant(sc, s, at_rest)
        jump = sc.trapped - 1.0
        mid = 0.5 * (s[1:] + s[:-1])
        u_s = degree(cv * (ti - mid) / sc.length**2)
        out.append(1.0 + jump * degree(cv * ti / sc.length**2)[0] + float(np.sum(u_s * np.diff(vi))))
    return np.array(out)


def _ions_stirred_against_rest(sc: Scales) -> float:
    t = sc.times
    rest, stirred = ion_degree(sc, t, True), ion_degree(sc, t, False)
    worst = 0.0
    for c0, cf in zip(sc.c_initial, sc.c_final):
        c_rest = cf + (c0 - cf) * (1 - rest)
        worst = max(worst, float(np.max(np.abs(c0 - cf) * np.abs(stirred - rest) / c_rest)))
    return worst


def _ion_forces_on_the_fluid(sc: Scales, v: np.ndarray) -> float:
    """Darcy's law without the ions' electrochemical forces on the pore fluid, RT sum_a c_a
    grad mu_a: (i) the exchanging ions drag the fluid, RT sum_a j_a / D_a per volume, which
    over the exchange moves k RT sum_a |Delta c_a| / D_a of volume (at most the pressure
    RT sum_a |Delta c_a| can strain the gel, over M_eff), reached as the ions exchange (and
    gone at equilibrium, where the fluid is at rest); (ii) the streaming back-flow slows
    permeation to k / (1 + beta). The instant solvent, the k -> infinity limit of Darcy's law
    without these forces, leaves them out too."""
    t = sc.times
    rt = GAS_CONSTANT * sc.temperature
    moved = sum(abs(a - b) / d for a, b, d in zip(sc.c_initial, sc.c_final, sc.diffusivities))
    pushed = sum(abs(a - b) for a, b in zip(sc.c_initial, sc.c_final))
    exchanging = np.where(np.isfinite(t), ion_degree(sc, t, sc.at_rest), 0.0)  # none at equilibrium
    drag = min(sc.permeability * rt * moved, rt * pushed / sc.modulus) * exchanging / v
    slower = np.abs(volume(sc, t, sc.at_rest, 1 + sc.beta) / v - 1)
    return float(np.max(drag + slower))


def omissions(scene, sc: Scales) -> dict:
    """Every estimate by name (see the module docstring)."""
    t, rest = sc.times, sc.at_rest
    v = volume(sc, t, rest)
    stirred = 0.0
    if rest:
        v_stirred = volume(sc, t, False)
        stirred = max(_ions_stirred_against_rest(sc), float(np.max(np.abs(v_stirred / v - 1))))
    q1 = abs(sc.swelling - 1)
    glued = scene.mechanics.boundary in ("clamped", "clamped-end")
    d = scene.discrete
    steps = max(math.log(max(scene.time.end / scene.time.dt_initial, math.e)), 1.0) / d.chem_steps
    return {
        "electroneutrality": sc.debye * sc.surface_per_volume,
        "rigid_gel": float(np.max(np.abs(v - 1))),
        "stirred_bath": stirred,
        "instant_solvent": float(np.max(np.abs(volume_instant(sc, t, rest) / v - 1))),
        "electro_osmosis": _ion_forces_on_the_fluid(sc, v),
        "maxwell_stress": sc.maxwell * sc.surface_per_volume / sc.modulus,
        "homogeneous_state": q1 if glued else 0.0,
        "staggered_coupling": q1 * steps if d.coupling_passes == 1 else d.coupling_tolerance,
    }


def scales(scene, swelling: float) -> Scales:
    """The scene's scales for the estimates (``swelling``: Q of the statistical theory)."""
    from .geometry.box import smallest_debye
    from .theory.donnan import bath_concentrations, donnan_state

    sp, T = scene.species, scene.physics.temperature
    z, ca = [s.z for s in sp], scene.gel.fixed_charge
    b0 = bath_concentrations(sp, scene.bath.salt_initial)
    bf = bath_concentrations(sp, scene.bath.salt)
    g0 = donnan_state(z, b0, ca, temperature=T).c_gel
    final = donnan_state(z, bf, ca, temperature=T, relative_permittivity=scene.physics.relative_permittivity)
    gf = final.c_gel
    changes = [abs(a - b) / abs(c - d) for a, b, c, d in zip(g0, gf, b0, bf) if abs(c - d) > 0]
    length, gap = _lengths(scene.geometry)
    modulus = _effective_modulus(scene, z, bf)
    conductance = sum(s.z**2 * s.D * c for s, c in zip(sp, gf))
    debye = smallest_debye(scene)
    eps = scene.physics.relative_permittivity * scene.physics.permittivity_scaling * VACUUM_PERMITTIVITY
    return Scales(
        times=asked_times(scene),
        length=length,
        gap=gap,
        d_gel=_salt_diffusivity(sp, gf),
        d_bath=_salt_diffusivity(sp, bf),
        capacity=max(changes, default=1.0),
        c_initial=tuple(g0),
        c_final=tuple(gf),
        swelling=swelling,
        trapped=_trapped_swelling(scene, z, g0, bf),
        modulus=modulus,
        beta=scene.gel.permeability * GAS_CONSTANT * T * ca**2 / conductance,
        debye=debye,
        surface_per_volume=1.0 / length,
        maxwell=eps * final.potential**2 / debye,
        permeability=scene.gel.permeability,
        at_rest=scene.bath.transport != "stirred",
        temperature=T,
        diffusivities=tuple(s.D for s in sp),
    )


def _salt_diffusivity(species, c) -> float:
    """The electroneutral salt diffusivity of two mobile species at concentrations c (in a gel
    with fixed charge the co-ion's, in a bath the ambipolar one); the fastest ion's for more."""
    if len(species) != 2:
        return max(s.D for s in species)
    (a, ca), (b, cb) = zip(species, c)
    return a.D * b.D * (a.z**2 * ca + b.z**2 * cb) / (a.z**2 * a.D * ca + b.z**2 * b.D * cb)


def _lengths(geometry) -> tuple[float, float]:
    """(V/S of the gel, the bath's depth around it: the smallest gap to its outer boundary)."""
    from .geometry.shapes import extents, volume_and_surface

    shape = geometry.shape if geometry.mesh is None and geometry.geo is None else "box"
    vol, surface = volume_and_surface(shape, geometry.dim, tuple(geometry.gel))
    box = extents(shape, geometry.dim, tuple(geometry.gel))
    gap = min((b - g) / 2 for b, g in zip(geometry.bath, box))
    return vol / surface, max(gap, 0.0)


def _material(scene):
    from .theory.swelling import BathIons, Material, prestretch

    mat = Material.from_scene(scene)
    return mat, prestretch(mat, scene.gel.fixed_charge, BathIons.from_scene(scene))


def _effective_modulus(scene, z, c_bath) -> float:
    """M_eff = M + c_A d(Delta pi)/d c_A: the drained constrained modulus of the energy at
    the reference state (complex-step, central differences) plus the ions' osmotic modulus."""
    from .theory.swelling import gel_energy, ionic_pressure

    mat, l0 = _material(scene)
    h, d = 1e-30, 1e-4

    def dW(e):
        lc = 1.0 + e + 1j * h
        return gel_energy(lc**2 + 2.0, lc, mat, l0, log=np.log).imag / h

    ca, T = scene.gel.fixed_charge, scene.physics.temperature
    dc = 1e-6 * max(ca, 1e-12)
    osmotic = 0.0
    if ca > 0:
        osmotic = (
            ca * (ionic_pressure(z, c_bath, ca + dc, T) - ionic_pressure(z, c_bath, ca - dc, T)) / (2 * dc)
        )
    return (dW(d) - dW(-d)) / (2 * d) + osmotic


def _trapped_swelling(scene, z, c_gel, c_bath) -> float:
    """Q_t: the free swelling with the gel's initial ions trapped (amounts fixed, diluted by
    the volume) in the final bath: what the instant solvent jumps to at t = 0+."""
    from .theory.swelling import NoEquilibrium, _solve_stretch, free_stress

    mat, l0 = _material(scene)
    dim = _swelling_dim(scene)
    rt = GAS_CONSTANT * scene.physics.temperature

    def residual(s):
        lam = math.exp(s)
        return free_stress(lam, dim, mat, l0) - rt * (sum(c_gel) / lam**dim - sum(c_bath))

    try:
        return _solve_stretch(residual, "trapped ions") ** dim
    except NoEquilibrium:
        return math.inf


def _swelling_dim(scene) -> int:
    """The directions the gel swells in (walls or glued faces in 2D/3D hold one)."""
    walls = scene.mechanics.boundary in ("walls", "clamped") and scene.geometry.dim > 1
    return scene.geometry.dim - (1 if walls else 0)


def statistical_swelling(scene) -> float:
    """Q of the statistical theory in the directions the gel swells in (ValueError: none)."""
    from .theory.statistical import equilibrium

    dim = _swelling_dim(scene)
    return equilibrium(replace(scene, geometry=replace(scene.geometry, dim=dim)))["swelling_ratio"]
