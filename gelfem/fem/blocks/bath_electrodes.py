"""Reversible electrodes on the stagnant-bath electroneutral rung (``model = "electroneutral"``
or ``"porous-media"`` with ``bath.transport = "diffusion"``): the bath on the mesh without
its double layer, so an electrode has none either.

The rung's unknowns are the electrochemical potentials mu_a = ln c~_a + z_a phi_bath and the
bath's potential, the multiplier of the bath's electroneutrality (lumped, node by node). A
reversible electrode holds the bath's composition at its face and passes the current
density i(t) into the cell. Both enter the ions' rows as a natural condition, as on the
second bath's face (``membrane.ReservoirFace``): the outward flux of species a is

    j~_a . n = K (c~_a - c~_a,b) - w_a i~,     i~ = i L / (F D_ref c_ref),
    w_a = z_a D_a c_a,b / sum_b z_b^2 D_b c_b,b,

with the same stiff K = 1e8 D_max / L (the face's concentrations are the bath's to ~1e-8).
The current it passes, -sum_a z_a j~_a . n = i~ - K sum_a z_a (c~_a - c~_a,b), is i~ exactly,
since the bath's electroneutrality holds at the face's nodes and the held bath is neutral:
the current balance (the charge-weighted sum of the ions' rows) takes i as its Neumann value
and the potential there floats. The split w_a is the migration current's in the held bath
(sum z_a w_a = 1), so the stiff term carries the diffusion current alone. The face is a face
of the outer box, which the bath's mesh motion keeps in place (no pull-back of ds).

A blocking electrode needs the double layer that forms on it: not on this rung (scene
validation exits 2 with that reason). Waveforms, breakpoints and history columns are the
Debye-resolved levels' (``blocks.electrodes.Electrodes``), the potential the bath's.
"""

from __future__ import annotations

from ...units import FARADAY
from .electrodes import Electrodes, electrode_measure, electrodes
from .membrane import RESERVOIR_EXCHANGE


class BathElectrodes(Electrodes):
    name = "electrodes"

    def validate(self, scene) -> None:
        from ...scene import SceneError

        for k, e in enumerate(electrodes(scene)):
            if e.kind != "reversible":
                raise SceneError(
                    f'electrodes[{k}].kind: "{e.kind}" needs the double layer that forms on the '
                    f"electrode, which model = {scene.model!r} (electroneutral) has not; allowed: "
                    '"reversible", or a Debye-resolved model (chemo-electric, chemo-electro-mechanical)'
                )

    def boundaries(self, prob, field, steady):
        """The ions' variables take no bath value on an electrode (their exchange holds it)."""
        if field not in prob.transport_fields:
            return ()
        return tuple(e.boundary for e in electrodes(prob.scene))

    def setup(self, scene, mesh, scales):
        from dolfinx import fem
        from petsc4py import PETSc

        parts = super().setup(scene, mesh, scales)
        const = lambda: fem.Constant(mesh, PETSc.ScalarType(0.0))  # noqa: E731
        parts["bath"] = [const() for _ in scene.species]
        parts["split"] = [const() for _ in scene.species]
        return parts

    def _scales(self, prob, salt: float) -> list[float]:
        """i (A/m^2) -> i~ = i L / (F D_ref c_ref)."""
        sc = prob.scales
        return [sc.length / (FARADAY * sc.diffusivity * sc.concentration) for _ in electrodes(prob.scene)]

    def set_bath(self, prob, salt):
        from ...theory.donnan import bath_concentrations

        super().set_bath(prob, salt)
        parts = prob.parts[self.name]
        cb = [c / prob.scales.concentration for c in bath_concentrations(prob.scene.species, salt)]
        conduct = sum(z * z * D * c for z, D, c in zip(prob.data.z, prob.data.D, cb))
        for a, (z, D, c) in enumerate(zip(prob.data.z, prob.data.D, cb)):
            parts["bath"][a].value = c
            parts["split"][a].value = z * D * c / conduct

    def dirichlet(self, prob, space, copies):
        return []

    def _faces(self, prob, U, V, values):
        """sum over electrodes and species of L j~_a . n V_a ds (``values``: i~ per electrode)."""
        parts = prob.parts[self.name]
        ds = electrode_measure(prob)
        K = RESERVOIR_EXCHANGE * max(prob.data.D)
        cs = prob.concentrations(U)
        L, r = prob.data.length, 0
        for k, i in enumerate(values):
            for c, cb, w, f in zip(cs, parts["bath"], parts["split"], prob.transport_fields):
                r += L * (K * (c - cb) - w * i) * V[f] * ds(k + 1)
        return r

    def steady(self, prob, U, V, m):
        if not electrodes(prob.scene):
            return 0
        return self._faces(prob, U, V, prob.parts[self.name]["eq"])

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        if not electrodes(prob.scene):
            return 0
        nodes = prob.parts[self.name]["nodes"]
        return sum(
            dt * sl.weights[i] * self._faces(prob, Us[i], Vs[i], [n[i] for n in nodes])
            for i in range(sl.q + 1)
        )

    def outputs(self, prob):
        if not electrodes(prob.scene):
            return ()
        from ..output.electrodes import ElectrodeHistory

        return (ElectrodeHistory("phi_bath"),)
