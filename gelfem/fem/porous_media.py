"""Porous-media level (TPM): the electroneutral gel plus its network and solvent.

Incompressible polymer and solvent: the gel's volume changes only by solvent uptake, Darcy
flow driven by the solvent's chemical potential (``en_forms``: m = (p - RT sum c)/p_ref +
sum c~_bath, zero in the bath), the network stress from the statistical theory's free energy
(``theory.swelling.gel_energy`` through ``mech_forms.network_stress``), the pore pressure
p~ = m + sum (c~ - c~_bath) in the balance. Reference configuration: the gel equilibrated in
the initial bath (prestretch lambda_0, the same as the chemo-electro-mechanical level), so
nothing moves before t = 0.

Surface: mu_a and m of the bath (Donnan values of the local fixed charge c_A0/J, continuity of
the solvent's chemical potential); traction free (the total stress carries the pore
pressure). Symmetry planes: normal displacement 0, no flux. ``mechanics.boundary = "walls"``
also holds the normal displacement of the gel faces x = +-gel/2 (the walls are porous: ions and
solvent still pass).

``mechanics.couple_ions = false``: the osmotic pressure is ``mechanics.eigen_pressure`` from
t = 0 on (before: the initial bath's Donnan pressure, which the reference holds), m = p~ - pi~_e:
a load switched on at t = 0 that the solvent must follow (consolidation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl
from dolfinx import fem
from petsc4py import PETSc

from .. import compat
from ..geometry.gel_only import GROUPS
from ..theory.donnan import bath_concentrations, donnan_state
from ..theory.swelling import BathIons, Material, prestretch
from . import en_forms, mech_forms
from .mesh import facets_at


@dataclass
class PoroData:
    material: Material
    prestretch: float
    p_ref: float  # Pa, R T c_ref
    couple_ions: bool
    eigen_pressure: object  # Constant: prescribed osmotic pressure / p_ref
    initial_pressure: float  # Pa: Donnan pressure of the initial bath (held by the reference)
    boundary: str


def setup(prob) -> PoroData:
    s = prob.scene
    mat = Material.from_scene(s)
    p_ref = prob.scales.pressure
    cb = bath_concentrations(s.species, s.bath.salt_initial)
    pi0 = donnan_state(
        prob.data.z, cb, s.gel.fixed_charge, temperature=s.physics.temperature
    ).osmotic_pressure
    eigen = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(pi0 / p_ref))
    return PoroData(
        mat,
        prestretch(mat, s.gel.fixed_charge, BathIons.from_scene(s)),
        p_ref,
        s.mechanics.couple_ions,
        eigen,
        pi0,
        s.mechanics.boundary,
    )


def switch_load(prob) -> None:
    """t = 0: the prescribed osmotic pressure replaces the initial one (couple_ions = false)."""
    prob.mech.eigen_pressure.value = prob.scene.mechanics.eigen_pressure / prob.mech.p_ref


def displacement(prob, U: dict):
    return ufl.as_vector([U[f"d{i}"] for i in range(prob.nd)])


def kinematics(prob, U: dict):
    """(J, K = J C^-1, F) of one copy."""
    F = mech_forms.deformation_gradient(displacement(prob, U), prob.data.length, prob.nd)
    pb = mech_forms.pullback(F)
    return pb.J, pb.K, F


def pore_pressure(prob, U: dict, cs):
    md = prob.mech
    if md.couple_ions:
        return U["m"] + sum(c - cb for c, cb in zip(cs, prob.bath_c))
    return U["m"] + md.eigen_pressure


def copy_parts(prob, U: dict, V: dict, mus, tests, cs, dx, dxl):
    md, data = prob.mech, prob.data
    J, K, F = kinematics(prob, U)
    conserved = en_forms.ion_transport(mus, U["phi"], tests, data, K=K, J=J, solvent=U["m"])
    conserved.append(en_forms.solvent_flow(U["m"], V["m"], J, K, data))
    P_net = mech_forms.network_stress(F, md.material, md.prestretch, md.p_ref, prob.nd)
    balance = mech_forms.gel_balance(
        F, P_net, pore_pressure(prob, U, cs), displacement(prob, V), data.length, dx
    )
    return conserved, en_forms.charge_row(cs, prob.fixed, J, data, V["phi"], dxl) + balance


def dirichlet(prob, space, copies: int) -> list:
    """m = 0 on `surface`; d_i = 0 on the symmetry plane normal to i; walls: d_0 = 0 on the
    gel faces x = +-gel/2."""
    smesh = prob.smesh
    fdim = smesh.mesh.topology.dim - 1
    zero = PETSc.ScalarType(0.0)
    surface = smesh.facet_tags.find(GROUPS["surface"])
    groups = [("m", surface)]
    groups += [(f"d{i}", facets_at(smesh, GROUPS["symmetry"], i, 0.0)) for i in range(prob.nd)]
    if prob.mech.boundary == "walls":
        half = prob.scene.geometry.gel[0] / 2
        groups.append(("d0", facets_at(smesh, GROUPS["surface"], 0, half)))
    ix = prob.index
    bcs = []
    for j in range(copies):
        for name, facets in groups:
            sub = compat.sub(space, j * prob.nf + ix[name])
            dofs = compat.locate_dofs_topological(sub, fdim, np.asarray(facets, np.int32))
            bcs.append(fem.dirichletbc(zero, dofs, sub))
    return bcs


def gel_forms(prob, dx):
    """Compiled forms of w1: gel volume now and in the reference, amounts J c per species."""
    U = prob.copy(prob.w1)
    J = kinematics(prob, U)[0]
    one = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(1.0))
    cs = [en_forms.concentration(U[f"mu_{sp.name}"], U["phi"], sp.z) for sp in prob.scene.species]
    return {
        "volume": compat.form(J * dx),
        "volume0": compat.form(one * dx),
        "amounts": [compat.form(J * c * dx) for c in cs],
    }


def constrained_modulus(prob) -> float:
    """Drained constrained (uniaxial-strain) modulus M of the network + mixing energy at the
    reference state, per p_ref: d^2 W / d eps^2 of F = diag(1 + eps, 1, 1), by central
    differences of a complex-step first derivative (the paper's gel: 17.7 kPa)."""
    from ..theory.swelling import gel_energy

    md = prob.mech
    h, d = 1e-30, 1e-4

    def dW(e):
        lc = 1.0 + e + 1j * h
        return gel_energy(lc**2 + 2.0, lc, md.material, md.prestretch, log=np.log).imag / h

    return (dW(d) - dW(-d)) / (2 * d) / md.p_ref


def stabilisation_time(prob) -> float:
    """Seconds c h_max^2 / (k M) (h_max the largest cell diameter, M in Pa): the stabilised
    solvent enters as if about this much time had passed, so the swelling is not accurate
    before a few of it; 0 without the stabilisation."""
    from .mesh import global_h_max

    c = prob.scene.numerics.pressure_stabilisation
    if c <= 0:
        return 0.0
    modulus = constrained_modulus(prob) * prob.mech.p_ref
    return c * global_h_max(prob.smesh.mesh) ** 2 / (prob.scene.gel.permeability * modulus)


def stabilisation(prob, Us, Vs, old, sl, dx):
    """Pressure stabilisation of the P1-P1 displacement / solvent pair (Aguilar, Gaspar,
    Lisbona, Rodrigo 2008; ``numerics.pressure_stabilisation`` = c):
        + d_t (tau h^2 Grad m) . Grad q,     tau = c / M,
    h the cell diameter, M the drained constrained modulus. Without it the pair is not
    inf-sup stable: the pressure oscillates on slabs far shorter than h^2 / (k M), and no
    Schur-complement preconditioner is spectrally equivalent (the fixed-stress one's
    iterations double per refinement, measured). It vanishes at steady state, so the
    equilibrium is the statistical theory's still; in a transient it lets the solvent enter
    as if a time h^2 c / (k M) had passed (an O(c h) volume early on, README)."""
    from .npp_forms import slab_mass

    c = prob.scene.numerics.pressure_stabilisation
    if c <= 0:
        return 0
    tau = c / constrained_modulus(prob)
    h = ufl.CellDiameter(prob.smesh.mesh) / prob.data.length
    grad = en_forms.grad_of(prob.data)
    ms = [U["m"] for U in Us]
    r = 0
    for i in range(sl.q + 1):  # h is the reference mesh's: d_t commutes with h^2 Grad
        r += tau * h**2 * ufl.inner(grad(slab_mass(i, ms, old["m"], sl)), grad(Vs[i]["m"])) * dx
    return r


def fixed_stress(prob, Us, Vs, sl, dxl, du):
    """Bilinear form added to the chemistry's block of the slab Jacobian to make the
    fixed-stress Schur matrix: at fixed total stress the volume follows the pore pressure,
    delta J = delta p~ / M, so the solvent's amount J changes by delta p~ / M and each ion's
    J c_a by c_a delta p~ / M, in the dG time derivative."""
    from .npp_forms import slab_mass

    beta = 1.0 / constrained_modulus(prob)
    names = [f"mu_{sp.name}" for sp in prob.scene.species]
    volume, ions = [], []
    for U in Us:
        cs = [en_forms.concentration(U[n], U["phi"], z) for n, z in zip(names, prob.data.z)]
        dJ = beta * ufl.derivative(pore_pressure(prob, U, cs), prob.w, du)
        volume.append(dJ)
        ions.append([c * dJ for c in cs])
    r = 0
    for i in range(sl.q + 1):
        r += slab_mass(i, volume, 0, sl) * Vs[i]["m"] * dxl
        for a, n in enumerate(names):
            r += slab_mass(i, [x[a] for x in ions], 0, sl) * Vs[i][n] * dxl
    return r
