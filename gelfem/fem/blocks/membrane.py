"""A membrane between two baths: a second bath of its own salt on one outer face of the
bath's box (``bath.other_face``, ``bath.other_salt``), held at zero net current. The first
bath holds its far values (and psi = 0) on the other outer faces; the second bath's face
holds that bath's composition, and its potential floats: it is what a voltmeter between
the two bulk baths reads, the membrane potential (history ``membrane_potential [V]``).

Zero current, not a second potential: with psi fixed on both faces a current would flow
through the membrane, and its potential would be the one applied.

* Debye-resolved levels (``FloatingFace``): the ions' variables take the second bath's ln c
  on the face (Dirichlet; ln c is free of the potential), psi is free there. A multiplier
  "sigma_face" (zero off the face) is the field the face takes in Poisson's row
  (ell^2 d phi/dn = sigma_face), and its own row is the discrete current into the face's
  nodes, sum_a z_a (the Nernst-Planck residual of species a with the test function of the
  face node): the ions' rows the Dirichlet condition replaced, summed with their charges.
  Zero conduction current through every face node, exactly in the discrete sense; or, with
  ``bath.other_current`` = i, that current density out of the cell through the face (the
  row's source, i L / (F D_ref c_ref) nondimensional): the membrane potential then holds the
  membrane's resistance too.
* The stagnant-bath rung (``ReservoirFace``, electroneutral with ``bath.transport =
  "diffusion"``): its variables are electrochemical potentials (the potential is in them),
  so the face exchanges ions with the second bath through a stiff transfer law, j_a . n =
  K (c_a - c_a,bath) with K = 1e8 D_max / L (the face's concentrations are the bath's to
  ~1e-8). The current it passes, K sum_a z_a (c_a - c_a,bath), is zero exactly: the bath's
  electroneutrality row holds node by node (lumped) and the bath salt is neutral.

In 2D or 3D the condition is local (every face node passes no current), so the potential
along the face may vary; in 1D the face is one node and this is the voltmeter exactly.
"""

from __future__ import annotations

import math

import numpy as np

from ...drive import Output
from ..layout import Field
from .base import Block

RESERVOIR_EXCHANGE = 1e8  # K L / D_max of the stagnant rung's face (its offset: j / K)


def _active(scene) -> bool:
    return scene.bath.other_face is not None


def other_concentrations(scene, c_ref: float) -> list[float]:
    """The second bath's concentrations, nondimensional (c / c_ref), per species."""
    from ...theory.donnan import bath_concentrations

    return [c / c_ref for c in bath_concentrations(scene.species, scene.bath.other_salt)]


def beyond_gel(prob, name: str) -> np.ndarray:
    """Nodes of ``name`` between the gel and the second bath's face (the second bath on the
    mesh: its start, and not exchanged at t = 0)."""
    return prob.towards_other(name) > 1 + 1e-9


def _guess(prob, name: str, first, second) -> np.ndarray:
    """A start for the solve between two baths: ``first`` (arrays over the nodes or numbers)
    up to the gel, ``second`` beyond it, linear across the gel."""
    s = np.clip(prob.towards_other(name), 0.0, 1.0)
    return np.where(beyond_gel(prob, name), second, (1 - s) * first + s * second)


def _constants(mesh, values):
    from dolfinx import fem
    from petsc4py import PETSc

    return [fem.Constant(mesh, PETSc.ScalarType(v)) for v in values]


