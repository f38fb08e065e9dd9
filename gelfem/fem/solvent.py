"""The solvent block of the chemo-electro-mechanical level: Darcy permeation of the gel
(``[mechanics] solvent = "darcy"``), the porous-media level's physics on the gel in its bath.

Field "m": the solvent's chemical potential relative to the bath's far field, per p_ref,
    m = (mu_w + R T sum_a c_a,bath) / p_ref,       mu_w = p - R T sum_a c_a,
so that the pore pressure is p~ = m + sum_a (c~_a - c~_a,bath) = m + pi~. In the bath the
solvent is at rest: there mu_w is uniform (also across the bath side of the Donnan layer,
where the osmotic pressure balances the Maxwell stress), m = 0. It is imposed as a Dirichlet
condition on every node of a bath cell, which includes the gel/bath interface: continuity of
the solvent's chemical potential with the bath's. The resolved Donnan layer carries the jump
of the ions, hence of the osmotic pressure pi, while m stays continuous.

In the gel (reference configuration, K = J C^-1, nondimensional; k~ = k p_ref / D_ref as in
``electroneutral``):
    d_t J + Div( -k~ K Grad m ) = 0                  incompressible network and solvent
    the ions also carried by the solvent: their flux gains -c_a k~ K Grad m
    the balance: Div( P_net - (m + pi) J F^-T ) = 0  (``mechanics`` holds P_net - pi J F^-T;
                                                      this block adds the -m J F^-T part)
With m = 0 everywhere this is the quasi-static (instant) model; the steady state of the
Darcy model is m = 0, i.e. the instant model's equilibrium, which is the statistical theory.

``mechanics.solvent = "instant"`` (the default): the block has no field and adds nothing;
its output hook still writes ``solvent: "instant"`` into the summary.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .blocks import Block, ion_fields
from .outputs import Output


@dataclass(frozen=True)
class SolventData:
    permeability: float  # k~ = k p_ref / D_ref
    carry_ions: bool  # ions carried by the solvent (False: with the network, tests only)
    displacement_scale: float  # nondimensional displacement of the statistical swelling


def swelling_displacement(scene, length: float) -> float:
    """|Q^(1/dim) - 1| times the gel's largest half-side, per ``length``: the scale the slab
    control measures the displacement's jumps against (0 when there is no equilibrium or no
    swelling, e.g. an eigen-pressure load without a salt change)."""
    from ..theory.swelling import BathIons, Material, swelling_ratio

    g = scene.geometry
    try:
        Q = swelling_ratio(
            Material.from_scene(scene), scene.gel.fixed_charge, BathIons.from_scene(scene), dim=g.dim
        )
    except (ValueError, RuntimeError, ArithmeticError):
        return 0.0
    return abs(Q ** (1.0 / g.dim) - 1.0) * max(g.gel) / 2 / length if np.isfinite(Q) else 0.0


def failure_hint(scene) -> str | None:
    """Why Newton may fail from t = 0+ with a very permeable gel, for the failure message:
    the solvent's consolidation coefficient k G far above the ions' D (measured on the paper's
    1D gel, D = 1e-7 m^2/s: runs up to k = 5e-10 m^4/(N s), k G / D = 50, fails at 1e-9, where
    slabs shrink to 4e-12 s by t = 1e-9 s); None otherwise."""
    if not darcy(scene):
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


def darcy(scene) -> bool:
    return scene.mechanics.solvent == "darcy"


class SolventFlow(Block):
    """Darcy flow of the solvent in the gel (field "m"), the bath's solvent at rest."""

    name = "solvent"

    def __init__(self, carry_ions: bool = True) -> None:
        self.carry_ions = carry_ions  # False only to compare with the instant level

    def fields(self, scene):
        return (("m", 1),) if darcy(scene) else ()

    def setup(self, scene, mesh, scales):
        if not darcy(scene):
            return None
        k = scene.gel.permeability * scales.pressure / scales.diffusivity
        return SolventData(k, self.carry_ions, swelling_displacement(scene, scales.length))

    def _terms(self, prob, U, V, m) -> tuple:
        """(transport terms: Darcy and ion convection, algebraic: pore pressure in the balance)
        of one temporal copy, integrated over the gel."""
        import ufl

        from ..geometry.box import GROUPS
        from . import mech_forms, npp_forms

        sd, L = prob.parts[self.name], prob.data.length
        gel = m.dx(GROUPS["gel"])
        pb = prob.pullback(U)
        grad_m = L * ufl.grad(U["m"])
        transport = sd.permeability * ufl.inner(pb.flux(grad_m), L * ufl.grad(V["m"])) * gel
        if sd.carry_ions:
            for f in ion_fields(prob.scene):
                c = npp_forms.concentration(U[f], prob.data.variable)
                transport += sd.permeability * ufl.inner(pb.flux(c * grad_m), L * ufl.grad(V[f])) * gel
        F = mech_forms.deformation_gradient(U["d"], L, prob.nd)
        pore = -U["m"] * pb.J * ufl.inner(ufl.inv(F).T, L * ufl.grad(V["d"])) * gel
        return transport, pore

    def steady(self, prob, U, V, m):
        if prob.parts.get(self.name) is None:
            return 0
        transport, pore = self._terms(prob, U, V, m)
        return transport + pore

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        if prob.parts.get(self.name) is None:
            return 0
        from ..geometry.box import GROUPS
        from .npp_forms import slab_mass

        volumes = [prob.pullback(U).J for U in Us]
        volume_old = prob.pullback(old).J
        r = 0
        for i in range(sl.q + 1):
            transport, pore = self._terms(prob, Us[i], Vs[i], m)
            r += slab_mass(i, volumes, volume_old, sl) * Vs[i]["m"] * m.dxl(GROUPS["gel"])
            r += dt * sl.weights[i] * transport + pore  # the balance at every node
        return r

    def dirichlet(self, prob, space, copies):
        """m = 0 on every node of a bath cell (the interface included)."""
        if prob.parts.get(self.name) is None:
            return []
        from dolfinx import fem
        from petsc4py import PETSc

        from .. import compat
        from ..geometry.box import GROUPS

        smesh = prob.smesh
        bath = smesh.cell_tags.find(GROUPS["bath"])
        tdim = smesh.mesh.topology.dim
        smesh.mesh.topology.create_connectivity(tdim, tdim)  # dolfinx 0.9 asks for it (cells)
        bcs = []
        for j in range(copies):
            sub = compat.sub(space, j * prob.nf + prob.layout.offset("m"))
            dofs = compat.locate_dofs_topological(sub, tdim, bath)
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, sub))
        return bcs

    def initial(self, prob, start):
        if "m" in prob.layout:
            prob.w1.x.array.reshape(-1, prob.nf)[:, prob.layout.offset("m")] = 0.0

    def outputs(self, prob):
        return (SolventSummary(),)


class SolventSummary(Output):
    """summary.json: which solvent model ran (``solvent``: "darcy" | "instant"), the
    permeability of a Darcy run, and whether V/V0 rose monotonically."""

    order = 45

    def summary(self, run):
        s = run.prob.scene
        out = {"solvent": s.mechanics.solvent, "permeability": None}
        if darcy(s):
            out["permeability"] = s.gel.permeability
        q = run.column("swelling_ratio")
        if len(q) > 1:
            # monotone up to the slabs' time error: measured dips of 6.7e-7 of the swelling at
            # tolerance 1e-3, 1.4e-5 at 1e-2 (1D paper gel)
            slack = 0.1 * s.time.tolerance * max(float(np.abs(q - 1).max()), 1e-300)
            out["swelling_monotone"] = bool(np.all(np.diff(q) >= -slack))
        return out
