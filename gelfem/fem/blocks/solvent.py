"""The solvent block: Darcy permeation of the gel by its solvent (TPM: incompressible network
and solvent), on the gel alone (porous-media level) or on the gel in its bath (the
chemo-electro-mechanical level with ``mechanics.solvent = "darcy"``).

Field "m": the solvent's chemical potential relative to the bath's far field, per p_ref,
    m = (mu_w + R T sum_a c_a,bath) / p_ref,       mu_w = p - R T sum_a c_a,
so that the pore pressure is p~ = m + sum_a (c~_a - c~_a,bath) = m + pi~. In the gel
(reference configuration, K = J C^-1, nondimensional, k~ = k p_ref / D_ref):
    d_t J + Div( w ) = 0,   w = -k~ K (Grad m + sum_a c~_a Grad mu~_a)
    (Darcy with the electric body force on the pore fluid's net charge, rho_e Grad psi =
    sum_a c_a Grad mu_a - Grad sum_a c_a: the streaming current and the electro-osmotic
    flow share one coefficient, Onsager; the standard electrokinetic membrane model)
    the ions also carried by the solvent: their flux gains c_a w
    the balance: Div( P_net - (m + pi) J F^-T ) = 0  (``NetworkMechanics`` holds P_net - pi
                                                      J F^-T; this block adds -m J F^-T)
The bath's solvent is at rest. On a gel-only domain (a stirred bath) m = 0 on the gel's
surface. A bath on the mesh takes the same law without storage, many times more permeable
(``BATH_PERMEABILITY``): its driving force vanishes, so mu_w follows the bath's local
composition (mu_w = p_0 - R T sum c(x) where the bath is electroneutral, continuous across a
resolved double layer), with m = 0 at its far boundary. The steady state is m = 0: the
statistical theory's equilibrium.

``numerics.pressure_stabilisation = c`` adds d_t (c h^2 / M Grad m) . Grad q (Aguilar,
Gaspar, Lisbona, Rodrigo 2008; M the drained constrained modulus): without it the P1-P1
displacement / solvent pair is not inf-sup stable (the pressure oscillates on slabs far
shorter than h^2 / (k M)). It vanishes at steady state; in a transient it lets the solvent
enter as if a time c h^2 / (k M) had passed. A P2 displacement
(``numerics.displacement_degree = 2``) is the stable pair without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..layout import Field
from .base import BATH, GEL, Block


@dataclass(frozen=True)
class SolventData:
    permeability: float  # k~ = k p_ref / D_ref
    carry_ions: bool  # ions carried by the solvent (False: with the network, tests only)
    displacement_scale: float  # nondimensional displacement of the statistical swelling
    stabilisation: float  # c of the pressure stabilisation (0: none)
    other: object = None  # Constant: m on a second bath's face (``other_solvent_potential``)


# a bath on the mesh: its solvent at rest as a medium this many times more permeable than the
# gel (no storage): the interface's mu_w then deviates from the bath's by ~ (bath / gel
# length) / BATH_PERMEABILITY of the driving difference (1e6 made MUMPS fail at k = 1e-8, 1e5
# the closed domain's equilibrium)
BATH_PERMEABILITY = 1e4


def swelling_displacement(scene, length: float) -> float:
    """|Q^(1/dim) - 1| times the gel's largest half-side, per ``length``: the scale the slab
    control measures the displacement's jumps against (0 when there is no equilibrium or no
    swelling, e.g. an eigen-pressure load without a salt change)."""
    from ...theory.swelling import BathIons, Material, swelling_ratio

    g = scene.geometry
    try:
        Q = swelling_ratio(
            Material.from_scene(scene), scene.gel.fixed_charge, BathIons.from_scene(scene), dim=g.dim
        )
    except (ValueError, RuntimeError, ArithmeticError):
        return 0.0
    return abs(Q ** (1.0 / g.dim) - 1.0) * max(g.gel) / 2 / length if np.isfinite(Q) else 0.0


class DarcySolvent(Block):
    """Darcy flow of the solvent in the gel (field "m"); needs the displacement "d"."""

    name = "solvent"
    permeates = True
    two_baths = True  # m = 0 on the first bath's faces, the second bath's m on its face

    def __init__(self, carry_ions: bool = True, electro_osmosis: bool = True, bath_at_rest: bool = True):
        self.carry_ions = carry_ions  # False only to compare with the instant solvent
        # False: Darcy's law without the electric body force (Grad m alone drives the solvent)
        self.electro_osmosis = electro_osmosis
        # a bath on the mesh: its solvent at rest (False, tests only: m = 0 through the bath,
        # the far bath's solvent potential at the gel's surface, as the instant solvent assumes)
        self.bath_at_rest = bath_at_rest

    def fields(self, scene):
        return (Field("m"),)

    def setup(self, scene, mesh, scales):
        k = scene.gel.permeability * scales.pressure / scales.diffusivity
        c = scene.numerics.pressure_stabilisation
        other = None
        if scene.bath.other_face is not None:
            from dolfinx import fem
            from petsc4py import PETSc

            other = fem.Constant(mesh, PETSc.ScalarType(0.0))
        return SolventData(k, self.carry_ions, swelling_displacement(scene, scales.length), c, other)

    def set_bath(self, prob, salt):
        other = prob.parts[self.name].other
        if other is not None:
            other.value = other_solvent_potential(prob.scene, salt) / prob.scales.pressure

    def drive(self, prob, U, bath: bool = False):
        """The pore fluid's driving force per k~: Grad m plus the ions' electrochemical forces
        sum_a c_a Grad mu_a (the electric body force on its net charge; nondimensional). In a
        bath on the mesh (``bath``) always both: there they sum to the pressure gradient of
        an electroneutral solution, Grad m + Grad sum c~_a, which vanishes in a bath at rest
        whether or not the gel's law has the body force (without the ions' forces there, m
        would be 0 through the bath and the gel would take in solvent against the bath's far
        composition instead of its local one)."""
        import ufl

        force = prob.data.length * ufl.grad(U["m"])
        if not ((self.electro_osmosis or bath) and prob.mech.couple_ions):  # (uncoupled: no ions)
            return force
        for f_a in prob.transport.ion_forces(prob, U):
            force = force + f_a
        return force

    def _terms(self, prob, U, V, m) -> tuple:
        """(transport: Darcy and ion convection, pore: the pore pressure in the balance) of
        one temporal copy. In the gel: Darcy flow w = -k K (Grad m + sum c Grad mu), the ions
        carried by it; in a bath on the mesh, the solvent at rest: the same law, at a
        permeability BATH_PERMEABILITY times the gel's and without storage, so that its
        driving force vanishes there (mu_w follows the bath's local composition)."""
        import ufl

        sd, L = prob.parts[self.name], prob.data.length
        pb = prob.pullback(U)
        w = pb.flux(self.drive(prob, U))  # -w / k~
        transport = sd.permeability * ufl.inner(w, L * ufl.grad(V["m"])) * m.dx(GEL)
        if prob.level.domain == "gel+bath":
            k_bath = BATH_PERMEABILITY * sd.permeability
            rest = self.bath_at_rest and not self.electro_osmosis  # (with it, w is the bath's too)
            w_bath = pb.flux(self.drive(prob, U, bath=True)) if rest else w
            transport += k_bath * ufl.inner(w_bath, L * ufl.grad(V["m"])) * m.dx(BATH)
        if sd.carry_ions:
            for f, c in zip(prob.transport_fields, prob.concentrations(U)):
                transport += sd.permeability * ufl.inner(c * w, L * ufl.grad(V[f])) * m.dx(GEL)
        if "d" not in U:  # a rigid network (a membrane): no balance to take the pore pressure
            return transport, 0
        from ..forms import mech

        F = mech.deformation_gradient(U["d"], L, prob.nd)
        pore = -U["m"] * pb.J * ufl.inner(ufl.inv(F).T, L * ufl.grad(V["d"])) * m.dx(GEL)
        return transport, pore

    def steady(self, prob, U, V, m):
        transport, pore = self._terms(prob, U, V, m)
        return transport + pore

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from ..forms.npp import slab_mass

        volumes = [prob.pullback(U).amount(1.0) for U in Us]
        volume_old = prob.pullback(old).amount(1.0)
        r = 0
        for i in range(sl.q + 1):
            transport, pore = self._terms(prob, Us[i], Vs[i], m)
            r += slab_mass(i, volumes, volume_old, sl) * Vs[i]["m"] * m.dxl(GEL)
            r += dt * sl.weights[i] * transport + pore  # the balance at every node
        return r + self._stabilisation(prob, Us, Vs, old, sl, m)

    def _stabilisation(self, prob, Us, Vs, old, sl, m):
        """d_t (tau h^2 Grad m) . Grad q, tau = c / M (module docstring); 0 when c = 0."""
        import ufl

        from ..forms.npp import slab_mass

        c = prob.parts[self.name].stabilisation
        if c <= 0:
            return 0
        tau = c / constrained_modulus(prob)
        h = ufl.CellDiameter(prob.smesh.mesh) / prob.data.length
        L = prob.data.length
        ms = [U["m"] for U in Us]
        r = 0
        for i in range(sl.q + 1):  # h is the reference mesh's: d_t commutes with h^2 Grad
            mass = slab_mass(i, ms, old["m"], sl)
            r += tau * h**2 * ufl.inner(L * ufl.grad(mass), L * ufl.grad(Vs[i]["m"])) * m.dx(GEL)
        return r

    def dirichlet(self, prob, space, copies):
        """m = 0 on `outer`: the bath's far value (the gel's surface of a gel-only domain: the
        stirred bath's composition reaches it); with a second bath, m = 0 on the first bath's
        faces and the second bath's m on its face (``other_solvent_potential``)."""
        from dolfinx import fem
        from petsc4py import PETSc

        bcs, other = [], prob.parts[self.name].other
        for j in range(copies):
            sub = space.sub("m", j)
            if other is None:
                bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), prob.outer_dofs(sub), sub))
                continue
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), prob.bath_dofs(sub), sub))
            bcs.append(fem.dirichletbc(other, prob.face_dofs(sub, prob.scene.bath.other_face), sub))
        return bcs

    def initial(self, prob, start):
        prob.one.assign(prob.w1, "m", 0.0)

    def jump(self, prob, start, old):
        """The displacement's jump relative to its largest value, at least the displacement of
        the statistical swelling (early on, the displacement is only the surface's): with
        permeation the swelling has its own pace."""
        from mpi4py import MPI

        comm = prob.comm
        jd = comm.allreduce(float(np.abs(start["d"] - old["d"]).max(initial=0.0)), op=MPI.MAX)
        size = comm.allreduce(float(np.abs(old["d"]).max(initial=0.0)), op=MPI.MAX)
        size = max(size, prob.parts[self.name].displacement_scale)
        return jd / max(size, jd, 1e-12)

    def field_outputs(self, prob):
        from ..output.files import solvent_fields

        return solvent_fields(prob)

    def outputs(self, prob):
        from ..output.swelling import SolventSummary

        if prob.scene.bath.other_face is None:
            return (SolventSummary(),)
        from ..output.permeation import SolventFlux

        return (SolventSummary(), SolventFlux(self))

    def mean_flux(self, prob, axis: int):
        """UFL integrand whose integral over the gel is the solvent's volume flux along
        ``axis`` (m/s, per reference area) times the gel's reference volume: the Darcy flux
        w = -k K (grad mu_w + sum_a c_a grad mu_a) of ``_terms``, dimensional (w~ D_ref / L)."""
        sd = prob.parts[self.name]
        U = prob.split(prob.w1)
        w = prob.pullback(U).flux(self.drive(prob, U))
        return -sd.permeability * prob.scales.diffusivity / prob.data.length * w[axis]

    def failure_hint(self, prob):
        """Why Newton may fail from t = 0+ with a very permeable gel: the solvent's
        consolidation coefficient k G far above the ions' D (measured on the paper's gel in
        its bath, D = 1e-7 m^2/s, G = 1e4 Pa, behind the default unstirred layer of 1 um:
        1D runs up to k = 1e-8 m^4/(N s), k G / D = 1e3, and fails at 1e-7 within 4 us,
        its slabs shrinking to the floor)."""
        scene = prob.scene
        if prob.level.domain != "gel+bath":
            return None
        kg = scene.gel.permeability * scene.gel.shear_modulus
        ratio = kg / max(sp.D for sp in scene.species)
        if ratio < 50:
            return None
        return (
            f"gel.permeability = {scene.gel.permeability:g} m^4/(N s) makes the solvent's "
            f"consolidation coefficient k G = {kg:.2g} m^2/s, {ratio:.2g} times the fastest ion's D: "
            "the solvent's flow at t = 0+ across the Debye-resolved interface carries the ions "
            "faster than Newton follows. Such a gel takes up its solvent at once: the instant "
            'solvent (mechanics.solvent = "instant") is this model\'s limit of large permeability'
        )


