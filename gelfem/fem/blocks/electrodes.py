"""Electrodes on the bath's boundary (``[[electrodes]]``) of the Debye-resolved levels: a
block without fields of its own, a null object in a scene without electrodes.

Blocking electrode (ideally polarisable): the potential is held, psi = V(t), and no ion
crosses it (the zero normal flux of Nernst-Planck's natural condition), so the electrode's
own double layer forms in the bath and charges through the bath's resistance.

Reversible electrode (ideally non-polarisable, infinitely fast exchange): the bath's
composition is held there (c_a = the far bath's, as on `outer`), and the current density
i(t) flowing into the cell is carried by the ions. The potential there is an unknown: with
the composition held the electrolyte at the electrode is the bath itself, electroneutral
and without a double layer of its own, so the current crosses it by migration,
i = kappa_b d psi/dn (n outward, kappa_b = F^2 sum z^2 D c_b / RT of the held composition).
This is a Neumann condition on Poisson's displacement-field balance,
    ell^2 d phi~/dn~ = ell^2 i L / (F sum_a z_a^2 D_a c_a,b),
pointwise (a prescribed current density, not a prescribed total current: no global
unknown, the same on both dolfinx versions). It neglects the diffusion current at the
electrode's surface: exact while the bath next to it keeps its composition (no
concentration polarisation has reached it), which the held concentrations enforce at the
surface itself but not for its normal gradient.

Before t = 0 (the equilibrium with the initial bath) every electrode is at the value before
its programme; a blocking electrode then also holds the bath's ions (the cell was open to the
bath until t = 0), so that a closed cell has a defined equilibrium. Waveforms:
``gelfem.waveforms``; the slabs end at their breakpoints (``breakpoints``, ``longest_slab``).
"""

from __future__ import annotations

import math

import numpy as np

from ...units import FARADAY
from .base import Block


def electrodes(scene) -> tuple:
    return tuple(getattr(scene, "electrodes", ()))


class Electrodes(Block):
    name = "electrodes"
    takes_electrodes = True
    two_baths = True  # a null object beside a second bath (scene: not with electrodes)

    def boundaries(self, prob, field, steady):
        """An electrode takes the potential's far-field value off its boundary; a blocking
        one also the ions' (from t = 0 on: in the equilibrium it holds the bath's ions)."""
        out = []
        for e in electrodes(prob.scene):
            ion = field in prob.transport_fields
            if field == "phi" or (ion and e.kind == "blocking" and not steady):
                out.append(e.boundary)
        return tuple(out)

    def setup(self, scene, mesh, scales):
        from dolfinx import fem
        from petsc4py import PETSc

        from ..stepping.dg_time import scheme_degree

        n = scheme_degree(scene.time.scheme) + 1
        const = lambda: fem.Constant(mesh, PETSc.ScalarType(0.0))  # noqa: E731
        return {
            "eq": [const() for _ in electrodes(scene)],
            "nodes": [[const() for _ in range(n)] for _ in electrodes(scene)],
            "scale": [1.0 for _ in electrodes(scene)],
        }

    def _scales(self, prob, salt: float) -> list[float]:
        """Scene value -> its Constant's: V / (RT/F) (blocking); i L / (F sum z^2 D c_b)
        (reversible: d phi~/dn~ of the migration current in the held bath)."""
        from ...theory.donnan import bath_concentrations

        cb = bath_concentrations(prob.scene.species, salt)
        conduct = FARADAY * sum(sp.z**2 * sp.D * c for sp, c in zip(prob.scene.species, cb))
        return [
            1.0 / prob.scales.potential if e.kind == "blocking" else prob.scales.length / conduct
            for e in electrodes(prob.scene)
        ]

    def set_bath(self, prob, salt):
        from ...waveforms import waveform_of

        parts = prob.parts[self.name]
        parts["scale"] = self._scales(prob, salt)
        for k, e in enumerate(electrodes(prob.scene)):
            before = waveform_of(e).before() * parts["scale"][k]
            parts["eq"][k].value = before
            for c in parts["nodes"][k]:
                c.value = before

    def slab_start(self, prob, t, dt):
        from ...waveforms import waveform_of
        from ..stepping.dg_time import slab

        parts = prob.parts[self.name]
        taus = slab(prob.q).nodes
        for k, e in enumerate(electrodes(prob.scene)):
            w = waveform_of(e)
            for c, tau in zip(parts["nodes"][k], taus):
                c.value = w.value(t + tau * dt) * parts["scale"][k]

    def dirichlet(self, prob, space, copies):
        from dolfinx import fem

        parts, bcs = prob.parts[self.name], []
        for k, e in enumerate(electrodes(prob.scene)):
            if e.kind != "blocking":
                continue
            values = [parts["eq"][k]] if space is prob.one else parts["nodes"][k]
            for j in range(copies):
                sub = space.sub("phi", j)
                bcs.append(fem.dirichletbc(values[j], prob.face_dofs(sub, e.boundary), sub))
        return bcs

    def _flux(self, prob, value, w):
        """The Neumann term of a reversible electrode: - ell^2 (d phi~/dn~) w on its facets."""
        return -prob.data.ell2 * value * w * prob.data.length

    def steady(self, prob, U, V, m):
        if not electrodes(prob.scene):
            return 0
        ds = electrode_measure(prob)
        r = 0
        for k, e in enumerate(electrodes(prob.scene)):
            if e.kind == "reversible":
                r += self._flux(prob, prob.parts[self.name]["eq"][k], V["phi"]) * ds(k + 1)
        return r

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        if not electrodes(prob.scene):
            return 0
        ds = electrode_measure(prob)
        r = 0
        for k, e in enumerate(electrodes(prob.scene)):
            if e.kind != "reversible":
                continue
            for i, value in enumerate(prob.parts[self.name]["nodes"][k]):
                r += self._flux(prob, value, Vs[i]["phi"]) * ds(k + 1)
        return r

    def breakpoints(self, prob):
        from ...waveforms import waveform_of

        return tuple(bp for e in electrodes(prob.scene) for bp in waveform_of(e).breakpoints())

    def longest_slab(self, prob):
        from ...waveforms import waveform_of

        return min((waveform_of(e).longest_slab() for e in electrodes(prob.scene)), default=math.inf)

    def outputs(self, prob):
        if not electrodes(prob.scene):
            return ()
        from ..output.electrodes import ElectrodeHistory

        return (ElectrodeHistory(),)


def electrode_measure(prob):
    """ds with the facets of electrode k tagged k + 1 (kept in the block's parts)."""
    parts = prob.parts["electrodes"]
    if "ds" not in parts:
        import ufl
        from dolfinx.mesh import meshtags

        mesh = prob.smesh.mesh
        fdim = mesh.topology.dim - 1
        facets, tags = [], []
        for k, e in enumerate(electrodes(prob.scene)):
            f = np.asarray(prob.face_facets(e.boundary), dtype=np.int32)
            facets.append(f)
            tags.append(np.full(len(f), k + 1, dtype=np.int32))
        facets = np.concatenate(facets) if facets else np.zeros(0, dtype=np.int32)
        tags = np.concatenate(tags) if tags else np.zeros(0, dtype=np.int32)
        order = np.argsort(facets)
        mt = meshtags(mesh, fdim, facets[order], tags[order])
        parts["ds"] = ufl.Measure("ds", domain=mesh, subdomain_data=mt)
    return parts["ds"]
