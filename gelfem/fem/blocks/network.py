"""Blocks of the deforming levels: the gel's network (displacement "d", quasi-static balance
of the network + mixing stress and the ions' osmotic pressure) and, for a gel in its bath,
the bath's mesh motion (a stiffened harmonic extension of the gel's displacement).

Transport is Lagrangian: ions move with the mesh (the network in the gel; in the bath the
mesh motion is a smooth extension, and ions carried by it are conserved too), so the
pulled-back Nernst-Planck equations have no convective term and every amount J c is exact.
The reference configuration is the gel equilibrated in the initial bath (prestretch
lambda_0 of the statistical theory), so nothing moves before t = 0. The forms are
``fem.forms.mech``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..layout import Field
from .base import BATH, GEL, Block

# bath mesh-motion stiffness relative to the gel's shear modulus, for the largest cells;
# smaller cells are stiffer by (V_max/V)^STIFFENING (Jacobian-based stiffening, Tezduyar), so
# the tiny cells at the gel's corners move almost rigidly instead of taking the corner
# singularity of a harmonic extension (which inverts them: Newton then diverges). Exponent 1
# also makes the thin Debye-layer cells a stiff skin (the gel's corner then deviates 1e-3 from
# a homogeneous stretch); 0.5 keeps that below 2e-5 and still converges.
KAPPA_RELATIVE = 1e-6
STIFFENING = 0.5


@dataclass
class MechData:
    material: object  # theory.swelling.Material
    prestretch: float
    p_ref: float  # Pa, R T c_ref
    bath: list  # Constants: nondimensional bath concentration per species
    couple_ions: bool
    eigen_pressure: object  # Constant: prescribed pi / p_ref (couple_ions = false)
    initial_pressure: float  # Pa: Donnan pressure of the initial bath (held by the reference)
    boundary: str


# mechanics.boundary -> the gel faces x = s gel/2 it holds (walls: the normal component,
# clamped and clamped-end: every component)
HELD_FACES = {"walls": (1, -1), "clamped": (1, -1), "clamped-end": (-1,)}


def gel_extents(g) -> tuple:
    from ...geometry.shapes import extents

    return extents(g.shape, g.dim, g.gel)


class NetworkMechanics(Block):
    """The gel's displacement "d" (dim components), balance in the gel's cells. Symmetry
    planes hold the normal component; ``mechanics.boundary`` "walls" / "clamped" hold the
    normal / every component on the gel faces x = +-gel/2 ("clamped-end": every component on
    x = -gel/2). ``mechanics.couple_ions = false``
    replaces the osmotic pressure by ``mechanics.eigen_pressure``: from the start
    (``switch_at_exchange = False``: the equilibrium already holds it) or from t = 0 (a
    load switched on at the bath exchange, which the solvent must follow: consolidation)."""

    name = "mechanics"
    deforms = True
    two_baths = True  # a membrane between two baths (its pore pressure: the solvent's)

    def __init__(self, switch_at_exchange: bool = False) -> None:
        self.switch_at_exchange = switch_at_exchange

    def fields(self, scene):
        # numerics.displacement_degree (None: numerics.degree); 2 beside P1: a stable pair
        return (Field("d", (scene.geometry.dim,), scene.numerics.displacement_degree),)

    def setup(self, scene, mesh, scales):
        from dolfinx import fem
        from petsc4py import PETSc

        from ...theory.donnan import bath_concentrations, donnan_state
        from ...theory.swelling import BathIons, Material, prestretch

        mat = Material.from_scene(scene)
        p_ref = scales.pressure
        cb = bath_concentrations(scene.species, scene.bath.salt_initial)
        z = tuple(sp.z for sp in scene.species)
        pi0 = donnan_state(
            z, cb, scene.gel.fixed_charge, temperature=scene.physics.temperature
        ).osmotic_pressure
        m = scene.mechanics
        load = pi0 if self.switch_at_exchange else m.eigen_pressure
        return MechData(
            mat,
            prestretch(mat, scene.gel.fixed_charge, BathIons.from_scene(scene)),
            p_ref,
            [fem.Constant(mesh, PETSc.ScalarType(c / scales.concentration)) for c in cb],
            m.couple_ions,
            fem.Constant(mesh, PETSc.ScalarType(load / p_ref)),
            pi0,
            m.boundary,
        )

    def pressure(self, prob, U):
        """The osmotic pressure pi / p_ref that the network balances (prescribed when the
        ions are decoupled)."""
        from ..forms import mech

        md = prob.parts[self.name]
        if md.couple_ions:
            return mech.osmotic_pressure(prob.concentrations(U), md.bath)
        return md.eigen_pressure

    def residual(self, prob, U, V, m):
        from ..forms import mech

        md, L = prob.parts[self.name], prob.data.length
        F = mech.deformation_gradient(U["d"], L, prob.nd)
        P_net = mech.network_stress(F, md.material, md.prestretch, md.p_ref, prob.nd)
        if prob.scene.mechanics.maxwell_stress:
            P_net = P_net + mech.maxwell_piola(F, U["phi"], prob.data.ell2, L)
        return mech.gel_balance(F, P_net, self.pressure(prob, U), V["d"], L, m.dx(GEL))

    def steady(self, prob, U, V, m):
        return self.residual(prob, U, V, m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        # quasi-static balance at every temporal node, like Poisson
        return sum(self.residual(prob, Us[j], Vs[j], m) for j in range(sl.q + 1))

    def dirichlet(self, prob, space, copies):
        """Normal component 0 on each symmetry plane; on the gel faces normal to x: "walls"
        the normal component (frictionless walls), "clamped" every component (glued)."""
        from ..mesh import facets_at

        smesh = prob.smesh
        every = range(prob.nd)
        groups = [(facets_at(smesh, smesh.groups["symmetry"], i, 0.0), [i]) for i in every]
        boundary = prob.scene.mechanics.boundary
        if boundary in HELD_FACES:
            half = gel_extents(prob.scene.geometry)[0] / 2
            tag = smesh.groups["gel_surface"]
            faces = np.concatenate([facets_at(smesh, tag, 0, s * half) for s in HELD_FACES[boundary]])
            groups.append((faces, [0] if boundary == "walls" else every))
        return displacement_conditions(prob, space, copies, groups)

    def set_bath(self, prob, salt):
        from ...theory.donnan import bath_concentrations

        md = prob.parts[self.name]
        for const, c in zip(md.bath, bath_concentrations(prob.scene.species, salt)):
            const.value = c / prob.scales.concentration

    def exchange(self, prob, salt_old, salt_new):
        md = prob.parts[self.name]
        if self.switch_at_exchange and not md.couple_ions:
            md.eigen_pressure.value = prob.scene.mechanics.eigen_pressure / md.p_ref

    def initial(self, prob, start):
        homogeneous_guess(prob, start.stretch)

    def failure_hint(self, prob):
        if prob.scene.mechanics.boundary != "clamped" or prob.scene.geometry.dim == 1:
            return None
        return (
            "mechanics.boundary = \"clamped\" glues the gel's x-faces: where a glued face meets a "
            "free one the strain is unbounded, and on a mesh graded to the Debye length there "
            "Newton cannot follow the gel's instant swelling at t = 0+ (J <= 0 in the corner "
            "cells); use \"walls\" (normal displacement fixed)"
        )

    def field_outputs(self, prob):
        from ..output.files import deformation_fields

        return deformation_fields(prob)

    def outputs(self, prob):
        from ..output.bending import shape_outputs
        from ..output.swelling import ElectricTraction, Recorder

        traction = (ElectricTraction(),) if prob.scene.mechanics.maxwell_stress else ()
        return (Recorder(), *traction, *shape_outputs(prob))


class BathMeshMotion(Block):
    """The bath's part of the displacement "d" (a field of ``NetworkMechanics``): a harmonic
    extension stiffened in small cells; d = 0 on `outer`."""

    name = "bath_motion"
    two_baths = True  # d = 0 on every outer face, the second bath's too

    def setup(self, scene, mesh, scales):
        from mpi4py import MPI

        from ...theory.swelling import Material

        kappa = cell_volumes(mesh)
        largest = mesh.comm.allreduce(float(kappa.x.array.max(initial=0.0)), op=MPI.MAX)
        G = Material.from_scene(scene).shear_modulus
        kappa.x.array[:] = KAPPA_RELATIVE * G / scales.pressure * (largest / kappa.x.array) ** STIFFENING
        kappa.x.scatter_forward()
        return kappa

    def _motion(self, prob, U, V, m):
        from ..forms import mech

        return mech.mesh_motion(U["d"], V["d"], prob.parts[self.name], prob.data.length, m.dx(BATH))

    def steady(self, prob, U, V, m):
        return self._motion(prob, U, V, m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        return sum(self._motion(prob, Us[j], Vs[j], m) for j in range(sl.q + 1))

    def dirichlet(self, prob, space, copies):
        every = list(range(prob.nd))
        return displacement_conditions(
            prob, space, copies, [(prob.smesh.facet_tags.find(prob.smesh.groups["outer"]), every)]
        )


def displacement_conditions(prob, space, copies: int, groups) -> list:
    """d_i = 0 on the facets of each (facets, components) of ``groups``, every copy. Locating
    dofs is collective: every rank calls it, also with no local facets."""
    from dolfinx import fem
    from petsc4py import PETSc

    from ... import compat

    fdim = prob.smesh.mesh.topology.dim - 1
    bcs = []
    for j in range(copies):
        subs = space.subs("d", j)
        for facets, comps in groups:
            for i in comps:
                dofs = compat.locate_dofs_topological(subs[i], fdim, np.asarray(facets, np.int32))
                bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, subs[i]))
    return bcs


def cell_volumes(mesh):
    """DG0 function holding each cell's volume (m^dim)."""
    import ufl
    from dolfinx import fem

    from ... import compat
    from ..output.probes import assembled_array

    V0 = compat.function_space(mesh, compat.element("DG", compat.cell_name(mesh), 0))
    vol = fem.Function(V0)
    vol.x.array[:] = assembled_array(compat.form(ufl.TestFunction(V0) * ufl.dx(domain=mesh)))
    return vol


