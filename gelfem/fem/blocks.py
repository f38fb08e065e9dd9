"""Field blocks of the finite element levels: each owns its fields, residual terms, boundary
conditions, start values and output quantities (see ``gelfem.levels`` for how a level
composes them and how the runner drives them).

Importing this module does no work and needs no dolfinx: the methods import ``npp_forms`` /
``mechanics`` (ufl, dolfinx) when a problem is built. A block is stateless; what it sets up
for one problem (Constants, material data) it returns from ``setup`` and finds again in
``prob.parts[block.name]``.

Arguments the methods receive:
    prob   the ``chemo_electric.Problem`` (scene, mesh, scales, layout, functions, parts)
    U, V   one temporal copy of the unknown / test function, split by name:
           {"ion_Na": ..., "phi": ..., "d": <vector>}
    Us, Vs the q + 1 temporal copies of a dG(q) slab, each split by name
    old    the slab-start state (one copy, split by name)
    m      measures: ``m.dx`` (gradient terms), ``m.dxl`` (lumped mass/charge terms)
    sl     ``dg_time.Slab`` (Radau nodes, weights, derivative matrix); dt the slab length
    src    None, or src(i) -> (species sources, Poisson source) at node i (manufactured
           solutions only)
Residual terms are returned unscaled (the problem multiplies the sum by L^-d).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..scene import Scene
    from .chemo_electric import Problem


def _var(c: float, variable: str) -> float:
    return math.log(c) if variable == "log" else c


class Block:
    """Null block: every hook does nothing. A new block overrides what it needs."""

    name = "block"
    sets_potential = False  # True: the level's start is the Donnan state (charged gel)

    def fields(self, scene: Scene) -> tuple:
        """(field name, 1) for a scalar, (field name, (n,)) for a vector, in the mixed
        space's order (see ``fem.layout``)."""
        return ()

    def validate(self, scene: Scene) -> None:
        """Raise ``gelfem.scene.SceneError`` for scene values this block cannot take."""

    def setup(self, scene: Scene, mesh: Any, scales: Any) -> Any:
        """Per-problem data (Constants, ...), stored as ``prob.parts[self.name]``."""
        return None

    def steady(self, prob: Problem, U: dict, V: dict, m: Any) -> Any:
        """Residual terms of the equilibrium/steady problem (UFL form or 0)."""
        return 0

    def slab(self, prob: Problem, Us: list, Vs: list, old: dict, sl: Any, dt: Any, m: Any, src: Any) -> Any:
        """Residual terms of one dG(q) slab (UFL form or 0)."""
        return 0

    def dirichlet(self, prob: Problem, space: Any, copies: int) -> list:
        """Dirichlet conditions of this block's fields on ``space`` (``copies`` temporal
        copies of the layout; sub-space of field f in copy j: j * nf + layout.offset(f))."""
        return []

    def set_bath(self, prob: Problem, salt: float) -> None:
        """Boundary values for the bath salt level ``salt`` (mol/m^3)."""

    def initial(self, prob: Problem, start: Any) -> None:
        """Write this block's fields of the start state into ``prob.w1`` (numpy rows; see
        ``chemo_electric.Start``)."""

    def outputs(self, prob: Problem) -> tuple:
        """Output hooks (``fem.outputs.Output``) this block contributes: history columns,
        summary values, files."""
        return ()


def ion_fields(scene: Scene) -> tuple[str, ...]:
    return tuple(f"ion_{sp.name}" for sp in scene.species)