class InstantSolvent(Block):
    """The null solvent: it follows the network at once (quasi-static; trapped ions swell the
    gel at t = 0+), no field. Its summary says which solvent model ran."""

    name = "solvent"

    def outputs(self, prob):
        from ..output.hooks import Values

        return (Values(solvent="instant", permeability=None),)


def other_solvent_potential(scene, salt: float) -> float:
    """The second bath's solvent chemical potential relative to the first bath's far field
    (Pa; the field m's value on its face, times p_ref): mu_w = p - R T sum_a c_a of each bath,
    other_pressure - R T sum_a (c_a,other - c_a,first) with the first bath at ``salt``."""
    from ...theory.donnan import bath_concentrations
    from ...units import GAS_CONSTANT

    b = scene.bath
    first, other = (sum(bath_concentrations(scene.species, c)) for c in (salt, b.other_salt))
    return b.other_pressure - GAS_CONSTANT * scene.physics.temperature * (other - first)


def constrained_modulus(prob) -> float:
    """Drained constrained (uniaxial-strain) modulus M of the network + mixing energy at the
    reference state, per p_ref: d^2 W / d eps^2 of F = diag(1 + eps, 1, 1), by central
    differences of a complex-step first derivative (the paper's gel: 17.7 kPa)."""
    from ...theory.swelling import gel_energy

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
    from ..mesh import global_h_max

    c = prob.scene.numerics.pressure_stabilisation
    if c <= 0:
        return 0.0
    modulus = constrained_modulus(prob) * prob.mech.p_ref
    return c * global_h_max(prob.smesh.mesh) ** 2 / (prob.scene.gel.permeability * modulus)
