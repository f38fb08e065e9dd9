"""Blocks of the electroneutral levels: ion transport in electrochemical potentials and the
potential as the multiplier of electroneutrality (no Poisson equation, no Debye layer).

Variables per mobile species a: mu_a = ln c~_a + z_a phi (c~ = c/c_ref, phi = F psi/RT), so
c_a = exp(mu_a - z_a phi) > 0 and the Nernst-Planck flux is -D_a c_a grad mu_a. The
potential's row is electroneutrality node by node (lumped),
    J sum_a z_a c_a + z_fix c_fix0 = 0          (J = 1 on a fixed domain),
whose left side falls strictly with phi (derivative -J sum z^2 c): every node has one root.
On the gel's surface mu_a is the bath's ln c~_a, so the nodal root there is the Donnan state
of the bath and the local fixed charge (c_A0/J on a deforming gel); at equilibrium (mu
uniform) every node is Donnan on any mesh.
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import Field
from .base import BATH, GEL, BathHeldTransport, Block


def mu_fields(scene) -> tuple[str, ...]:
    return tuple(f"mu_{sp.name}" for sp in scene.species)


class ElectrochemicalTransport(BathHeldTransport):
    """Nernst-Planck transport of every mobile species in its electrochemical potential
    "mu_<name>" (needs the potential "phi" of ``Electroneutrality``); the bath's ln c~ on
    `outer`."""

    name = "electrochemical"
    two_baths = True

    def field_names(self, scene):
        return mu_fields(scene)

    def concentrations(self, prob, U):
        """c = exp(mu - z phi), in a bath on the mesh (``BathElectroneutrality``) with the
        bath's side of the potential in the bath's cells."""
        import ufl

        zs = prob.data.z
        gel = [ufl.exp(U[f] - z * U["phi"]) for f, z in zip(mu_fields(prob.scene), zs)]
        if "phi_bath" not in U:
            return gel
        chi = prob.in_gel
        return [
            chi * c + (1 - chi) * ufl.exp(U[f] - z * U["phi_bath"])
            for c, f, z in zip(gel, mu_fields(prob.scene), zs)
        ]

    def log_concentrations(self, prob, values):
        """Nodal ln c~: the gel's side at the gel's nodes (its surface included), the bath's
        elsewhere."""
        phi = values["phi"]
        if "phi_bath" in values:
            gel = prob.inside("phi")[: np.shape(phi)[0]] if np.ndim(phi) else True
            phi = np.where(gel, phi, values["phi_bath"])
        return np.stack([values[f] - z * phi for f, z in zip(mu_fields(prob.scene), prob.data.z)], axis=-1)

    def bath_value(self, c, scene):
        return math.log(c)

    def ion_forces(self, prob, U):
        import ufl

        L = prob.data.length
        return [c * L * ufl.grad(U[f]) for c, f in zip(prob.concentrations(U), mu_fields(prob.scene))]

    def exchange(self, prob, salt_old, salt_new):
        """A bath on the mesh takes the new salt at its nodes: every mu shifts by ln(new/old)."""
        shift = math.log(salt_new / salt_old)
        for f in mu_fields(prob.scene):
            outside = prob.first_bath(f)
            vals = prob.one.values(prob.w1, f)
            vals[outside] += shift
            prob.one.assign(prob.w1, f, vals)
        prob.w1.x.scatter_forward()

    def _flux(self, prob, U, V, a, f, m):
        import ufl

        L = prob.data.length
        c = prob.concentrations(U)[a]
        drive = prob.data.D[a] * prob.D_field * c * L * ufl.grad(U[f])
        return ufl.inner(prob.pullback(U).flux(drive), L * ufl.grad(V[f])) * m.dx

    def steady(self, prob, U, V, m):
        return sum(self._flux(prob, U, V, a, f, m) for a, f in enumerate(mu_fields(prob.scene)))

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from ..forms.npp import slab_mass

        pbs = [prob.pullback(U) for U in Us]
        cs = [prob.concentrations(U) for U in Us]
        cs_old = prob.concentrations(old)
        pb_old = prob.pullback(old)
        r = 0
        for a, f in enumerate(mu_fields(prob.scene)):
            amounts = [pbs[j].amount(cs[j][a]) for j in range(sl.q + 1)]
            for i in range(sl.q + 1):
                r += slab_mass(i, amounts, pb_old.amount(cs_old[a]), sl) * Vs[i][f] * m.dxl
                r += dt * sl.weights[i] * self._flux(prob, Us[i], Vs[i], a, f, m)
        return r

    def initial(self, prob, start):
        """Equilibrium: every electrochemical potential is the bath's, everywhere."""
        for f, cb in zip(mu_fields(prob.scene), start.c_bath):
            prob.one.assign(prob.w1, f, math.log(cb / prob.scales.concentration))

    def jump(self, prob, start, old):
        from mpi4py import MPI

        d = np.abs(self.log_concentrations(prob, start) - self.log_concentrations(prob, old))
        return prob.comm.allreduce(float(d.max(initial=0.0)), op=MPI.MAX)

    def field_outputs(self, prob):
        from ..output.files import concentration_fields

        return concentration_fields(prob)

    def outputs(self, prob):
        from ..output.hooks import GelIons, MinConcentration, Values

        return (GelIons(), MinConcentration(), Values(variable="electrochemical potential"))


