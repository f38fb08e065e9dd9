"""The null field block: every hook does nothing. A level (``gelfem.levels``) is a tuple of
blocks; the problem (``fem.problem``) lays out their fields in one mixed space and sums their
residual terms; the driver (``fem.driver``) calls their boundary, start and output hooks.

Importing this module does no work and needs no dolfinx. A block is stateless: what it sets
up for one problem (Constants, material data) it returns from ``setup`` and finds again in
``prob.parts[block.name]``.

Arguments the hooks receive:
    prob   the ``fem.problem.Problem`` (scene, level, mesh, scales, spaces, functions, parts)
    U, V   one temporal copy of the unknown / test function, split by field name:
           {"ion_Na": ..., "phi": ..., "d": <vector>}; a field of another block is read by
           name and may be absent (``U.get("phi")`` is None on a level without a potential)
    Us, Vs the q + 1 temporal copies of a dG(q) slab, each split by name
    old    the slab-start state (one copy, split by name)
    m      measures: ``m.dx`` (gradient terms), ``m.dxl`` (lumped mass/charge terms); both
           take the subdomain ``GEL``/``BATH`` (``m.dx(GEL)``)
    sl     ``stepping.dg_time.Slab`` (Radau nodes, weights, derivative matrix); dt the slab
           length (nondimensional Constant)
    src    None, or src(i) -> (species sources, Poisson source) at node i (manufactured
           solutions only)
    space  a ``fem.layout.FieldSpace`` (``space.subs(name, copy)``: sub-spaces for conditions)
Residual terms are returned unscaled (the problem multiplies the sum by L^-d). Deformation
enters through ``prob.pullback(U)`` (identity without a field "d"); concentrations through
``prob.concentrations(U)`` (the level's transport block says how they follow from its fields).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ...scene import Scene
    from ..problem import Problem

GEL, BATH = 1, 2  # cell tags of the gel and the bath (``geometry.box.GROUPS``)


class Block:
    """Null block. A new block overrides what it needs."""

    name = "block"
    sets_potential = False  # True: the level's start is the Donnan state (charged gel)
    resolves_debye = False  # True: the mesh must resolve the Debye layer (warned otherwise)
    provides_concentrations = False  # True: ``concentrations`` and ``log_concentrations``
    deforms = False  # True: owns the displacement "d" (the level deforms)
    permeates = False  # True: the solvent flows (Darcy)
    two_baths = False  # True: takes a second bath on ``bath.other_face`` (a membrane)
    takes_electrodes = False  # True: the scene's [[electrodes]] are its (scene validation)

    def fields(self, scene: Scene) -> tuple:
        """``fem.layout.Field`` s of this block, in the mixed space's order."""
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
        """Dirichlet conditions of this block's fields on ``space`` (a ``FieldSpace`` of
        ``copies`` temporal copies)."""
        return []

    def boundaries(self, prob: Problem, field: str, steady: bool) -> tuple[str, ...]:
        """Boundaries (``Problem.face_facets`` names) where this block sets field ``field``
        itself: they take no far-field value on `outer` (``Problem.bath_dofs``); ``steady``:
        for the equilibrium problem."""
        return ()

    def slab_start(self, prob: Problem, t: float, dt: float) -> None:
        """The slab (t, t + dt] (s) is about to be solved: time-dependent boundary values."""

    def breakpoints(self, prob: Problem) -> tuple:
        """``waveforms.Breakpoint`` s: times (s) a slab must end at (a step: restart there)."""
        return ()

    def longest_slab(self, prob: Problem) -> float:
        """s: the longest slab this block's boundary programme allows."""
        return float("inf")

    def set_bath(self, prob: Problem, salt: float) -> None:
        """Boundary values for the bath salt level ``salt`` (mol/m^3)."""

    def exchange(self, prob: Problem, salt_old: float, salt_new: float) -> None:
        """t = 0: the bath is exchanged (after ``set_bath``); a block with bath nodes moves
        them to the new bath, a load switched at t = 0 is switched."""

    def initial(self, prob: Problem, start: Any) -> None:
        """Write this block's fields of the start state into ``prob.w1`` (``problem.Start``)."""

    def concentrations(self, prob: Problem, U: dict) -> list:
        """UFL concentrations (nondimensional, per current volume) of every mobile species."""
        raise NotImplementedError

    def log_concentrations(self, prob: Problem, values: dict):
        """Nodal ln c~ (nodes, species) from nodal field values {name: array} of one copy."""
        raise NotImplementedError

    def ion_forces(self, prob: Problem, U: dict) -> list:
        """c~_a L Grad mu~_a of every species (mu~ = ln c~ + z phi): the electrochemical
        force density the ions hand to the pore fluid (UFL vectors)."""
        raise NotImplementedError

    def jump(self, prob: Problem, start: dict, old: dict) -> float:
        """Slab-control indicator of this block's fields (collective): the size of the jump
        between the slab-start state ``old`` and the new slab's start value ``start`` (nodal
        values {name: array} of the owned nodes); 0: not part of the control."""
        return 0.0

    def field_outputs(self, prob: Problem) -> tuple:
        """``output.files.NodalField`` s this block writes into fields.xdmf."""
        return ()

    def outputs(self, prob: Problem) -> tuple:
        """Output hooks (``output.hooks.Output``): history columns, summary values, files."""
        return ()

    def failure_hint(self, prob: Problem) -> str | None:
        """Why Newton may fail on this block's physics, for the failure message (or None)."""
        return None


class BathHeldTransport(Block):
    """A transport block whose species' variables take the bath's values on `outer` (none
    in a closed domain): Constants per species, one per bath salt level. A subclass names
    its fields (``field_names``) and says what a bath concentration c~ is in its variable
    (``bath_value``)."""

    provides_concentrations = True

    def field_names(self, scene) -> tuple[str, ...]:
        raise NotImplementedError

    def bath_value(self, c: float, scene) -> float:
        raise NotImplementedError

    def fields(self, scene):
        from ..layout import Field

        return tuple(Field(f) for f in self.field_names(scene))

    def _values(self, scene, salt: float, c_ref: float) -> list[float]:
        from ...theory.donnan import bath_concentrations

        return [self.bath_value(c / c_ref, scene) for c in bath_concentrations(scene.species, salt)]

    def setup(self, scene, mesh, scales):
        from dolfinx import fem
        from petsc4py import PETSc

        values = self._values(scene, scene.bath.salt_initial, scales.concentration)
        return [fem.Constant(mesh, PETSc.ScalarType(v)) for v in values]

    def dirichlet(self, prob, space, copies):
        if prob.closed:
            return []
        from dolfinx import fem

        bcs = []
        for j in range(copies):
            for f, value in zip(self.field_names(prob.scene), prob.parts[self.name]):
                sub = space.sub(f, j)
                dofs = prob.bath_dofs(sub, f, steady=space is prob.one)
                bcs.append(fem.dirichletbc(value, dofs, sub))
        return bcs

    def set_bath(self, prob, salt):
        for const, v in zip(prob.parts[self.name], self._values(prob.scene, salt, prob.scales.concentration)):
            const.value = v