class FloatingFace(Block):
    """The second bath's face on a Debye-resolved level: its composition held, its potential
    free, zero current through it (the multiplier "sigma_face"; module docstring)."""

    name = "floating_face"
    two_baths = True

    def fields(self, scene):
        return (Field("sigma_face"),) if _active(scene) else ()

    def setup(self, scene, mesh, scales):
        if not _active(scene):
            return None
        from ...units import FARADAY

        log = scene.numerics.variable == "log"
        ions = _constants(
            mesh, [math.log(c) if log else c for c in other_concentrations(scene, scales.concentration)]
        )
        per = FARADAY * scales.diffusivity * scales.concentration / scales.length
        return {"ions": ions, "current": _constants(mesh, [scene.bath.other_current / per])[0]}

    def _rows(self, prob, U, V):
        """The face's field in Poisson's row (the multiplier's other half)."""
        ds = prob.face_measure(prob.scene.bath.other_face)
        return -prob.data.length * U["sigma_face"] * V["phi"] * ds

    def _current(self, prob, V):
        """The current leaving through the face, in the multiplier's row (0: open circuit)."""
        ds = prob.face_measure(prob.scene.bath.other_face)
        return prob.data.length * prob.parts[self.name]["current"] * V["sigma_face"] * ds

    def _current_tests(self, prob, V) -> dict:
        """Test functions z_a mu (mu the multiplier's): the ions' rows summed with their charges."""
        return {f: z * V["sigma_face"] for f, z in zip(prob.transport_fields, prob.data.z)}

    def steady(self, prob, U, V, m):
        if not _active(prob.scene):
            return 0
        rows = self._rows(prob, U, V) + self._current(prob, V)
        return rows + prob.transport.steady(prob, U, self._current_tests(prob, V), m)

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        if not _active(prob.scene):
            return 0
        tests = [self._current_tests(prob, V) for V in Vs]
        r = sum(
            self._rows(prob, Us[i], Vs[i]) + dt * sl.weights[i] * self._current(prob, Vs[i])
            for i in range(sl.q + 1)
        )
        return r + prob.transport.slab(prob, Us, tests, old, sl, dt, m, None)

    def dirichlet(self, prob, space, copies):
        if not _active(prob.scene):
            return []
        from dolfinx import fem
        from petsc4py import PETSc

        face, bcs = prob.scene.bath.other_face, []
        for j in range(copies):
            for f, value in zip(prob.transport_fields, prob.parts[self.name]["ions"]):
                sub = space.sub(f, j)
                bcs.append(fem.dirichletbc(value, prob.face_dofs(sub, face), sub))
            sub = space.sub("sigma_face", j)
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), _off_face(prob, sub, face), sub))
        return bcs

    def initial(self, prob, start):
        """The first bath's start up to the gel, the second's beyond it, the gel's ions
        between their Donnan states with either (the potential: the gel's Donnan potential
        with the first bath, the second bath below it by the other Donnan potential)."""
        if not _active(prob.scene):
            return
        from ...theory.donnan import donnan_state

        c_ref, log = prob.scales.concentration, prob.scene.numerics.variable == "log"
        other = [c * c_ref for c in other_concentrations(prob.scene, c_ref)]
        scene = prob.scene
        st = donnan_state(prob.data.z, other, scene.gel.fixed_charge, temperature=scene.physics.temperature)
        for f, cb1, cg1, cb2, cg2 in zip(prob.transport_fields, start.c_bath, start.c_gel, other, st.c_gel):
            gel_nodes = prob.inside(f)
            first = np.log(np.where(gel_nodes, cg1, cb1) / c_ref)
            second = np.log(np.where(gel_nodes, cg2, cb2) / c_ref)
            ln_c = _guess(prob, f, first, second)
            prob.one.assign(prob.w1, f, ln_c if log else np.exp(ln_c))
        phi = prob.one.values(prob.w1, "phi")
        phi[beyond_gel(prob, "phi")] = start.y - st.y
        prob.one.assign(prob.w1, "phi", phi)
        prob.one.assign(prob.w1, "sigma_face", 0.0)

    def outputs(self, prob):
        return (MembranePotential("phi"),) if _active(prob.scene) else ()


class ReservoirFace(Block):
    """The second bath's face on the stagnant-bath rung: a stiff exchange with that bath at
    zero current (module docstring)."""

    name = "reservoir_face"
    two_baths = True

    def setup(self, scene, mesh, scales):
        return _constants(mesh, other_concentrations(scene, scales.concentration)) if _active(scene) else None

    def _exchange(self, prob, U, V):
        ds = prob.face_measure(prob.scene.bath.other_face)
        K = RESERVOIR_EXCHANGE * max(prob.data.D)
        cs = prob.concentrations(U)
        L = prob.data.length
        return sum(
            L * K * (c - cb) * V[f] * ds for c, cb, f in zip(cs, prob.parts[self.name], prob.transport_fields)
        )

    def steady(self, prob, U, V, m):
        return self._exchange(prob, U, V) if _active(prob.scene) else 0

    def slab(self, prob, Us, Vs, old, sl, dt, m, src):
        if not _active(prob.scene):
            return 0
        return sum(dt * sl.weights[i] * self._exchange(prob, Us[i], Vs[i]) for i in range(sl.q + 1))

    def initial(self, prob, start):
        """The second bath beyond the gel: its ln c~ (phi_bath = 0 there)."""
        if not _active(prob.scene):
            return
        for f, cb, c in zip(prob.transport_fields, start.c_bath, prob.parts[self.name]):
            first = math.log(cb / prob.scales.concentration)
            prob.one.assign(prob.w1, f, _guess(prob, f, first, math.log(float(c.value))))

    def outputs(self, prob):
        return (MembranePotential("phi_bath"),) if _active(prob.scene) else ()


def _off_face(prob, sub, face: str) -> np.ndarray:
    """Dofs of ``sub`` (parent numbering) not on the boundary ``face``."""
    from ... import compat

    _, parent = compat.sub_space_collapse(sub)
    return np.setdiff1d(np.asarray(parent), prob.face_dofs(sub, face)).astype(np.int32)


class MembranePotential(Output):
    """The potential of the second bath's face minus that of the first bath's opposite face
    (history ``membrane_potential [V]``, summary ``membrane_potential`` in V): at zero
    current, the membrane potential between the two bulk baths."""

    order = 25

    def __init__(self, field: str) -> None:
        self.field = field

    def _probes(self, run):
        def make():
            from ..output.probes import FieldProbe
            from ..problem import FACES

            g = run.scene.geometry
            axis, side = FACES[run.scene.bath.other_face]
            other = np.zeros(g.dim)
            other[axis] = side * g.bath[axis] / 2
            return FieldProbe(run.prob, other), FieldProbe(run.prob, -other)

        return run.cached(f"membrane_probes_{run.scene.bath.other_face}", make)

    def potential(self, run) -> float:
        other, first = self._probes(run)
        diff = other.values()[self.field] - first.values()[self.field]
        return float(diff * run.prob.scales.potential)

    def columns(self, run):
        return ["membrane_potential [V]"]

    def values(self, run):
        return [self.potential(run)]

    def summary(self, run):
        return {"membrane_potential": self.potential(run)}