def gel_forms(prob, dx):
    """Compiled forms of the state w1: gel volume now and in the reference, fixed charge in
    the deformed gel (int c_A dv = int (c_A0/J) J dV)."""
    from dolfinx import fem
    from petsc4py import PETSc

    from ... import compat

    gel = dx(GEL)
    J = prob.pullback(prob.split(prob.w1)).J
    one = fem.Constant(prob.smesh.mesh, PETSc.ScalarType(1.0))
    return {
        "volume": compat.form(J * gel),
        "volume0": compat.form(one * gel),
        "fixed_charge": compat.form(prob.fixed / J * J * gel),
        "fixed_charge0": compat.form(prob.fixed * gel),
    }


def homogeneous_guess(prob, stretch: float) -> None:
    """Displacement of a homogeneous isotropic stretch of the gel, extended into the bath by
    factors that fall linearly to zero at the outer boundary: the statistical theory's state
    as Newton's start (exact in the gel, zero on `outer`)."""
    x = prob.one.coordinates("d")[:, : prob.nd]
    a = np.array(gel_extents(prob.scene.geometry)) / 2
    b = np.array(prob.scene.geometry.bath) / 2
    fall = np.clip((b - np.abs(x)) / (b - a), 0.0, 1.0)  # 1 over the gel's span
    d = np.empty((len(x), prob.nd))
    for i in range(prob.nd):
        own = (stretch - 1.0) * np.clip(x[:, i], -a[i], a[i])
        others = np.prod(np.delete(fall, i, axis=1), axis=1) if prob.nd > 1 else 1.0
        d[:, i] = own * fall[:, i] * others / prob.data.length
    prob.one.assign(prob.w1, "d", d)
    prob.w1.x.scatter_forward()