class Electroneutrality(Block):
    """The potential "phi" as the multiplier of electroneutrality (lumped rows, every
    temporal node); no boundary condition (the surface's Donnan jump follows from mu)."""

    name = "electroneutrality"
    two_baths = True
    sets_potential = True

    def fields(self, scene):
        return (Field("phi"),)

    def validate(self, scene) -> None:
        from ...scene import check_charged_species

        check_charged_species(scene)

    def _row(self, prob, U, V, m):
        from ..forms.npp import charge

        cs = self._side(prob, U)
        return charge(cs, prob.fixed, prob.data, prob.pullback(U)) * V["phi"] * m.dxl(GEL)

    def _side(self, prob, U) -> list:
        """The gel's side of the concentrations (in the gel's cells, where the row lives)."""
        import ufl

        return [ufl.exp(U[f] - z * U["phi"]) for f, z in zip(mu_fields(prob.scene), prob.data.z)]

    def steady(self, prob, U, V, m):
        return self._row(prob, U, V, m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        return sum(self._row(prob, Us[i], Vs[i], m) for i in range(sl.q + 1))

    def dirichlet(self, prob, space, copies):
        """phi = 0 at the nodes of no gel cell (a bath on the mesh: its rows are the bath's)."""
        return _off_side(prob, space, copies, "phi", GEL)

    def initial(self, prob, start):
        prob.one.assign(prob.w1, "phi", np.where(prob.inside("phi"), start.y, 0.0))

    def field_outputs(self, prob):
        from ..output.files import potential_fields

        return potential_fields(prob)

    def outputs(self, prob):
        from ..output.hooks import SurfacePotentials

        return (SurfacePotentials(),)


class BathElectroneutrality(Block):
    """A bath at rest on the mesh, without its double layer (the thin-double-layer limit):
    the bath's side of the potential, "phi_bath", the multiplier of the bath's
    electroneutrality sum z c = 0 in its cells. The electrochemical potentials (and the ion
    fluxes) are continuous across the gel's surface, the potential jumps there: at a
    surface node phi - phi_bath is the Donnan potential of the local state."""

    name = "bath_electroneutrality"
    two_baths = True

    def fields(self, scene):
        return (Field("phi_bath"),)

    def _row(self, prob, U, V, m):
        import ufl

        cs = [ufl.exp(U[f] - z * U["phi_bath"]) for f, z in zip(mu_fields(prob.scene), prob.data.z)]
        rho = sum(z * c for z, c in zip(prob.data.z, cs))
        return prob.pullback(U).amount(rho) * V["phi_bath"] * m.dxl(BATH)

    def steady(self, prob, U, V, m):
        return self._row(prob, U, V, m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        return sum(self._row(prob, Us[i], Vs[i], m) for i in range(sl.q + 1))

    def dirichlet(self, prob, space, copies):
        """phi_bath = 0 at the nodes of no bath cell."""
        return _off_side(prob, space, copies, "phi_bath", BATH)

    def initial(self, prob, start):
        prob.one.assign(prob.w1, "phi_bath", 0.0)


def _off_side(prob, space, copies: int, name: str, tag: int) -> list:
    """``name`` = 0 at the nodes that touch no cell of ``tag`` (every copy); none on a
    domain of one kind of cell."""
    from dolfinx import fem
    from petsc4py import PETSc

    bcs = []
    for j in range(copies):
        sub = space.sub(name, j)
        dofs = prob.dofs_off(sub, tag)
        if prob.comm.allreduce(len(dofs)) == 0:
            return []
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))
    return bcs
