"""Blocks of the Debye-resolved levels: Nernst-Planck transport of the mobile ions in their
own variable (``numerics.variable``: ln c or c) and Poisson's equation for the potential.
The forms are ``fem.forms.npp``."""

from __future__ import annotations

import math

import numpy as np

from ..layout import Field
from .base import BathHeldTransport, Block


def _var(c: float, variable: str) -> float:
    return math.log(c) if variable == "log" else c


def ion_fields(scene) -> tuple[str, ...]:
    return tuple(f"ion_{sp.name}" for sp in scene.species)


class IonTransport(BathHeldTransport):
    """Nernst-Planck transport of every mobile species (log or concentration variable), in
    the potential "phi" when the level has one, pulled back when it deforms. Bath values on
    `outer` (none in a closed domain)."""

    name = "ions"
    two_baths = True

    def field_names(self, scene):
        return ion_fields(scene)

    def bath_value(self, c, scene):
        return _var(c, scene.numerics.variable)

    def concentrations(self, prob, U):
        from ..forms.npp import concentration

        return [concentration(U[f], prob.data.variable) for f in ion_fields(prob.scene)]

    def log_concentrations(self, prob, values):
        cols = [values[f] for f in ion_fields(prob.scene)]
        arr = np.stack(cols, axis=-1)
        return arr if prob.data.variable == "log" else np.log(arr)

    def ion_forces(self, prob, U):
        import ufl

        from ..forms import npp

        grad = lambda f: prob.data.length * ufl.grad(f)  # noqa: E731
        phi = U.get("phi")
        return [
            npp.flux(U[f], phi, z, prob.data.variable, grad)
            for f, z in zip(ion_fields(prob.scene), prob.data.z)
        ]

    def _D(self, prob, a):
        return prob.data.D[a] * prob.D_field

    def _diffusion(self, prob, U, V, a, f, m):
        from ..forms import npp

        return npp.diffusion(
            U[f], U.get("phi"), V[f], prob.data.z[a], self._D(prob, a), prob.data, m.dx, prob.pullback(U)
        )

    def steady(self, prob, U, V, m):
        return sum(self._diffusion(prob, U, V, a, f, m) for a, f in enumerate(ion_fields(prob.scene)))

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from ..forms import npp

        var = prob.data.variable
        pbs = [prob.pullback(U) for U in Us]
        pb_old = prob.pullback(old)
        r = 0
        for a, f in enumerate(ion_fields(prob.scene)):
            amounts = [pbs[j].amount(npp.concentration(Us[j][f], var)) for j in range(sl.q + 1)]
            amount_old = pb_old.amount(npp.concentration(old[f], var))
            for i in range(sl.q + 1):
                v = Vs[i][f]
                r += npp.slab_mass(i, amounts, amount_old, sl) * v * m.dxl
                r += dt * sl.weights[i] * self._diffusion(prob, Us[i], Vs[i], a, f, m)
                if src is not None:
                    r -= dt * sl.weights[i] * src(i)[0][a] * v * m.dx
        return r

    def exchange(self, prob, salt_old, salt_new):
        """The bath's nodes take the new salt: every concentration scales by new/old."""
        ratio = salt_new / salt_old
        for f in ion_fields(prob.scene):
            outside = prob.first_bath(f)
            vals = prob.one.values(prob.w1, f)
            vals[outside] = (
                vals[outside] + math.log(ratio) if prob.data.variable == "log" else vals[outside] * ratio
            )
            prob.one.assign(prob.w1, f, vals)
        prob.w1.x.scatter_forward()

    def initial(self, prob, start):
        c_ref, var = prob.scales.concentration, prob.data.variable
        for f, cg, cb in zip(ion_fields(prob.scene), start.c_gel, start.c_bath):
            gel = prob.inside(f)
            prob.one.assign(prob.w1, f, np.where(gel, _var(cg / c_ref, var), _var(cb / c_ref, var)))

    def jump(self, prob, start, old):
        local = max((float(np.abs(start[f] - old[f]).max(initial=0.0)) for f in ion_fields(prob.scene)))
        from mpi4py import MPI

        return prob.comm.allreduce(local, op=MPI.MAX)

    def field_outputs(self, prob):
        from ..output.files import concentration_fields

        return concentration_fields(prob)

    def outputs(self, prob):
        from ..output.hooks import GelIons, MinConcentration

        return (GelIons(), MinConcentration())


class Poisson(Block):
    """Poisson's equation for the potential "phi" (nondimensional, RT/F) with the charge of
    the mobile species and the fixed charge; phi = 0 on `outer` (the bath's far field; with
    a second bath, on the first bath's faces) where no other block sets it (an electrode)."""

    name = "poisson"
    sets_potential = True
    resolves_debye = True
    two_baths = True  # phi = 0 on the first bath's faces only (``FloatingFace`` on the other)

    def fields(self, scene):
        return (Field("phi"),)

    def validate(self, scene) -> None:
        from ...scene import check_charged_species

        check_charged_species(scene)

    def _poisson(self, prob, U, V, m, source=None):
        from ..forms import npp

        cs = prob.concentrations(U)
        return npp.poisson(
            U["phi"], cs, prob.fixed, V["phi"], prob.data, m.dx, m.dxl, source, pb=prob.pullback(U)
        )

    def steady(self, prob, U, V, m):
        return self._poisson(prob, U, V, m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        # Poisson holds at every temporal node
        return sum(
            self._poisson(prob, Us[i], Vs[i], m, None if src is None else src(i)[1]) for i in range(sl.q + 1)
        )

    def dirichlet(self, prob, space, copies):
        from dolfinx import fem
        from petsc4py import PETSc

        bcs = []
        for j in range(copies):
            sub = space.sub("phi", j)
            dofs = prob.bath_dofs(sub, "phi", steady=space is prob.one)
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))
        return bcs

    def initial(self, prob, start):
        prob.one.assign(prob.w1, "phi", np.where(prob.inside("phi"), start.y, 0.0))

    def field_outputs(self, prob):
        from ..output.files import potential_fields

        return potential_fields(prob)

    def outputs(self, prob):
        from ..output.hooks import PotentialProbes

        return (PotentialProbes(),)