class IonTransport(Block):
    """Nernst-Planck transport of every mobile species (log or concentration variable), in
    the potential "phi" when the level has one, pulled back when it deforms. Bath values on
    `outer` (none in a closed domain)."""

    name = "ions"

    def fields(self, scene):
        return tuple((f, 1) for f in ion_fields(scene))

    def setup(self, scene, mesh, scales):
        from dolfinx import fem
        from petsc4py import PETSc

        from ..theory.donnan import bath_concentrations

        cb = bath_concentrations(scene.species, scene.bath.salt_initial)
        var = scene.numerics.variable
        return [fem.Constant(mesh, PETSc.ScalarType(_var(c / scales.concentration, var))) for c in cb]

    def _D(self, prob, a):
        return prob.data.D[a] * prob.D_field

    def steady(self, prob, U, V, m):
        from . import npp_forms

        pb = prob.pullback(U)
        r = 0
        for a, f in enumerate(ion_fields(prob.scene)):
            r += npp_forms.diffusion(
                U[f], U.get("phi"), V[f], prob.data.z[a], self._D(prob, a), prob.data, m.dx, pb
            )
        return r

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from . import npp_forms

        var = prob.data.variable
        pbs = [prob.pullback(U) for U in Us]
        pb_old = prob.pullback(old)
        r = 0
        for a, f in enumerate(ion_fields(prob.scene)):
            amounts = [pbs[j].amount(npp_forms.concentration(Us[j][f], var)) for j in range(sl.q + 1)]
            amount_old = pb_old.amount(npp_forms.concentration(old[f], var))
            for i in range(sl.q + 1):
                v = Vs[i][f]
                r += npp_forms.slab_mass(i, amounts, amount_old, sl) * v * m.dxl
                r += (
                    dt
                    * sl.weights[i]
                    * npp_forms.diffusion(
                        Us[i][f],
                        Us[i].get("phi"),
                        v,
                        prob.data.z[a],
                        self._D(prob, a),
                        prob.data,
                        m.dx,
                        pbs[i],
                    )
                )
                if src is not None:
                    r -= dt * sl.weights[i] * src(i)[0][a] * v * m.dx
        return r

    def dirichlet(self, prob, space, copies):
        if prob.closed:
            return []
        from dolfinx import fem

        from .. import compat

        bcs = []
        for j in range(copies):
            for f, value in zip(ion_fields(prob.scene), prob.parts[self.name]):
                sub = compat.sub(space, j * prob.nf + prob.layout.offset(f))
                bcs.append(fem.dirichletbc(value, prob.outer_dofs(sub), sub))
        return bcs

    def set_bath(self, prob, salt):
        from ..theory.donnan import bath_concentrations

        for const, c in zip(prob.parts[self.name], bath_concentrations(prob.scene.species, salt)):
            const.value = _var(c / prob.scales.concentration, prob.data.variable)

    def initial(self, prob, start):
        arr = prob.w1.x.array.reshape(-1, prob.nf)
        c_ref, var = prob.scales.concentration, prob.data.variable
        for f, cg, cb in zip(ion_fields(prob.scene), start.c_gel, start.c_bath):
            arr[:, prob.layout.offset(f)] = _var_array(start.inside, cg / c_ref, cb / c_ref, var)

    def outputs(self, prob):
        from .outputs import IonProbes

        return (IonProbes(),)


def _var_array(inside, gel: float, bath: float, variable: str):
    import numpy as np

    return np.where(inside, _var(gel, variable), _var(bath, variable))


class Poisson(Block):
    """Poisson's equation for the potential "phi" (nondimensional, RT/F) with the charge of
    the mobile species and the fixed charge; phi = 0 on `outer` (the bath's far field)."""

    name = "poisson"
    sets_potential = True

    def fields(self, scene):
        return (("phi", 1),)

    def validate(self, scene) -> None:
        from ..scene import check_charged_species

        check_charged_species(scene)

    def _charge_args(self, prob, U):
        from . import npp_forms

        cs = [npp_forms.concentration(U[f], prob.data.variable) for f in ion_fields(prob.scene)]
        return cs, prob.pullback(U)

    def steady(self, prob, U, V, m):
        from . import npp_forms

        cs, pb = self._charge_args(prob, U)
        return npp_forms.poisson(U["phi"], cs, prob.fixed, V["phi"], prob.data, m.dx, m.dxl, pb=pb)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from . import npp_forms

        r = 0
        for i in range(sl.q + 1):  # Poisson holds at every temporal node
            cs, pb = self._charge_args(prob, Us[i])
            r += npp_forms.poisson(
                Us[i]["phi"],
                cs,
                prob.fixed,
                Vs[i]["phi"],
                prob.data,
                m.dx,
                m.dxl,
                None if src is None else src(i)[1],
                pb=pb,
            )
        return r

    def dirichlet(self, prob, space, copies):
        from dolfinx import fem
        from petsc4py import PETSc

        from .. import compat

        bcs = []
        for j in range(copies):
            sub = compat.sub(space, j * prob.nf + prob.layout.offset("phi"))
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), prob.outer_dofs(sub), sub))
        return bcs

    def initial(self, prob, start):
        arr = prob.w1.x.array.reshape(-1, prob.nf)
        arr[:, prob.layout.offset("phi")] = _var_array(start.inside, start.y, 0.0, "concentration")

    def outputs(self, prob):
        from .outputs import PotentialProbes

        return (PotentialProbes(),)


class NetworkMechanics(Block):
    """The gel's displacement "d" (dim components): quasi-static balance of the network +
    mixing stress and the ions' osmotic pressure in the gel, a stiffened harmonic mesh
    motion in the bath; every transport term is pulled back by it (``prob.pullback``)."""

    name = "mechanics"

    def fields(self, scene):
        return (("d", (scene.geometry.dim,)),)

    def setup(self, scene, mesh, scales):
        from . import mechanics

        return mechanics.setup(scene, mesh, scales)

    def steady(self, prob, U, V, m):
        from . import mechanics

        return mechanics.residual(U, V, prob, m.dx)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        from . import mechanics

        # quasi-static balance at every temporal node, like Poisson
        return sum(mechanics.residual(Us[j], Vs[j], prob, m.dx) for j in range(sl.q + 1))

    def dirichlet(self, prob, space, copies):
        from . import mechanics

        return mechanics.dirichlet(prob, space, copies)

    def set_bath(self, prob, salt):
        from . import mechanics

        mechanics.set_bath(prob.mech, prob.scene.species, salt, prob.scales.concentration)

    def initial(self, prob, start):
        from . import mechanics

        mechanics.homogeneous_guess(prob, start.stretch)

    def outputs(self, prob):
        from .swelling import Recorder

        return (Recorder(),)
